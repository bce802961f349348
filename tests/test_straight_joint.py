"""Issue 16: the straight-joint constraint (estimator.observations.straight_joint)."""
from __future__ import annotations

import numpy as np
import pytest

from _lines import analytic_line, position_errors

D = np.deg2rad


def _line():
    """0.3 m ID, straights of 120-200 m with two field bends and a 90 deg elbow, 1.2 m/s, 10 s static."""
    from sensors.trajectory import hbend, straight, vbend
    d_m = 0.3
    segs = (straight(150.0), hbend(D(7.0), 30 * d_m * D(7.0)), straight(200.0), vbend(D(-6.0), 25 * d_m * D(6.0)),
            straight(120.0), hbend(D(-90.0), 3 * d_m * D(90.0)), straight(180.0))
    return analytic_line(segs, lat_deg=48.0, heading_deg=115.0, speed_mps=1.2)


def _h_rms(tab, truth):
    e = position_errors(tab, truth)
    return e["h"], e["nees"]


@pytest.fixture(scope="module")
def line_logs():
    from estimator.io import Logs
    from sensors.logs import simulate_logs

    truth = _line()
    tables, meta = simulate_logs(truth, {"imu": "yang2012-mems"}, 11)
    meta.setdefault("launch", {}).update({"lat_rad": truth["lat_rad"][0], "lon_rad": truth["lon_rad"][0],
                                          "height_m": truth["height_m"][0]})
    return truth, Logs(tables["imu"], tables["odometer"], tables["pendulum"], None, meta, "synthetic", "schema", ())


def test_windows_sit_between_the_shock_pairs_and_skip_the_gap_under_a_weld(monkeypatch):
    """Front / rear cup shocks 0.6 m apart at welds every 12 m at 1 m/s: one window per joint, from the rear
    cup's shock + margin to the next front cup's shock - margin; the 0.6 s gap with a weld between the cups
    (0.6 m < joint_min_m) is not a window."""
    from estimator.config import EstimatorConfig
    from estimator.observations import straight_joint as sj

    t = np.arange(0.0, 100.0, 0.005)
    odo = {"time_s": t, "odo_distance_m": t * 1.0}
    welds = np.arange(10.0, 95.0, 12.0)
    shocks = np.sort(np.r_[welds, welds + 0.6])
    monkeypatch.setattr(sj, "shock_times", lambda logs, tt, cfg: shocks)
    s, e = sj.joint_windows({"imu": {}, "odometer": odo}, t, EstimatorConfig())
    inner = (s > welds[0]) & (e < welds[-1])
    assert np.allclose(s[inner], welds[:-1] + 0.6 + sj.JOINT_MARGIN_S)
    assert np.allclose(e[inner], welds[1:] - sj.JOINT_MARGIN_S)
    assert not np.any((s < welds[:, None] + 0.6) & (e > welds[:, None]))     # never across a weld
    # before the first weld: 10 s of pipe, one window (shorter than JOINT_MAX_S)
    assert np.isclose(s[0], t[0] + sj.JOINT_MARGIN_S) and np.isclose(e[0], welds[0] - sj.JOINT_MARGIN_S)


def test_straight_joints_make_the_gyro_biases_observable(line_logs):
    """A weld-free line (windows: the straights cut into <= 30 s pieces joined into <= 60 s spans, the
    bends cut out by their own transients or rejected by the gate)
    with the seed's analog MEMS IMU: the constraint must cut the horizontal error of pigtwin's processing
    (EKF + smoother, heading as a consider state, datasheet noise) and keep it consistent."""
    from dataclasses import replace

    from estimator.config import EstimatorConfig
    from estimator.init import initialize
    from estimator.observations import straight_joint as sj
    from estimator.runner import estimate

    truth, logs = line_logs
    init = initialize(logs)
    base = EstimatorConfig(filter="ekf", smooth=True, heading_consider=True)
    off = estimate(logs, init, base, unaided=False)
    on = estimate(logs, init, replace(base, use_straight_joint=True), unaided=False)
    h0, n0 = _h_rms(off.filter_table, truth)
    h1, n1 = _h_rms(on.filter_table, truth)
    inn = on.innovations["straight_joint"]
    t_ep = np.asarray(inn["time_s"])
    used = np.asarray(inn["used"]).reshape(len(t_ep), -1).any(axis=1)
    rej = np.asarray(inn["rejected"]).reshape(len(t_ep), -1).any(axis=1)
    print(f"off h {h0:.2f} m nees {n0:.2f}; on h {h1:.2f} m nees {n1:.2f}; windows used {used.sum()}, "
          f"rejected {rej.sum()}")
    # every window the filter used is straight in the truth: the bends are cut out by their own lateral
    # transients or rejected by the gate
    tt = truth["time_s"]
    hd, pt = np.unwrap(truth["heading_rad"]), truth["pitch_rad"]
    t_imu = np.asarray(logs.imu["time_s"])
    s, e = sj.joint_windows(logs, t_imu, on.config)
    nm = on.config.noise
    sig = np.sqrt(nm.gyro_arw_radps_rthz ** 2 / (e - s) + 2 * nm.joint_axis_rad ** 2 / (e - s) ** 2)
    s, e, _nw = sj.joint_spans(logs, s, e, on.config, sj._window_rates(logs.imu, t_imu, s, e), sig)
    for a, b in zip(s, e):
        turn = max(abs(np.interp(b, tt, hd) - np.interp(a, tt, hd)), abs(np.interp(b, tt, pt) - np.interp(a, tt, pt)))
        j = np.searchsorted(t_ep, b, side="right") - 1
        if turn > D(0.2):
            assert not used[j], (a, b, np.rad2deg(turn))
    assert used.sum() >= 8                      # 650 m of straights at 1.2 m/s in <= 60 s spans
    assert h1 < 0.3 * h0
    assert 0.05 < n1 < 2.0


def test_spans_join_straight_joints_only():
    """Joints 12 m apart (one weld between consecutive windows) join into spans of <= joint_span_s; a joint
    whose mean rate differs by more than JOIN_SIGMA sigma (a bend) stays alone and splits the span; each span
    counts the welds inside it (for the dogleg variance)."""
    from estimator.config import EstimatorConfig
    from estimator.observations import straight_joint as sj

    t = np.arange(0.0, 200.0, 0.01)
    odo = {"time_s": t, "odo_distance_m": t}
    welds = np.arange(10.0, 190.0, 12.0)
    s, e = welds[:-1] + 0.9, welds[1:] - 0.3                 # gap 1.2 m: one weld crossed
    rates = np.zeros((len(s), 2))
    rates[7, 1] = 0.01                                       # joint 7 is in a bend
    sig = np.full(len(s), 1e-4)
    S, E, W = sj.joint_spans({"odometer": odo}, s, e, EstimatorConfig(joint_span_s=60.0), rates, sig)
    assert np.any(np.isclose(S, s[7]) & np.isclose(E, e[7]) & (W == 0))        # the bend alone
    assert np.all(E - S <= 60.0 + 1e-9)
    for a, b, w in zip(S, E, W):
        assert w == np.sum((welds > a) & (welds < b))
        assert not (a < s[7] < b) or (np.isclose(a, s[7]) and np.isclose(b, e[7]))
    S0, E0, W0 = sj.joint_spans({"odometer": odo}, s, e, EstimatorConfig(joint_span_s=0.0), rates, sig)
    assert np.array_equal(S0, s) and not W0.any()


def test_health_pools_the_wheel_and_does_not_count_the_classifier_gate():
    """estimator.health: the joint-length rows are the odometer's (health_group): 40 % of the odometer's 100
    rows outside the welds rejected, with a forced re-admission, is 0.5 % of the wheel's rows; the straight-joint
    gate turning away 30 % of its spans (bends) is not a health signal. Unpooled, the same odometer fails."""
    from types import SimpleNamespace

    from estimator.health import health_report

    def group(n, n_rej, n_ra=0, nis=1.0):
        avail = np.ones((n, 1), bool)
        rej = np.zeros((n, 1), bool)
        rej[:n_rej] = True
        ra = np.zeros((n, 1), bool)
        ra[n_rej:n_rej + n_ra] = True
        return {"available": avail, "used": ~rej, "rejected": rej, "readmitted": ra, "nis": np.full((n, 1), nis)}

    inn = {"odometer": group(100, 40, 1), "joint_length": group(10000, 10), "straight_joint": group(100, 30)}
    rep = health_report(SimpleNamespace(innovations=inn, states={}, table={}))
    assert rep["verdict"] == "ok", rep["reasons"]
    assert rep["observations"]["odometer"]["candidates"] == 100          # reported per group
    rep2 = health_report(SimpleNamespace(innovations={"odometer": group(100, 40, 1)}, states={}, table={}))
    assert rep2["verdict"] == "failed"
