"""Reverse-time processing: the time-reversed navigator retraces the truth, and the reverse filter
and the forward/reverse combination are consistent."""
from __future__ import annotations

import numpy as np

from navcore import geodesy as geo
from navcore import rotations as rot
from estimator.config import EstimatorConfig
from estimator.mechanization import NavState, integrate
from estimator.reverse import reverse_inputs
from estimator.runner import estimate, initial_covariance, prepare_observations, run_filter
from estimator.stages import ImuInput, InitState

from test_filters_common import synth_logs, matched_config, nav_errors, truth_and_ideal


def _truth_state(truth, k):
    return (np.array([truth[f"q_{a}"][k] for a in "xyzw"]),
            np.array([truth["vel_e_mps"][k], truth["vel_n_mps"][k], truth["vel_u_mps"][k]]),
            np.array([truth["lat_rad"][k], truth["lon_rad"][k], truth["height_m"][k]]))


def test_reversed_navigator_retraces_the_truth():
    """Ideal IMU of a turning, climbing, rolling run, integrated backwards in time from its last
    state (Earth rate reversed): it arrives at the start as accurately as the forward navigator
    arrives at the end (and an uncompensated reversal, Earth turning the wrong way, does not)."""
    truth, imu = truth_and_ideal("short")
    t = imu["time_s"]
    th = np.stack([imu[f"dtheta_{a}_rad"] for a in "xyz"], 1)
    dv = np.stack([imu[f"dvel_{a}_mps"] for a in "xyz"], 1)
    k0, dec = 800, 2
    n_ep = (len(t) - 1 - k0) // dec + 1
    k1 = k0 + (n_ep - 1) * dec
    cfg = EstimatorConfig(use_odometer=False, use_nhc=False, use_pendulum=False, use_zupt=False, use_markers=False)
    logs = {"imu": imu}
    obs = prepare_observations(logs, t, k0, dec, cfg, n_ep)
    rimu, robs = reverse_inputs(ImuInput(t, th, dv), k0, dec, obs)
    q1, v1, llh1 = _truth_state(truth, k1)
    q0, v0, llh0 = _truth_state(truth, k0)
    P0 = initial_covariance(cfg, llh1[0], llh1[2])

    def reverse_end(w_sign):
        out = run_filter(rimu, InitState(q1, -v1, llh1, np.zeros(7), P0), robs, cfg, 0, dec, w_sign=w_sign,
                         smooth=False)
        return out["nav"][-1]

    m, n = geo.radii(llh0[0])

    def errors(q, v, llh, qt, vt, llht):
        dpos = np.array([(llh[0] - llht[0]) * m, (llh[1] - llht[1]) * n * np.cos(llht[0]), llh[2] - llht[2]])
        att = rot.rotvec_from_quat(rot.quat_multiply(q, rot.quat_conj(qt)))
        return np.linalg.norm(dpos), np.linalg.norm(v - vt), np.linalg.norm(att)

    rv = reverse_end(-1.0)
    e_rev = errors(rv[0:4], -rv[4:7], rv[7:10], q0, v0, llh0)
    fw = integrate(t[k0:k1 + 1], th[k0:k1 + 1], dv[k0:k1 + 1], NavState(t[k0], *llh0, v0, q0))
    e_fw = errors(fw["q_nb"][-1], fw["vel_n"][-1], np.array([fw["lat_rad"][-1], fw["lon_rad"][-1],
                                                                 fw["height_m"][-1]]), q1, v1, llh1)
    wrong = reverse_end(+1.0)
    e_wrong = errors(wrong[0:4], -wrong[4:7], wrong[7:10], q0, v0, llh0)
    print("reverse", e_rev, "forward", e_fw, "reverse with Earth turning the wrong way", e_wrong)
    assert e_rev[0] < 2 * e_fw[0] + 0.01 and e_rev[1] < 2 * e_fw[1] + 1e-3 and e_rev[2] < 2 * e_fw[2] + 1e-5
    assert e_wrong[0] > 10 * e_rev[0]


def test_reverse_filter_and_combination_are_consistent():
    ratios = {"reverse": [], "combined": []}
    gain = []
    for seed in range(8):
        logs, init, truth, _ = synth_logs(100 + seed)
        sol = estimate(logs, init, matched_config(smooth=False, combine_reverse=True), unaided=False)
        for key, tab in (("reverse", sol.reverse_table), ("combined", sol.table)):
            err, sig = nav_errors(tab, truth)
            ratios[key].append((err / sig)[::100])
        # near the start the reverse pass brings the information of the whole run
        err_f, _ = nav_errors(sol.filter_table, truth)
        err_c, _ = nav_errors(sol.table, truth)
        k = slice(0, len(err_f) // 3)
        gain.append((np.sqrt(np.mean(err_c[k, 3:6] ** 2)), np.sqrt(np.mean(err_f[k, 3:6] ** 2))))
    for key, r in ratios.items():
        a = np.concatenate(r)
        for g, sl in (("position", slice(0, 3)), ("velocity", slice(3, 6)), ("attitude", slice(6, 9))):
            v = float(np.sqrt(np.mean(a[:, sl] ** 2)))
            print(key, g, round(v, 3))
            if key == "reverse":
                assert 0.7 <= v <= 1.6, (key, g, v)
            else:
                # documented: the combination treats the two filters as independent although the
                # reverse one starts from the forward end state, so its sigma is optimistic
                assert 0.7 <= v <= 2.5, (key, g, v)
    g = np.array(gain)
    print("velocity RMS over the first third: combined / forward", g[:, 0].mean() / g[:, 1].mean())
    assert g[:, 0].mean() < g[:, 1].mean()
