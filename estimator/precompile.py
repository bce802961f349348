"""First use on a machine: compile part of the filter in a second process (issue 12).

numba compiles one function at a time, under a global lock, in the process that needs it. The first
``pigtwin estimate`` on a machine therefore spends ~35 s on one core compiling the filter's ~60
functions while the other core idles. When the filter's kernel is not compiled yet, ``estimate``
starts this module in a second process (``python -m estimator.precompile FILTER SMOOTH``), which
compiles into the same on-disk numba cache what the estimating process needs *last*: the work
record's constructors, the unaided mechanization (``estimate`` runs it after the filter), and the
loop's stages in the reverse of the order in which compiling the loop reaches them. The estimating
process compiles the loop from the top (``runner.run_filter`` compiles ``run_loop`` by signature
before it allocates anything) and, at every stage, loads what this process has already written or
compiles it itself. Nothing waits for anything: the same source gives the same code whichever
process compiles it, and a stage both compile is merely compiled twice.

It is a help, not a dependency: off with ``PIGTWIN_PRECOMPILE=0``, on a one-CPU machine, with
``NUMBA_DISABLE_JIT``, and once the kernel is compiled; on a busy machine it saves nothing.
``benchmarks/bench_compile.py`` measures the first estimate with and without it.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

__all__ = ["start", "stage_signatures"]


def stage_signatures(filt: str, smooth: bool) -> list:
    """(dispatcher, signature) of the stages this process compiles, first compiled first: the
    reverse of the order in which ``loop_template.run_loop``'s compilation reaches them. Builds one
    small work record (which compiles its constructors first)."""
    import numpy as np
    from numba import typeof, types

    from . import stages as S
    from .config import EstimatorConfig
    from .runner import loop_parameters

    w = S.make_work(15, 11, 5, 6, 4)
    out = S.make_out(4, 15, 11, 2)
    imu = S.ImuInput(np.zeros(4), np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 2)))
    lp = loop_parameters(EstimatorConfig(filter=filt, smooth=smooth), 15, 0, 2, 1.0, 1 if smooth else 0)
    W, O, I, LP = typeof(w), typeof(out), typeof(imu), typeof(lp)
    i64, f64 = types.int64, types.float64
    todo = [(S.epoch_reset, (W, f64)), (S.store, (W, O, i64)), (S.feedback, (W,)),
            (S.mark_readmitted, (W, O, i64, i64)), (S.rejection_timers, (W, O, i64))]
    if smooth:
        todo += [(S.smoother_close_node, (W, O, i64, i64))]
    if filt == "ukf":
        todo += [(S.ukf_finish, (W, O, i64, i64))]
        if smooth:
            todo += [(S.smoother_sums_ukf, (W, i64))]
        todo += [(S.ukf_update, (W, i64, LP, i64)), (S.ukf_sigma_point, (W, i64, f64, i64))]
    else:
        todo += [(S.ekf_update_row, (W, O, i64, i64, i64))]
        if smooth:
            todo += [(S.smoother_sums_ekf, (W, i64, f64, f64))]
        todo += [(S.ekf_start, (W,))]
    todo += [(S.readmit_rows, (W, i64, LP))]
    if smooth:
        todo += [(S.smoother_open_node, (W, O, i64)), (S.smoother_propagate, (W,))]
    todo += [(S.predict_ukf if filt == "ukf" else S.predict_ekf, (W, LP)), (S.epoch_model, (W, LP, I, i64))]
    return todo


def _unaided() -> None:
    """Compile the unaided mechanization (``mechanization.integrate``) on a tiny input."""
    import numpy as np

    from .mechanization import NavState, integrate
    t = np.arange(3) * 0.005
    integrate(t, np.zeros((3, 3)), np.zeros((3, 3)), NavState(0.0, 0.9, 0.1, 0.0, np.zeros(3),
                                                                 np.array([0.0, 0.0, 0.0, 1.0])))


def _lock(kernel_dir: Path, filt: str, smooth: bool) -> bool:
    """One precompiling process per kernel folder (an exclusive lock file, kept)."""
    try:
        fd = os.open(kernel_dir / f".precompile_{filt}{'_smooth' if smooth else ''}",
                     os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        os.close(fd)
        return True
    except OSError:
        return False


def start(mod, filt: str, smooth: bool) -> bool:
    """Start the second process for kernel module ``mod`` (``estimator.kernels.kernel``) when it is
    not compiled on this machine yet; returns whether one was started."""
    import numba

    if (os.environ.get("PIGTWIN_PRECOMPILE", "1") == "0" or numba.config.DISABLE_JIT
            or not getattr(mod, "_announce", False) or (os.cpu_count() or 1) < 2):
        return False
    if not _lock(Path(mod.__file__).parent, filt, smooth):
        return False
    root = str(Path(__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    try:
        subprocess.Popen([sys.executable, "-m", "estimator.precompile", filt, "1" if smooth else "0"], env=env,
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    except OSError:
        return False
    return True


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    filt, smooth = argv[0], argv[1] == "1"
    todo = stage_signatures(filt, smooth)       # compiles the record constructors first
    _unaided()
    for fn, sig in todo:
        fn.compile(sig)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
