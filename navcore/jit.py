"""The one decorator of pigtwin's compiled navigation code (``estimator``, ``navcore.nbgeo``).

``jit`` = ``numba.njit(cache=True, error_model="numpy")``:

- ``cache=True``: compiled once per machine (numba's on-disk cache), see ``estimator.kernels``;
- ``error_model="numpy"``: a float division by zero gives inf / nan (IEEE 754, as in numpy)
  instead of raising ZeroDivisionError. Results are otherwise bit-identical. It matters for speed:
  a compiled function that cannot raise has no error-return path, and only then can numba's
  reference-count pruning remove the incref/decref pair of every array a function binds (each an
  out-of-line atomic call). With Python's error model those calls took about a third of the UKF's
  run time (issue 12, measured with ``perf`` on the estimator benchmark). A non-finite result
  is caught downstream by the estimator's health checks (``estimator.health``), not by an
  exception.
"""
from __future__ import annotations

import numba

__all__ = ["jit"]


def jit(fn):
    """Compile ``fn`` with numba (nopython, cached, numpy error model)."""
    return numba.njit(cache=True, error_model="numpy")(fn)
