"""Issue 16: the weld tally (estimator.welds), joint lengths and slips (estimator.joints), the
joint_length observation's corrected odometer, the pipe tally CSV, the estimate options and the scores.

Synthetic logs with closed-form answers: a pig at constant speed past girth welds every 12 m, each cup
kicking the body once per weld (a 10 ms half-sine of lateral specific force) on white accelerometer
noise of a known VRW; the odometer reads the true distance except where a slip is injected."""
from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from navcore.errors import InputError

RATE = 200.0
SPACING = 0.5          # cup spacing [m]
JOINT = 12.0           # joint length [m]
VRW = 1e-3             # accelerometer white noise [m/s^2/rtHz] (the filter default's order)


def _logs(speed=1.5, n_welds=8, slip=None, kick=3.0, seed=0):
    """IMU + odometer dicts of a straight run over welds at JOINT, 2 * JOINT, ...; slip = (t0, t1, lost)
    makes the wheel lose ``lost`` metres uniformly over [t0, t1]."""
    rng = np.random.default_rng(seed)
    length = JOINT * (n_welds + 1)
    t = np.arange(0.0, length / speed, 1.0 / RATE)
    dt = 1.0 / RATE
    f = rng.standard_normal((len(t), 2)) * VRW / math.sqrt(dt)         # white noise of VRW, per axis
    s_pig = speed * t
    for k in range(1, n_welds + 1):
        for offset in (+0.5 * SPACING, -0.5 * SPACING):                  # front cup first, then the rear
            tk = (k * JOINT - offset) / speed
            m = (t >= tk) & (t < tk + 0.01)
            f[m, 1] += kick * np.sin(np.pi * (t[m] - tk) / 0.01)
    odo = s_pig.copy()
    if slip is not None:
        t0, t1, lost = slip
        odo -= lost * np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    imu = {"time_s": t, "dvel_x_mps": np.zeros(len(t)), "dvel_y_mps": f[:, 0] * dt, "dvel_z_mps": f[:, 1] * dt}
    for a in "xyz":
        imu[f"dtheta_{a}_rad"] = np.zeros(len(t))
    return {"imu": imu, "odometer": {"time_s": t, "odo_distance_m": odo}, "meta": {}}, s_pig, t


def test_tally_finds_every_weld_pair_at_the_pig_centre():
    from estimator.welds import detect_welds

    logs, _s, _t = _logs()
    w = detect_welds(logs)
    keep = w["in_tally"]
    assert int(keep.sum()) == 8
    assert np.all(w["n_shocks"][keep] == 2)
    assert w["info"]["cup_spacing_m"] == pytest.approx(SPACING, abs=0.01)
    # the mean of the two kicks is where the pig centre was on the weld: within 1 cm (two samples at 1.5 m/s)
    np.testing.assert_allclose(w["distance_m"][keep], JOINT * np.arange(1, 9), atol=0.01)
    assert np.all(w["confidence"][keep] > 0.99)


def test_tally_rejects_background_without_kicks():
    from estimator.welds import detect_welds

    logs, _s, _t = _logs(kick=0.0)
    w = detect_welds(logs)
    assert int(np.sum(w["in_tally"])) == 0          # 5 sigma CFAR on white noise: no weld in 100 m


def test_joint_slip_found_with_its_distance_lost():
    from estimator.joints import joint_table, slips_table
    from estimator.welds import detect_welds

    # 0.5 m lost inside the 4th joint (between welds 3 and 4: s 36..48 m), away from its welds
    logs, _s, _t = _logs(slip=(40.0 / 1.5, 44.0 / 1.5, 0.5))
    w = detect_welds(logs)
    j = joint_table(w, nominal_m=JOINT)
    assert j["info"]["odometer_scale_error"] == pytest.approx(0.0, abs=1e-3)
    assert int(j["slip"].sum()) == 1 and bool(j["slip"][2])
    s = slips_table(j)
    assert len(s["slip_id"]) == 1
    assert s["distance_lost_m"][0] == pytest.approx(0.5, abs=0.02)
    assert s["t_start_s"][0] == pytest.approx(36.0 / 1.5, abs=0.05)
    assert s["t_end_s"][0] == pytest.approx(48.0 / 1.5, abs=0.05)
    # the learned nominal gives the same answer here (most joints do not slip)
    jl = joint_table(w)
    assert jl["info"]["nominal_m"] == pytest.approx(JOINT, abs=0.01)
    assert slips_table(jl)["distance_lost_m"][0] == pytest.approx(0.5, abs=0.03)


def test_odometer_scale_from_a_given_reference_and_no_false_slips():
    from estimator.joints import joint_table

    d = JOINT * np.arange(1, 11) * 1.004                       # a wheel reading 0.4 % long
    welds = {"time_s": np.arange(1.0, 11.0), "distance_m": d, "in_tally": np.ones(10, bool),
             "pair_spacing_m": np.full(10, SPACING)}
    j = joint_table(welds, nominal_m=JOINT)
    assert j["info"]["odometer_scale_error"] == pytest.approx(0.004, abs=1e-9)
    assert not j["slip"].any()
    np.testing.assert_allclose(j["odometer_factor"], 1.0 / 1.004)
    # a misplaced weld (+0.3 m) makes two neighbouring joints off by opposite amounts: not a slip
    d2 = d.copy()
    d2[4] += 0.3
    j2 = joint_table({**welds, "distance_m": d2}, nominal_m=JOINT)
    assert not j2["slip"].any()


def test_corrected_speed_makes_every_joint_its_reference():
    from estimator.joints import corrected_speed, joint_table
    from estimator.welds import detect_welds

    logs, _s, t = _logs(slip=(40.0 / 1.5, 41.0 / 1.5, 0.8))
    w = detect_welds(logs)
    j = joint_table(w, nominal_m=JOINT)
    t_ep = t[::2]
    d = np.interp(t_ep, logs["odometer"]["time_s"], logs["odometer"]["odo_distance_m"])
    v = np.r_[0.0, np.diff(d) / np.diff(t_ep)]
    vc, inside = corrected_speed(j, t_ep, v)
    dt = np.r_[0.0, np.diff(t_ep)]
    for a, b, ref in zip(j["t_start_s"], j["t_end_s"], j["reference_m"]):
        sl = (t_ep > a) & (t_ep <= b)
        # the interval ending at each epoch: the epochs cover the joint to within one epoch at each end
        assert float(np.sum(vc[sl] * dt[sl])) == pytest.approx(ref, abs=2 * 1.5 * 2 / RATE + 0.02)
    # the lost distance goes where the wheel was slow: the stalled stretch, not the rest of the joint
    slow = (t_ep > 40.0 / 1.5) & (t_ep <= 41.0 / 1.5)
    assert np.median(vc[slow]) == pytest.approx(1.5, rel=0.05)


def test_pipe_tally_csv_and_alignment(tmp_path):
    from estimator.joints import joint_table, read_pipe_tally

    p = tmp_path / "tally.csv"
    lengths = [11.8, 12.2, 12.05, 11.9, 12.3, 12.1]
    p.write_text("# construction records\njoint_id,length_m,sigma_m\n" +
                 "".join(f"{i},{x},\n" for i, x in enumerate(lengths)))
    tally = read_pipe_tally(p)
    np.testing.assert_allclose(tally["length_m"], lengths)
    assert np.all(tally["sigma_m"] > 0)
    # the run starts in the second joint: detected joints are tally joints 2..5
    d = np.cumsum([0.0] + lengths[2:])
    welds = {"time_s": np.arange(len(d), dtype=float), "distance_m": d, "in_tally": np.ones(len(d), bool),
             "pair_spacing_m": np.full(len(d), SPACING)}
    j = joint_table(welds, tally=tally)
    np.testing.assert_allclose(j["reference_m"], lengths[2:])
    assert not j["slip"].any()
    bad = tmp_path / "bad.csv"
    bad.write_text("joint,len\n1,12\n")
    with pytest.raises(InputError, match="length_m"):
        read_pipe_tally(bad)
    bad.write_text("length_m\n12\n-3\n")
    with pytest.raises(InputError, match="row 2"):
        read_pipe_tally(bad)


def test_estimate_options_checked():
    from estimator.cli import _pipeline_options

    ns = argparse.Namespace(joint_length_m=-1.0, no_welds=False, joint_length=False, pipe_tally=None)
    with pytest.raises(InputError, match="--joint-length-m"):
        _pipeline_options(ns)
    ns = argparse.Namespace(joint_length_m=None, no_welds=True, joint_length=True, pipe_tally=None)
    with pytest.raises(InputError, match="--joint-length"):
        _pipeline_options(ns)
    ns = argparse.Namespace(joint_length_m=12.0, no_welds=False, joint_length=True, pipe_tally=None)
    assert _pipeline_options(ns) == {"use_joint_length": True, "joint_length_m": 12.0, "use_straight_joint": False}
    ns = argparse.Namespace(joint_length_m=None, no_welds=False, joint_length=False, pipe_tally=None,
                            straight_joint=True, joint_dogleg_deg=-0.5)
    with pytest.raises(InputError, match="--joint-dogleg-deg"):
        _pipeline_options(ns)
    ns = argparse.Namespace(joint_length_m=None, no_welds=True, joint_length=False, pipe_tally=None,
                            straight_joint=True, joint_dogleg_deg=None)
    with pytest.raises(InputError, match="--straight-joint"):
        _pipeline_options(ns)


def test_scores_closed_form():
    from scenarios.score import score_joint_slips, score_weld_detection

    truth = {"time_s": np.array([0.0, 100.0]), "arclength_m": np.array([0.0, 100.0])}
    true = {"s_m": np.array([12.0, 24.0, 36.0, 48.0, 150.0])}               # 150 m: not passed
    found = {"time_s": np.array([12.02, 24.0, 30.0, 47.9]), "distance_m": np.array([12.02, 24.0, 30.0, 47.9])}
    s = score_weld_detection(true, found, truth)
    assert (s["welds_true"], s["welds_found"], s["welds_matched"]) == (4, 4, 3)
    assert s["weld_recall"] == pytest.approx(0.75) and s["weld_precision"] == pytest.approx(0.75)
    assert s["weld_location_error_rms_m"] == pytest.approx(math.sqrt((0.02 ** 2 + 0 + 0.1 ** 2) / 3))
    lab = {"t_start_s": np.array([10.0, 10.5, 50.0]), "t_end_s": np.array([12.0, 11.0, 51.0]),
           "slip_distance_m": np.array([0.5, 0.4, 0.3])}                   # the 2nd is nested in the 1st
    rep = {"t_start_s": np.array([9.0, 70.0]), "t_end_s": np.array([20.0, 80.0]),
           "distance_lost_m": np.array([0.45, 0.25])}
    r = score_joint_slips(lab, rep)
    assert r["slips_true_over_min"] == 2 and r["slips_reported"] == 2
    assert r["slip_joint_recall"] == pytest.approx(0.5) and r["slip_joint_precision"] == pytest.approx(0.5)
    assert r["slip_lost_error_rms_m"] == pytest.approx(0.05)


def test_rejection_slips_where_the_joints_do_not_tell():
    from estimator.joints import rejection_slips

    t = np.arange(0.0, 30.0, 0.01)
    speed = np.full(t.size, 1.0)
    odo = t - 0.5 * np.clip(t - 10.0, 0.0, 1.0)                  # the wheel stalls half of [10, 11] s
    rej = (t >= 10.0) & (t <= 11.0)
    none = {"t_start_s": np.zeros(0), "t_end_s": np.zeros(0), "slip": np.zeros(0, bool)}
    s = rejection_slips(t, speed, np.full(t.size, 0.01), t, odo, rej, none)
    assert len(s["slip_id"]) == 1
    assert s["distance_lost_m"][0] == pytest.approx(0.5, abs=0.011)      # one epoch either side
    assert s["t_start_s"][0] == pytest.approx(10.0, abs=0.02) and s["t_end_s"][0] == pytest.approx(11.0, abs=0.02)
    quiet = {"t_start_s": np.array([5.0]), "t_end_s": np.array([20.0]), "slip": np.array([False])}
    assert len(rejection_slips(t, speed, np.full(t.size, 0.01), t, odo, rej, quiet)["slip_id"]) == 0
    slipping = {**quiet, "slip": np.array([True])}
    assert len(rejection_slips(t, speed, np.full(t.size, 0.01), t, odo, rej, slipping)["slip_id"]) == 0
