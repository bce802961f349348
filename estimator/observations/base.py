"""The observation interface: what one observation module declares (``Observation``).

An observation is one module that builds an ``Observation`` record; ``estimator.observations``
collects the built-in ones into the registry, and ``estimator.kernels`` generates the filter's
dispatch code from the registry, so adding an observation never means editing the filter loop
(worked example: docs/adding-an-observation.md). What a module declares:

- ``name``: the group name (``Solution.innovations[name]``, ablation switch, gym statistics);
  ``slots``: the names of its scalar components (columns of the per-epoch innovation flags).
- ``use_field``: the ``EstimatorConfig`` boolean that switches it on (None: always on), or
  ``enabled_fn(cfg) -> bool`` for a rule.
- ``prepare(logs, ctx) -> tuple of arrays``: per-epoch data from the logs (Python side);
  ``ctx`` is a ``PrepareContext`` (epoch times, IMU arrays, config, initial gyro bias).
  ``log_columns``: the log tables and columns it reads (docs, input checks).
- ``params(cfg, ctx) -> namedtuple of floats``: its settings (noise sigmas, gates, lever arms) read
  from ``NoiseModel`` / ``EstimatorConfig``; ``noise_fields``/``config_fields`` name what it reads,
  ``tunable`` the NoiseModel fields a tuner may scale.
- numba functions (signatures fixed; ``w`` is the loop's work record, ``stages.Work``):
    ``candidates(ep, w, data, par, slot0, aux0, mem0, m) -> m``: append the epoch's candidate rows
        (``w.row_slot/row_z/row_r/row_lo/row_hi[m]``; z is the innovation reference "computed minus
        measured" with the filter's sign, the gate in normalised-innovation units) and fill its
        ``w.aux[aux0:aux0+n_aux]`` (per-epoch values its h and H need);
    ``predict(w, slot0, aux0)``: the nonlinear h at the sigma point: writes ``w.hv[slot0 + i]``
        from the error state ``w.xs``, the true-state view ``w.C_true`` / ``w.v_true`` and the
        navigator's ``w.C_nb`` / ``w.v_n`` (h(0) = 0; angle differences wrapped to (-pi, pi]);
    ``jacobian(w, slot0, aux0)``: its rows ``w.H[slot0 + i, :]`` at x = 0 (EKF);
    ``after_update(ep, w, out, par, slot0, mem0)`` (optional): bookkeeping after the update, with
        ``out.flag[ep, slot]`` = 0 not a candidate, 1 used, 2 rejected; ``w.mem[mem0:mem0+n_mem]``
        persists across epochs.
- time reversal (``reverse``): per data array "instant" (the value at the epoch: the reversed
  run reads it in reversed order) or "interval" (a value over the interval ending at the epoch:
  shifted by one), and ``reverse_sign``: +1/-1 per array or a tuple of per-column signs.
- ``suppresses``: observation names it replaces in an epoch where it has rows (ZUPT replaces
  the odometer and the NHC while standing still); ``releases_consider``: in an epoch where it has
  rows, the Schmidt consider states (heading, z-gyro bias) are updated too (surveyed fixes);
  ``readmit``: when all its rows have been rejected for longer than ``gate_max_reject_s``, they
  are accepted again with their variance inflated ``gate_readmit_inflation`` times (a gate must
  not lock out the observation that would bring a diverging filter back).

Registry order is processing order (EKF sequential updates) and slot order.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

__all__ = ["Observation", "PrepareContext", "reverse_data"]


@dataclass
class PrepareContext:
    """What ``Observation.prepare`` may use: epoch j is IMU sample k0 + j * dec."""

    t: np.ndarray                 # IMU sample times [s]
    k0: int
    dec: int
    n_ep: int
    cfg: Any                      # EstimatorConfig
    gyro_bias: np.ndarray         # initial gyro bias estimate [rad/s] (3,)
    logs: Any = None
    cache: dict = field(default_factory=dict)   # shared between modules (e.g. odometer speed)

    @property
    def t_ep(self) -> np.ndarray:
        return self.t[self.k0 + self.dec * np.arange(self.n_ep)]


@dataclass(frozen=True)
class Observation:
    name: str
    slots: tuple
    prepare: Callable
    params: Callable
    candidates: Any
    predict: Any
    jacobian: Any
    reverse: tuple
    reverse_sign: tuple
    use_field: str | None = None
    enabled_fn: Callable | None = None     # cfg -> bool, instead of use_field when given
    after_update: Any = None
    n_aux: int = 0
    n_mem: int = 0
    suppresses: tuple = ()
    releases_consider: bool = False
    readmit: bool = False                  # re-admit after gate_max_reject_s of rejection (stages.readmit_rows)
    noise_fields: tuple = ()
    config_fields: tuple = ()
    tunable: tuple = ()
    log_columns: dict = field(default_factory=dict)
    doc: str = ""
    # estimator.health: pool this group's gate statistics with another's (the same sensor under another
    # row: joint_length is the odometer rescaled per joint), and whether its gate is a classifier whose
    # rejections are part of the design (the straight-joint gate turns away the spans with a bend)
    health_group: str | None = None
    gate_is_classifier: bool = False

    def __post_init__(self):
        if not self.name.isidentifier():
            raise ValueError(f"observation name {self.name!r} must be an identifier")
        if len(self.reverse) != len(self.reverse_sign):
            raise ValueError(f"observation {self.name}: one reverse sign per data array")
        for r in self.reverse:
            if r not in ("instant", "interval"):
                raise ValueError(f"observation {self.name}: reverse parity {r!r} is not 'instant' or 'interval'")

    def enabled(self, cfg) -> bool:
        if self.enabled_fn is not None:
            return bool(self.enabled_fn(cfg))
        return True if self.use_field is None else bool(getattr(cfg, self.use_field))


def reverse_data(obs: Observation, data: tuple) -> tuple:
    """The per-epoch data of ``obs`` for the time-reversed run (reversed epoch j = forward n-1-j)."""
    out = []
    for arr, kind, sign in zip(data, obs.reverse, obs.reverse_sign):
        a = np.asarray(arr)
        if kind == "instant":
            r = np.ascontiguousarray(a[::-1])
        else:
            # reversed epoch j covers forward interval n_ep - j (ending at forward epoch n_ep - j)
            r = np.zeros_like(a)
            r[1:] = a[::-1][:-1]
        s = np.asarray(sign, float)
        if r.dtype != np.bool_ and np.any(s != 1.0):
            r = r * (s if s.ndim == 0 else s[None, :])
        out.append(np.ascontiguousarray(r))
    return tuple(out)
