"""Compiled filter kernels per observation set, generated from the registry.

numba cannot iterate over a tuple of different compiled functions, so the few places where the
filter calls "every observation" (candidate rows, predictions at the UKF sigma points, EKF
Jacobian rows, after-update bookkeeping) are generated here as plain unrolled calls, one per
observation in registry order, and put in front of ``loop_template.py``'s epoch loop. The
module is written to the kernel cache (``$PIGTWIN_CACHE/kernels`` or ``~/.cache/pigtwin/kernels``,
else a temporary folder) under a name made of the hash of its own text and of every source file
its compiled code depends on, and imported from there, so that

- numba's on-disk cache (``cache=True``) works for it, and survives a reinstall of the same
  sources (same text -> same file -> same cache); any change to a stage, an observation module or
  navcore's numba helpers gives a new name, i.e. a fresh compile (numba itself does not notice
  changes in called functions of other files);
- one module per filter and smoothing: a run compiles only the UKF or only the EKF path, and the
  smoother's stages only when it smooths.

``kernel(layout, "ukf", smooth)`` returns the generated module (``run_loop``, ``build_rows``,
``predict_points``, ``jacobian_rows``, ``after_update``). The first call per set and filter on a
machine prints one line saying that the filter is being compiled.
"""
from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

from .observations import Layout

__all__ = ["kernel", "kernel_source", "kernel_dir"]

_LOADED: dict = {}
_LOCK = threading.Lock()          # one generation / import per kernel, also with threaded workers (dask)
_DEPENDS = ("stages.py", "ukf.py", "ekf.py", "errormodel.py", "filter_linalg.py", "mechanization.py",
            "loop_template.py", "kernels.py")
# first-use compile time of a whole `pigtwin estimate` (UKF, 1 h log), benchmarks/bench_compile.py on an idle
# 2-core machine (AMD EPYC, 2026-12-16): 24 s with estimator.precompile's second process, 40 s in one process
EXPECTED_COMPILE_S = {"ukf": 25, "ekf": 25}


def kernel_dir() -> Path:
    base = os.environ.get("PIGTWIN_CACHE")
    root = Path(base) if base else Path.home() / ".cache" / "pigtwin"
    d = root / "kernels"
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / f".probe{os.getpid()}"
        probe.write_text("")
        probe.unlink()
        return d
    except OSError:
        d = Path(tempfile.gettempdir()) / f"pigtwin_kernels_{os.getuid() if hasattr(os, 'getuid') else 0}"
        d.mkdir(parents=True, exist_ok=True)
        return d


def _fn_ref(fn):
    """(module, name) of a numba dispatcher defined at a module's top level."""
    py = getattr(fn, "py_func", fn)
    mod, name = py.__module__, py.__name__
    if py.__qualname__ != name or mod == "__main__":
        raise ValueError(f"observation function {py.__qualname__} must be defined at the top level of an "
                         f"importable module (got module {mod!r})")
    return mod, name


def _dispatch_source(lay: Layout) -> str:
    obs = lay.observations
    imp = ["import numba", "", "from estimator.stages import N_NOISE, ukf_sigma_point", "from navcore.jit import jit", ""]
    for i, o in enumerate(obs):
        for role in ("candidates", "predict", "jacobian", "after_update"):
            fn = getattr(o, role)
            if fn is not None:
                mod, name = _fn_ref(fn)
                imp.append(f"from {mod} import {name} as _{role}_{i}  # {o.name}")
    b = ["", "", "@jit", "def build_rows(ep, w, data, par, use):",
         '    """Candidate rows of every enabled observation (registry order); returns (m, release)."""',
         "    m = 0", "    release = False"]
    names = [o.name for o in obs]
    for i, o in enumerate(obs):
        sup = [j for j, q in enumerate(obs) if o.name in q.suppresses]
        cond = " and ".join([f"use[{i}] == 1"] + [f"w.active[{j}] == 0" for j in sup])
        b += [f"    # {o.name}: slots {lay.slot0[i]}..{lay.slot0[i] + len(o.slots) - 1}"
              + (f", suppressed by {', '.join(names[j] for j in sup)}" if sup else ""),
              f"    w.active[{i}] = 0",
              f"    if {cond}:",
              f"        m1 = _candidates_{i}(ep, w, data[{i}], par[{i}], {lay.slot0[i]}, {lay.aux0[i]}, "
              f"{lay.mem0[i]}, m)",
              f"        if m1 > m:",
              f"            w.active[{i}] = 1"]
        if o.releases_consider:
            b.append("            release = True")
        b.append("        m = m1")
    b.append("    return m, release")
    p = ["", "", "@jit", "def predict_points(w, m, lp):",
         '    """h of the active observations at every UKF sigma point into Zs (rows = candidates)."""',
         "    nx = w.xm.shape[0]", "    naug = nx + N_NOISE",
         "    active, zs, hv, row_slot = w.active, w.Zs, w.hv, w.row_slot   # locals: no record access in the loop",
         "    for p in range(2 * nx + 1):", "        col = ukf_sigma_point(w, p, lp.sqrt_c, naug)"]
    for i, o in enumerate(obs):
        p += [f"        if active[{i}] == 1:", f"            _predict_{i}(w, {lay.slot0[i]}, {lay.aux0[i]})"]
    p += ["        for a in range(m):", "            zs[a, col] = hv[row_slot[a]]"]
    j = ["", "", "@jit", "def jacobian_rows(w):",
         '    """Jacobian rows (at x = 0) of the active observations into H (by slot)."""',
         "    for r in range(w.H.shape[0]):", "        for c in range(w.H.shape[1]):", "            w.H[r, c] = 0.0"]
    for i, o in enumerate(obs):
        j += [f"    if w.active[{i}] == 1:", f"        _jacobian_{i}(w, {lay.slot0[i]}, {lay.aux0[i]})"]
    a = ["", "", "@jit", "def after_update(ep, w, out, par):",
         '    """Per-observation bookkeeping after the update (every epoch)."""']
    n_after = 0
    for i, o in enumerate(obs):
        if o.after_update is not None:
            a.append(f"    _after_update_{i}(ep, w, out, par[{i}], {lay.slot0[i]}, {lay.mem0[i]})")
            n_after += 1
    if not n_after:
        a.append("    return")
    head = ['"""Generated by estimator.kernels from the observation registry: do not edit.', "",
            "Observations (registry order = processing order): " + ", ".join(names) + '."""']
    return "\n".join(head + imp + b + p + j + a) + "\n"


def kernel_source(lay: Layout, filt: str, smooth: bool = True) -> str:
    """The generated module's text: dispatch section, the loop template, the filter binding and
    ``SMOOTH`` (a compile-time constant: numba prunes the smoother's branches of a filter-only kernel,
    so a run that does not smooth does not compile the smoother's stages)."""
    if filt not in ("ukf", "ekf"):
        raise ValueError(f"filter must be 'ukf' or 'ekf', got {filt!r}")
    here = Path(__file__).resolve().parent
    template = (here / "loop_template.py").read_text()
    return (_dispatch_source(lay) + f"\n\nSMOOTH = {bool(smooth)}\n\n# " + "-" * 75 + " loop_template.py\n"
            + template + f"\n\n_predict, _update = predict_{filt}, update_{filt}\n")


def _dependency_hash(lay: Layout, text: str) -> str:
    h = hashlib.sha256(text.encode())
    here = Path(__file__).resolve().parent
    files = [here / f for f in _DEPENDS] + [here / "observations" / "base.py", here / "observations" / "_util.py"]
    import navcore.nbgeo
    files.append(Path(navcore.nbgeo.__file__))
    for o in lay.observations:
        for role in ("candidates", "predict", "jacobian", "after_update"):
            fn = getattr(o, role)
            if fn is not None:
                files.append(Path(inspect.getfile(getattr(fn, "py_func", fn))))
    for f in sorted(set(files)):
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def kernel(lay: Layout, filt: str, smooth: bool = True):
    """The compiled-kernel module for this observation set, filter and smoothing (generated on
    first use)."""
    with _LOCK:
        return _kernel(lay, filt, bool(smooth))


def _kernel(lay: Layout, filt: str, smooth: bool):
    text = kernel_source(lay, filt, smooth)
    key = _dependency_hash(lay, text)
    name = f"pigtwin_kernel_{filt}{'_smooth' if smooth else ''}_{key}"
    mod = _LOADED.get(name)
    if mod is not None:
        return mod
    d = kernel_dir() / key
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"{name}.py"
    if not path.exists() or path.read_text() != text:
        tmp = d / f".{name}.{os.getpid()}.tmp"
        tmp.write_text(text)
        os.replace(tmp, path)          # same text -> same file: numba's cache index stays valid
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    marker = d / f".compiled_{filt}_{hashlib.sha1(os.environ.get('NUMBA_CACHE_DIR', '').encode()).hexdigest()[:8]}"
    mod._compiled_marker = marker
    mod._announce = not marker.exists()
    _LOADED[name] = mod
    return mod


def announce_compile(mod, filt: str, stream=None) -> float | None:
    """Print once that the filter is being compiled (first use on this machine); returns t0."""
    if not getattr(mod, "_announce", False):
        return None
    stream = stream or sys.stderr
    print(f"pigtwin: compiling the {filt.upper()} filter kernels (first use on this machine, about "
          f"{EXPECTED_COMPILE_S[filt]} s on an idle 2-core machine; cached for later runs)", file=stream, flush=True)
    return time.perf_counter()


def compiled(mod) -> None:
    """Record that this kernel is compiled and cached (no announcement next time)."""
    if getattr(mod, "_announce", False):
        mod._announce = False
        try:
            mod._compiled_marker.write_text("")
        except OSError:
            pass


# ----------------------------------------------------------------------------- Python-side evaluation
def _eval_work(lay: Layout, C_nb, v, nx: int):
    """A work record at navigator attitude C_nb and velocity v[:3]; v[3:6] (if given) is the
    pendulums' kinematic acceleration u = a_b / g (their aux values)."""
    import numpy as np

    from .stages import make_work
    w = make_work(nx, lay.n_slots, len(lay.observations), lay.n_aux, lay.n_mem)
    v = np.asarray(v, float)
    w.C_nb[:, :] = np.asarray(C_nb, float)
    w.v_n[:] = v[:3]
    if "pendulum" in lay.names and v.shape[0] >= 6:
        a0 = lay.aux0[lay.index("pendulum")]
        w.aux[a0:a0 + 3] = v[3:6]
    return w


def observe_np(x, C_nb, v, observations=None):
    """Every observation's nonlinear h(x) (registry slot order) at the navigator's C_nb, v[:3]
    (v[3:6] = the pendulums' u = a_b / g when given); h(0) = 0."""
    import numpy as np

    from .observations import layout
    from .stages import N_NOISE, ukf_sigma_point
    lay = layout(observations)
    x = np.asarray(x, float)
    w = _eval_work(lay, C_nb, v, x.shape[0])
    w.xm[:] = x
    ukf_sigma_point(w, 0, 1.0, x.shape[0] + N_NOISE)      # centre point: xs = x, true-state view
    for o, s0, a0 in zip(lay.observations, lay.slot0, lay.aux0):
        o.predict(w, s0, a0)
    return np.array(w.hv[:lay.n_slots])


def jacobian_np(C_nb, v, nx=15, observations=None):
    """Every observation's analytic Jacobian rows at x = 0 (n_slots x nx)."""
    import numpy as np

    from .observations import layout
    lay = layout(observations)
    w = _eval_work(lay, C_nb, v, nx)
    for o, s0, a0 in zip(lay.observations, lay.slot0, lay.aux0):
        o.jacobian(w, s0, a0)
    return np.array(w.H)
