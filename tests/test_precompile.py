"""estimator.precompile compiles, in a second process, stages the estimating process then loads from
the cache: its signatures must be the ones the loop uses (a wrong one would be compiled for nothing)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))


_PROBE = r'''
import sys
sys.path.insert(0, sys.argv[1])
from test_filters_common import matched_config, synth_logs
from estimator import precompile
from estimator.runner import estimate
logs, init, truth, _ = synth_logs(31)
bad = []
for filt in ("ukf", "ekf"):
    estimate(logs, init, matched_config(filter=filt, smooth=True), unaided=True)
    todo = precompile.stage_signatures(filt, True)
    assert len(todo) >= 10
    for fn, sig in todo:
        if tuple(sig) not in [tuple(s) for s in fn.signatures]:
            bad.append((filt, fn.py_func.__name__))
print("BAD", bad)
'''


@pytest.mark.slow
def test_precompiled_signatures_are_the_loops(tmp_path):
    """In a fresh numba cache (one process), the loop compiles every (stage, signature) that
    estimator.precompile lists, for the UKF and the EKF with the smoother (about a minute)."""
    import os
    import subprocess
    here = Path(__file__).resolve().parent
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nb"), PIGTWIN_CACHE=str(tmp_path / "pc"),
               PIGTWIN_PRECOMPILE="0")
    r = subprocess.run([sys.executable, "-c", _PROBE, str(here)], capture_output=True, text=True, env=env,
                       cwd=str(here.parent), timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "BAD []" in r.stdout, r.stdout[-2000:]


def test_not_started_when_compiled_or_switched_off(monkeypatch):
    from estimator import precompile

    class Mod:                       # a kernel module that is compiled already
        _announce = False
        __file__ = __file__
    assert precompile.start(Mod, "ukf", False) is False
    Mod._announce = True
    monkeypatch.setenv("PIGTWIN_PRECOMPILE", "0")
    assert precompile.start(Mod, "ukf", False) is False
