"""Issue 16: bends from the gyros and the line distance, bending strain, bend scores >= 3 deg."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from estimator.bends import (bends_from_logs, curvature_profile, detect_bends, gyro_attitude_table,
                             gyro_bend_angles, line_distance)
from estimator.strain import DEFAULT_OD_M, strain_errors, strain_profile, true_strain_profile
from navcore import geodesy as geo
from navcore import schema
from navcore.rotations import dcm_from_euler, quat_from_dcm
from navcore.seeds import stream
from scenarios.score import score_bends

ROOT = Path(__file__).resolve().parents[1]
BENDS_V1 = ROOT / "pipelines" / "bends-v1"
LAT0 = math.radians(41.7)


def _turn_run(angle_deg=90.0, radius_m=1.5, v=1.0, rate_hz=200.0, straight_m=10.0, arw=0.0, seed=3):
    """A level pig heading north at v on a straight, a left turn of angle_deg at radius_m, a straight.
    Returns (solution table at 100 Hz with the true attitude, IMU time, IMU increments with Earth rate,
    true turn start/end arclength)."""
    ang = math.radians(angle_deg)
    l_b = radius_m * ang
    total = 2 * straight_m + l_b
    t_imu = np.arange(0.0, total / v + 1e-9, 1.0 / rate_hz)
    s = v * t_imu
    # heading (clockwise from north) decreases in a left turn
    frac = np.clip((s - straight_m) / l_b, 0.0, 1.0)
    heading = -ang * frac
    dt = 1.0 / rate_hz
    dth = np.zeros((len(t_imu), 3))
    dth[1:, 2] = -np.diff(heading)          # the exact increments about body z (up): a left turn is +
    c_nb = dcm_from_euler(np.zeros_like(heading), np.zeros_like(heading), np.mod(heading, 2 * math.pi))
    w_ie_b = np.einsum("kji,j->ki", c_nb, geo.earth_rate_n(np.array(LAT0)))
    dth[1:] += w_ie_b[1:] * dt
    if arw > 0:
        dth[1:] += stream(seed, "turn-arw").normal(0.0, arw * math.sqrt(dt), (len(t_imu) - 1, 3))
    k = slice(None, None, 2)                         # a 100 Hz solution
    q = quat_from_dcm(c_nb[k])
    n_e = np.cumsum(np.r_[0.0, -np.sin(heading[k][1:]) * np.diff(s[k])])
    n_n = np.cumsum(np.r_[0.0, np.cos(heading[k][1:]) * np.diff(s[k])])
    sol = {"time_s": t_imu[k], "arclength_m": s[k], "lat_rad": LAT0 + n_n / 6.37e6,
           "lon_rad": 2.1 + n_e / (6.37e6 * math.cos(LAT0)), "height_m": np.zeros_like(s[k]),
           "heading_rad": np.mod(heading[k], 2 * math.pi), "pitch_rad": np.zeros_like(s[k]),
           "roll_rad": np.zeros_like(s[k]), "q_x": q[:, 0], "q_y": q[:, 1], "q_z": q[:, 2], "q_w": q[:, 3],
           "vel_e_mps": -v * np.sin(heading[k]), "vel_n_mps": v * np.cos(heading[k]),
           "vel_u_mps": np.zeros_like(s[k])}
    for a in "xyz":
        sol[f"gyro_bias_{a}_radps"] = np.zeros_like(s[k])
    return sol, t_imu, dth, (straight_m, straight_m + l_b)


def test_gyro_angle_of_a_90_deg_elbow_with_earth_rate():
    """The gyros' own tangent and angle across a 90 deg 5D elbow: Earth rate removed, the angle to 0.02 deg,
    the bend found where it is and to the left."""
    sol, t, dth, (s0, s1) = _turn_run(90.0, 1.5)
    g = gyro_attitude_table(sol, t, dth)
    dh = np.degrees(np.abs(np.remainder(g["heading_rad"] - sol["heading_rad"] + np.pi, 2 * np.pi) - np.pi))
    assert dh.max() < 0.02
    prof = curvature_profile(g)
    b = detect_bends(g, profile=prof)
    assert len(b["bend_id"]) == 1
    # a spoilt attitude in the solution (e.g. a filter gone wrong in the elbow) does not reach the gyro angle
    bad = dict(sol, heading_rad=sol["heading_rad"] + np.where(sol["arclength_m"] > s1, 0.2, 0.0))
    b = gyro_bend_angles(b, prof, bad, t, dth, k_floor=0.005)
    assert math.degrees(b["angle_rad"][0]) == pytest.approx(90.0, abs=0.02)
    assert b["direction"][0] == "left"
    assert 0.5 * (b["s_start_m"][0] + b["s_end_m"][0]) == pytest.approx(0.5 * (s0 + s1), abs=0.05)


def test_gyro_angle_noise_is_the_datasheet_arw():
    """With a white angle random walk N on the gyros, a 3 deg field bend at 40D (R 12 m) is found
    and its angle error is within 4 sigma of N x sqrt(window time) (the two 1 m straight averages)."""
    arw = math.radians(3.0) / 60.0                        # 3 deg/sqrt(h): yang2012-mems
    sol, t, dth, _ = _turn_run(3.0, 12.0, arw=arw, seed=5)

    class Logs:
        meta = {}
        odometer = None
        imu = {"time_s": t, **{f"dtheta_{a}_rad": dth[:, i] for i, a in enumerate("xyz")},
               **{f"dvel_{a}_mps": np.zeros(len(t)) for a in "xyz"}}

    b, _ = bends_from_logs(sol, Logs(), gyro_arw_radps_rthz=arw)
    assert len(b["bend_id"]) == 1
    # error of the difference of two 1 s means of an integrated white noise across ~2.6 s: ~N sqrt(2.6 s)
    sigma = arw * math.sqrt(2.6)
    assert abs(b["angle_rad"][0] - math.radians(3.0)) < 4 * sigma


def test_line_distance_bridges_a_wheel_slip_and_ignores_a_runaway_filter():
    """1 m/s for 60 s; the wheel stops for 4 s at t = 20 s (slip) and the filter's velocity runs away to
    9 m/s for 5 s at t = 40 s while the wheel rolls: the line distance is right to 0.1 m at the end,
    the odometer alone 4 m short."""
    t = np.arange(0.0, 60.0, 0.01)
    true_s = t.copy()
    odo = true_s - np.clip(t - 20.0, 0.0, 4.0)
    v_sol = np.where((t > 40.0) & (t < 45.0), 9.0, 1.0)
    sol = {"time_s": t, "heading_rad": np.zeros_like(t), "pitch_rad": np.zeros_like(t),
           "vel_e_mps": np.zeros_like(t), "vel_n_mps": v_sol, "vel_u_mps": np.zeros_like(t)}
    d = line_distance(sol, t, odo)
    assert odo[-1] == pytest.approx(true_s[-1] - 4.0, abs=0.02)
    assert d[-1] == pytest.approx(true_s[-1], abs=0.1)
    assert np.abs(d - true_s).max() < 0.15


def test_strain_is_curvature_times_outer_radius_on_bends_v1():
    """The exact bends-v1 centreline: in the middle of each bend the total strain is D_o / (2 R) to 1 %,
    horizontal for a horizontal bend, vertical for a vertical one; its error against the labels is
    only at the bends' smoothed ends."""
    if not (BENDS_V1 / "centreline.parquet").exists():
        pytest.skip("pipelines/bends-v1 not built")
    c = schema.read_table(BENDS_V1 / "centreline.parquet", "centreline")
    lb = schema.read_table(BENDS_V1 / "labels" / "bends.parquet", "bends")
    s = np.asarray(c["s_m"], float)
    sol = {"time_s": s, "arclength_m": s, "lat_rad": c["lat_rad"], "lon_rad": c["lon_rad"],
           "height_m": c["height_m"], "heading_rad": c["heading_rad"], "pitch_rad": c["pitch_rad"]}
    st = strain_profile(curvature_profile(sol), DEFAULT_OD_M)
    schema.validate("strain", st)
    tr = true_strain_profile(lb, st["s_m"], DEFAULT_OD_M)
    for i in range(len(lb["bend_id"])):
        a, b, r = lb["s_start_m"][i], lb["s_end_m"][i], lb["radius_m"][i]
        m = (st["s_m"] > a + 0.15) & (st["s_m"] < b - 0.15)
        if not m.any():
            continue
        assert np.allclose(st["strain_total"][m], 0.5 * DEFAULT_OD_M / r, rtol=0.01)
        assert np.allclose(st["strain_h"][m], tr["strain_h"][m], rtol=0.02, atol=1e-4)
        assert np.allclose(st["strain_v"][m], tr["strain_v"][m], rtol=0.02, atol=1e-4)
    e = strain_errors(lb, st, DEFAULT_OD_M)
    field = [x for x in e["bends"] if abs(x["angle_deg"] - 3.0) < 0.01]
    assert len(field) == 2 and all(x["strain_true"] == pytest.approx(0.5 * DEFAULT_OD_M / 12.0) for x in field)
    # smoothing the step over 0.2 m: the in-bend mean is within 20 % of the plateau for the 0.63 m bend
    assert all(abs(x["strain_est_mean_in_bend"] / x["strain_true"] - 1) < 0.2 for x in field)


def test_bend_scores_count_bends_of_3_deg_and_more():
    """A labelled 2 deg bend is neither a miss when not found nor a false bend when found."""
    tb = {"bend_id": np.arange(3), "s_start_m": np.array([10.0, 30.0, 50.0]), "s_end_m": np.array([11.0, 31.0, 52.0]),
          "angle_rad": np.radians([90.0, 2.0, 3.0])}
    found = {"bend_id": np.arange(3), "s_start_m": np.array([10.2, 30.0, 50.1]),
             "s_end_m": np.array([11.2, 31.0, 52.1]), "angle_rad": np.radians([89.0, 2.1, 3.2])}
    sc = score_bends(tb, found)
    assert sc["bends_true"] == 2 and sc["bends_found"] == 2 and sc["bend_recall"] == 1.0
    assert sc["bend_precision"] == 1.0 and sc["bends_not_scored"] == 1
    assert sc["bend_angle_error_rms_deg"] == pytest.approx(math.sqrt((1.0 + 0.04) / 2), rel=1e-6)
    assert sc["bend_location_error_rms_m"] == pytest.approx(math.sqrt((0.2 ** 2 + 0.1 ** 2) / 2), rel=1e-6)
    sc = score_bends(tb, {k: v[[0]] for k, v in found.items()})
    assert sc["bend_recall"] == 0.5 and sc["bend_precision"] == 1.0


def test_estimate_refuses_a_bad_outer_diameter(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "estimate", str(tmp_path), "--out",
                        str(tmp_path / "o"), "--pipe-od-m", "-1"], capture_output=True, text=True)
    assert r.returncode == 2 and "--pipe-od-m" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_line_distance_in_an_elbow_uses_the_solution_speed_not_in_a_field_bend():
    """The wheel reads 10 % slow for 2 s while the gyros say the pig turns at 1 rad/s (a 1 m radius elbow
    at 1 m/s): the solution's speed is used there (the chainage 0.2 m better); the same under-read in a
    36.5 m radius bend (the seed track) is kept, since only elbows (radius < 10 D_o) make a wheel skid."""
    t = np.arange(0.0, 40.0, 0.01)
    in_bend = (t > 20.0) & (t < 22.0)
    odo = np.cumsum(np.r_[0.0, np.where(in_bend[1:], 0.9, 1.0) * np.diff(t)])
    sol = {"time_s": t, "heading_rad": np.zeros_like(t), "pitch_rad": np.zeros_like(t),
           "vel_e_mps": np.zeros_like(t), "vel_n_mps": np.ones_like(t), "vel_u_mps": np.zeros_like(t)}
    elbow = (t, np.where(in_bend, 1.0, 0.0))
    field = (t, np.where(in_bend, 1.0 / 36.5, 0.0))
    d_elbow = line_distance(sol, t, odo, turn=elbow, elbow_radius_m=3.0)
    d_field = line_distance(sol, t, odo, turn=field, elbow_radius_m=3.0)
    assert d_elbow[-1] == pytest.approx(t[-1], abs=0.02)
    assert d_field[-1] == pytest.approx(odo[-1], abs=0.02) and odo[-1] == pytest.approx(t[-1] - 0.2, abs=0.02)


def _clipped_logs(t, dth, dvel):
    lim = math.radians(150.0) * np.diff(t, prepend=t[0])
    clipped = np.clip(dth, -lim[:, None], lim[:, None])
    ds = {"gyro": {"arw_deg_rth": 3.0, "bias_instability_deg_h": 72.0, "range_deg_s": 150.0},
          "accel": {"vrw_ug_rthz": 110.0, "bias_instability_ug": 100.0, "range_g": 1.7}}

    class Logs:
        meta = {"imu_datasheet": ds}
        odometer = None
        imu = {"time_s": t, **{f"dtheta_{a}_rad": clipped[:, i] for i, a in enumerate("xyz")},
               **{f"dvel_{a}_mps": dvel[:, i] for i, a in enumerate("xyz")}}
    return Logs()


def _level_clipped_turn(angle_deg, radius_m, v):
    sol, t, dth, _ = _turn_run(angle_deg, radius_m, v=v)
    dvel = np.zeros((len(t), 3))
    dvel[1:, 2] = 9.80665 * np.diff(t)                 # level, constant speed: f = (0, 0, g)
    return sol, _clipped_logs(t, dth, dvel)


def test_a_horizontal_bend_the_gyro_clipped_in_is_flagged_and_reads_low():
    """A 90 deg 1.5D elbow (R 0.45 m) at 3 m/s turns at 382 deg/s; a 150 deg/s gyro (the yang2012-mems
    datasheet range) clips: the heading change (nothing else sees it) comes out at about 150/382 of
    90 deg and the bend gets a note. With the fitting angles that reading is only a lower bound: the
    smallest fitting over it is 45 deg, and the note says it may be 90 (the gyro cannot tell)."""
    sol, logs = _level_clipped_turn(90.0, 0.45, 3.0)
    notes = []
    b, _ = bends_from_logs(sol, logs, notes=notes, elbow_angles_deg=None)
    assert len(b["bend_id"]) == 1 and len(notes) == 1 and "clipped" in notes[0]
    assert math.degrees(b["angle_rad"][0]) == pytest.approx(90.0 * 150.0 / math.degrees(3.0 / 0.45), rel=0.05)
    notes = []
    b, _ = bends_from_logs(sol, logs, notes=notes)
    assert math.degrees(b["angle_rad"][0]) == pytest.approx(45.0) and "or 90" in notes[0]


def test_a_clipped_elbow_gets_the_smallest_fitting_angle_over_the_gyros_lower_bound():
    """A 90 deg 3D elbow (R 0.9 m) at 3 m/s: 191 deg/s against the 150 deg/s range, so the gyros read about
    90 x 150 / 191 = 71 deg, over the 45 deg fitting: the bend is reported as the 90 deg fitting. The same
    elbow at 1 m/s (64 deg/s) does not clip and keeps its measured angle."""
    sol, logs = _level_clipped_turn(90.0, 0.9, 3.0)
    notes = []
    raw, _ = bends_from_logs(sol, logs, elbow_angles_deg=None)
    assert math.degrees(raw["angle_rad"][0]) == pytest.approx(90.0 * 150.0 / math.degrees(3.0 / 0.9), rel=0.05)
    b, _ = bends_from_logs(sol, logs, notes=notes)
    assert len(b["bend_id"]) == 1 and math.degrees(b["angle_rad"][0]) == 90.0
    assert b["radius_m"][0] == pytest.approx((b["s_end_m"][0] - b["s_start_m"][0]) / (0.5 * math.pi))
    assert "angle 90 deg" in notes[0] and "or 180" in notes[0]
    sol, logs = _level_clipped_turn(90.0, 0.9, 1.0)
    notes = []
    b, _ = bends_from_logs(sol, logs, notes=notes)
    assert not notes and math.degrees(b["angle_rad"][0]) == pytest.approx(90.0, abs=0.3)
    assert math.degrees(b["angle_rad"][0]) != 90.0


def test_a_vertical_bend_the_gyro_clipped_in_gets_its_pitch_from_the_accelerometers():
    """A 45 deg climb through a 3D elbow (R 0.9 m) at 3 m/s: 191 deg/s about body y, clipped at 150 deg/s
    (the gyros alone give ~35 deg); the accelerometers on the straights either side (f = g (sin p, 0,
    cos p) at constant speed) give the pitch change: 45 deg to 0.1 deg."""
    v, r, ang = 3.0, 0.9, math.radians(45.0)
    sol, t, _, (s0, s1) = _turn_run(45.0, r, v=v)
    s = v * t
    pitch = ang * np.clip((s - s0) / (s1 - s0), 0.0, 1.0)
    c_nb = dcm_from_euler(np.zeros_like(pitch), pitch, np.zeros_like(pitch))
    dth = np.zeros((len(t), 3))
    dth[1:, 1] = -np.diff(pitch)                      # nose up is a negative rotation about body y (left)
    dth[1:] += np.einsum("kji,j->ki", c_nb, geo.earth_rate_n(np.array(LAT0)))[1:] * np.diff(t)[:, None]
    dvel = np.zeros((len(t), 3))
    dvel[1:] = 9.80665 * np.stack([np.sin(pitch), np.zeros_like(pitch), np.cos(pitch)], 1)[1:] * np.diff(t)[:, None]
    k = slice(None, None, 2)
    q = quat_from_dcm(c_nb[k])
    sol = dict(sol, heading_rad=np.zeros_like(s[k]), pitch_rad=pitch[k], q_x=q[:, 0], q_y=q[:, 1], q_z=q[:, 2],
               q_w=q[:, 3], lat_rad=LAT0 + np.cumsum(np.r_[0.0, np.cos(pitch[k][1:]) * np.diff(s[k])]) / 6.37e6,
               lon_rad=np.full_like(s[k], 2.1), height_m=np.cumsum(np.r_[0.0, np.sin(pitch[k][1:]) * np.diff(s[k])]),
               vel_e_mps=np.zeros_like(s[k]), vel_n_mps=v * np.cos(pitch[k]), vel_u_mps=v * np.sin(pitch[k]))
    notes = []
    b, _ = bends_from_logs(sol, _clipped_logs(t, dth, dvel), notes=notes, elbow_angles_deg=None)
    assert len(b["bend_id"]) == 1 and len(notes) == 1
    assert math.degrees(b["angle_rad"][0]) == pytest.approx(45.0, abs=0.1)
    b0, _ = bends_from_logs(sol, _clipped_logs(t, dth, dvel), clipped_pitch=False, elbow_angles_deg=None)
    assert math.degrees(b0["angle_rad"][0]) < 40.0


def _heading_rate_run(kappa_of_s, length_m=40.0, ds=0.01):
    """A level line whose heading turns at kappa(s) [1/m]; solution table at 1 m/s."""
    s = np.arange(0.0, length_m, ds)
    heading = np.cumsum(np.r_[0.0, kappa_of_s(s[1:]) * ds])
    n_e = np.cumsum(np.r_[0.0, np.sin(heading[1:]) * ds])
    n_n = np.cumsum(np.r_[0.0, np.cos(heading[1:]) * ds])
    return {"time_s": s.copy(), "arclength_m": s, "lat_rad": LAT0 + n_n / 6.37e6,
            "lon_rad": 2.1 + n_e / (6.37e6 * math.cos(LAT0)), "height_m": np.zeros_like(s),
            "heading_rad": heading, "pitch_rad": np.zeros_like(s)}


def test_a_run_of_bridged_noise_peaks_whose_mean_curvature_is_under_the_threshold_is_no_bend():
    """A slow drift at 0.8 x the 0.01 1/m threshold with a 0.6 m wiggle of 0.5 x it on top, over 8 m: the
    curvature crosses the threshold every 0.6 m and the gaps are bridged, but the stretch turns by
    0.8 x 0.01 x 8 m = 3.7 deg over 8 m, a mean under the threshold: not reported. The same wiggle on a
    3 x threshold arc (13.8 deg over 8 m) is one bend of that angle."""
    thr = 0.01

    def drift(level):
        def k(s):
            on = (s > 16.0) & (s < 24.0)
            return np.where(on, thr * (level + 0.5 * np.sin(2 * math.pi * s / 0.6)), 0.0)
        return k

    b = detect_bends(_heading_rate_run(drift(0.8)), max_radius_m=1.0 / thr)
    assert len(b["bend_id"]) == 0
    b = detect_bends(_heading_rate_run(drift(3.0)), max_radius_m=1.0 / thr)
    assert len(b["bend_id"]) == 1
    assert math.degrees(b["angle_rad"][0]) == pytest.approx(math.degrees(3.0 * thr * 8.0), abs=0.3)


def _slip_or_stuck(stuck: bool):
    """0.5 m/s for 80 s; from t = 40 s for 12 s the wheel reads 0.02 m/s and the filter's speed follows it.
    Slip: the pig keeps moving (its cups rub the wall: specific force std 0.1 m/s^2). Stuck: it stands
    (the accelerometers read their noise, 0.01 m/s^2)."""
    t = np.arange(0.0, 80.0, 0.01)
    bad = (t >= 40.0) & (t < 52.0)
    v_true = np.where(bad & stuck, 0.0, 0.5)
    v_wheel = np.where(bad, 0.02, v_true)
    true_s = np.r_[0.0, np.cumsum(v_true[:-1] * 0.01)]
    odo = np.r_[0.0, np.cumsum(v_wheel[:-1] * 0.01)]
    sol = {"time_s": t, "heading_rad": np.zeros_like(t), "pitch_rad": np.zeros_like(t),
           "vel_e_mps": np.zeros_like(t), "vel_n_mps": v_wheel, "vel_u_mps": np.zeros_like(t)}
    rng = stream(5, "slip-accel")
    sig = np.where(bad & stuck, 0.01, 0.1) / math.sqrt(3.0)
    f = rng.normal(0.0, 1.0, (len(t), 3)) * sig[:, None] + np.array([0.0, 0.0, 9.80665])
    return sol, t, odo, true_s, (t, f)


def test_line_distance_a_long_slow_slip_moves_at_the_flow_speed_a_stuck_pig_does_not():
    """A 12 s slip the filter cannot tell from a slow pig: the chainage at the flow speed of the rolling
    bins around it (0.5 m/s), right to 0.05 m where the wheel alone is 5.76 m short. A pig stuck for the same
    12 s (quiet accelerometers) keeps the wheel's reading."""
    sol, t, odo, true_s, acc = _slip_or_stuck(False)
    assert true_s[-1] - odo[-1] == pytest.approx(12 * 0.48, abs=0.02)
    d = line_distance(sol, t, odo, accel=acc)
    assert d[-1] == pytest.approx(true_s[-1], abs=0.05)
    d_off = line_distance(sol, t, odo, accel=acc, flow_s=0.0)
    assert true_s[-1] - d_off[-1] > 5.0
    sol, t, odo, true_s, acc = _slip_or_stuck(True)
    d = line_distance(sol, t, odo, accel=acc)
    assert d[-1] == pytest.approx(true_s[-1], abs=0.3)     # the wheel's 0.24 m creep over the stop
    assert line_distance(sol, t, odo)[-1] - true_s[-1] > 5.0   # without the accelerometers: moved on
