"""Saturated IMU samples widen the covariance about / along the clipped body axis only (issue 13).

A z gyro that clips in a horizontal elbow loses rotation about the bend axis: heading. Spread
over all three axes (as before), the same variance let a pendulum in the elbow "correct" the tilt
by 48 degrees on a study line (case08, navigation-grade, 3 m/s, 76.9 deg elbow at 1.5D).
"""
from __future__ import annotations

import math

import numpy as np

from estimator.datasheet import Datasheet, clipping_variance
from estimator.runner import estimate
from test_filters_common import matched_config, synth_logs

_DS = Datasheet("test", gyro={"range_deg_s": 100.0}, accel={"range_g": 2.0})


def _imu(n=1000, dt=0.005):
    t = np.arange(n) * dt
    imu = {"time_s": t}
    for a in "xyz":
        imu[f"gyro_{a}_radps"] = np.zeros(n)
        imu[f"accel_{a}_mps2"] = np.zeros(n)
    return imu


def test_variance_goes_to_the_clipped_axis_and_grows_with_the_run():
    imu = _imu()
    imu["gyro_z_radps"][100:110] = math.radians(100.0)        # a 10-sample run on z
    imu["accel_x_mps2"][500:503] = -2.0 * 9.80665              # 3 samples on accelerometer x
    q = clipping_variance(imu, _DS, 0, 2, 500)
    assert q.shape == (500, 6)
    tot = q.sum(axis=0)
    lim_g, lim_a, dt = math.radians(100.0), 2 * 9.80665, 0.005
    # sum over a run of N of (range dt)^2 k, k = 1..N
    assert math.isclose(tot[2], (lim_g * dt) ** 2 * 55, rel_tol=1e-12)
    assert math.isclose(tot[3], (lim_a * dt) ** 2 * 6, rel_tol=1e-12)
    assert np.all(tot[[0, 1, 4, 5]] == 0.0)
    # the variance lands in the epochs that hold the samples (epoch j: samples 2j-1, 2j)
    assert np.flatnonzero(q[:, 2]).tolist() == list(range(50, 56))


def test_a_clipped_z_gyro_widens_heading_not_tilt():
    # heading as a consider state: nothing but the clipping moves its variance within the run
    cfg = matched_config(filter="ekf").replace(heading_consider=True)
    logs, init, truth, _ = synth_logs(0)
    base = estimate(logs, init, cfg, unaided=False)
    imu = dict(logs.imu)
    t = imu["time_s"]
    k = np.flatnonzero(t > t[0] + 20.0)[:40]                  # 0.2 s at the gyro's range, 20 s in
    rng = 0.5 * np.abs(imu["gyro_z_radps"]).max() + 0.1
    gz = imu["gyro_z_radps"].copy()
    gz[k] = rng
    imu["gyro_z_radps"] = gz                                   # the increments are left as they were
    meta = {"imu_datasheet": {"name": "t", "gyro": {"arw_deg_rth": 1.0, "bias_instability_deg_h": 10.0,
                                                    "range_deg_s": math.degrees(rng)},
                              "accel": {"vrw_ug_rthz": 100.0, "bias_instability_ug": 100.0, "range_g": 50.0}}}
    logs2 = type(logs)(**{**vars(logs), "imu": imu, "meta": meta})
    sol = estimate(logs2, init, cfg.replace(auto_noise=False), unaided=False)
    ts = np.asarray(sol.states["time_s"])
    j = int(np.searchsorted(ts, t[k[-1]])) + 1
    s0, s1 = np.asarray(base.states["sigma"])[j], np.asarray(sol.states["sigma"])[j]
    # heading sigma: + about sqrt(sum k (rng dt)^2) over the run (the pig is level: body z = up)
    grow = math.sqrt(sum(range(1, 41))) * rng * 0.005
    assert math.isclose(s1[2] ** 2 - s0[2] ** 2, grow ** 2, rel_tol=0.2), (s0[2], s1[2], grow)
    assert s1[0] < 1.5 * s0[0] + 1e-6 and s1[1] < 1.5 * s0[1] + 1e-6   # tilt as without clipping
