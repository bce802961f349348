"""Issue 19 (twin speed): the garbage-collector pause of the physics loop and the friction-law switch.

The pause must not change the trajectory and must restore the collector's state; ``twin.cone_friction``
must reach pybullet (0 changes the run, 1 is the default run) and only take 0 or 1.
"""
from __future__ import annotations

import gc

import numpy as np
import pytest

from navcore.errors import InputError
from twin.config import DriveConfig, TwinConfig
from twin.pig import load_pig

SHORT = dict(start_s_m=20.0, max_time_s=1.5, settle_s=0.2)
DRIVE = DriveConfig(profile=((0.0, 1.0),), static_s=0.2, launch_accel_mps2=2.0)


def _run(twin: TwinConfig, progress=None):
    from twin.run import open_pipeline
    from twin.world import Twin

    pipe = open_pipeline("bends-v1")
    tw = Twin(pipe.cl, pipe.sections, load_pig("default"), twin, DRIVE, 1, pipe.bore_inscribed_m)
    try:
        return tw.run(progress=progress)
    finally:
        tw.close()


def test_gc_is_paused_in_the_loop_and_restored_after():
    seen = []
    was = gc.isenabled()
    try:
        gc.enable()
        res = _run(TwinConfig(**SHORT), progress=lambda s, t: seen.append(gc.isenabled()))
        assert seen and not any(seen)            # paused while stepping
        assert gc.isenabled()                    # restored
        gc.disable()
        res2 = _run(TwinConfig(**SHORT))
        assert not gc.isenabled()                # a caller's disabled collector stays disabled
    finally:
        (gc.enable if was else gc.disable)()
    assert res.steps == res2.steps and np.array_equal(res.raw, res2.raw)


def test_cone_friction_switch_reaches_pybullet():
    base = _run(TwinConfig(**SHORT))
    cone = _run(TwinConfig(cone_friction=1, **SHORT))
    pyramid = _run(TwinConfig(cone_friction=0, **SHORT))
    assert np.array_equal(base.raw, cone.raw)
    n = min(len(base.raw), len(pyramid.raw))
    assert not np.array_equal(base.raw[:n], pyramid.raw[:n])


@pytest.mark.parametrize("value", [2, 0.5, -1, "cone"])
def test_cone_friction_takes_only_0_or_1(value):
    from scenarios.spec import _parse_twin

    assert _parse_twin({"cone_friction": 0}, "x.yaml").cone_friction == 0
    with pytest.raises(InputError, match="cone_friction"):
        _parse_twin({"cone_friction": value}, "x.yaml")


def test_contact_processing_threshold_reaches_pybullet_and_keeps_the_run():
    """The default threshold (0.4 mm) only drops speculative manifold points that never act here: the run is the
    one with every point solved (0 = off); a threshold below the wheel's speculative points (1 um) changes it."""
    off = _run(TwinConfig(contact_processing_threshold_m=0.0, **SHORT))
    default = _run(TwinConfig(**SHORT))
    assert TwinConfig().contact_processing_threshold_m == 0.0004
    assert default.steps == off.steps and np.array_equal(default.raw, off.raw)
    tiny = _run(TwinConfig(contact_processing_threshold_m=1e-6, **SHORT))
    n = min(len(off.raw), len(tiny.raw))
    assert not np.array_equal(off.raw[:n], tiny.raw[:n])


def test_section_window_by_bisection_is_the_scan():
    # the twin's loading window (sections overlapping [lo, hi]) found by bisection on ordered sections must be
    # the set the plain scan finds, at and between section ends; unordered sections take the scan
    from twin.world import sections_in_window

    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 251):
        s0 = np.sort(rng.uniform(0.0, 1000.0, n))
        s1 = np.maximum.accumulate(s0 + rng.uniform(0.0, 80.0, n))      # overlapping, both ends ordered
        s0l, s1l = s0.tolist(), s1.tolist()
        probes = np.r_[s0, s1, rng.uniform(-50.0, 1100.0, 200)]
        for lo in probes:
            for w in (0.0, 3.0, 40.0):
                scan = {i for i in range(n) if s1l[i] >= lo and s0l[i] <= lo + w}
                assert sections_in_window(s0l, s1l, float(lo), float(lo + w)) == scan
                assert sections_in_window(s0l, s1l, float(lo), float(lo + w), ordered=True) == scan
    s0l, s1l = [10.0, 0.0, 20.0], [20.0, 10.0, 30.0]                     # unordered: the scan
    assert sections_in_window(s0l, s1l, 5.0, 12.0) == {0, 1}
