"""Shared synthetic scenario for the filter tests (matched noise: the sensors obey the filter's
NoiseModel exactly), plus a few basic end-to-end checks of the runner."""
from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np
import pytest

from navcore import geodesy as geo
from navcore import rotations as rot
from navcore.seeds import stream

from estimator.config import EstimatorConfig, NoiseModel, InitialSigmas
from estimator.mechanization import NavState

D = np.deg2rad


@functools.lru_cache(maxsize=4)
def truth_and_ideal(kind: str = "short"):
    from sensors.trajectory import TrajectorySpec, straight, hbend, vbend, analytic_truth
    from sensors.imu import ideal_imu
    if kind == "short":
        segs = (straight(30.0), hbend(D(60.0), 25.0), straight(20.0, droll_rad=D(15.0)), vbend(D(6.0), 40.0),
                straight(15.0))
        spec = TrajectorySpec(segments=segs, speed_mps=1.5, accel_time_s=3.0, static_s=4.0, static_end_s=2.0,
                              heading0_rad=D(30.0))
    elif kind == "static":
        from sensors.trajectory import static_truth
        truth = static_truth(duration_s=60.0, roll_rad=D(3.0), pitch_rad=D(-2.0), heading_rad=D(40.0))
        return truth, ideal_imu(truth)
    elif kind == "line":
        spec = TrajectorySpec(segments=(straight(60.0),), speed_mps=1.0, accel_time_s=3.0, static_s=3.0,
                              static_end_s=1.0)
    else:
        raise ValueError(kind)
    truth = analytic_truth(spec)
    imu = ideal_imu(truth)
    return truth, imu


MATCHED_NOISE = NoiseModel(gyro_arw_radps_rthz=D(0.5) / 60, accel_vrw_mps2_rthz=0.1 / 60,
                           gyro_bias_sigma_radps=D(20.0) / 3600, accel_bias_sigma_mps2=2e-3 * 9.8,
                           gyro_bias_rw_radps_rts=0.0, accel_bias_rw_mps2_rts=0.0,
                           odometer_mps=0.03, nhc_mps=0.003, pendulum_rad=D(0.3), zupt_mps=0.003)
MATCHED_INIT = InitialSigmas(attitude_rad=(D(0.2), D(0.2), D(1.0)), velocity_mps=0.01, horizontal_m=0.2,
                             vertical_m=0.2)


def synth_logs(seed: int, kind: str = "short", noise: NoiseModel = MATCHED_NOISE, update_rate_hz: float = 100.0,
               init: InitialSigmas = MATCHED_INIT, pendulum: bool = True, odometer: bool = True,
               slip=None, odo_scale: float = 0.0, markers=(), odo_lever=None):
    """Noisy logs whose noise is exactly what ``noise`` says (plus an initial state drawn from the
    initial covariance). ``slip``: optional (t0, t1, ratio) where the wheel under-reads."""
    truth, ideal = truth_and_ideal(kind)
    t = ideal["time_s"]
    n = len(t)
    dt = np.diff(t, prepend=t[0] - (t[1] - t[0]))
    rg = stream(seed, "gyro")
    ra = stream(seed, "accel")
    bg = rg.normal(0, noise.gyro_bias_sigma_radps, 3)
    ba = ra.normal(0, noise.accel_bias_sigma_mps2, 3)
    th = np.stack([ideal[f"dtheta_{a}_rad"] for a in "xyz"], 1)
    dv = np.stack([ideal[f"dvel_{a}_mps"] for a in "xyz"], 1)
    th = th + (bg[None] + rg.normal(0, 1, (n, 3)) * noise.gyro_arw_radps_rthz / np.sqrt(dt)[:, None]) * dt[:, None]
    dv = dv + (ba[None] + ra.normal(0, 1, (n, 3)) * noise.accel_vrw_mps2_rthz / np.sqrt(dt)[:, None]) * dt[:, None]
    imu = {"time_s": t.copy()}
    for i, a in enumerate("xyz"):
        imu[f"dtheta_{a}_rad"] = th[:, i]
        imu[f"dvel_{a}_mps"] = dv[:, i]
        imu[f"gyro_{a}_radps"] = th[:, i] / dt
        imu[f"accel_{a}_mps2"] = dv[:, i] / dt
    # odometer at the update rate: speed noise white per interval (matched)
    dec = int(round(1.0 / (update_rate_hz * (t[1] - t[0]))))
    to = t[::dec]
    s = np.asarray(truth["arclength_m"])[::dec]
    ds = np.diff(s)
    if odo_lever is not None:
        # the wheel contact point at lever arm r from the IMU moves at v_b + omega_nb x r
        r = np.asarray(odo_lever, float)
        w = np.stack([truth[f"omega_nb_{a}_radps"] for a in "xyz"], 1)
        vx = np.asarray(truth["speed_mps"]) + (w[:, 1] * r[2] - w[:, 2] * r[1])
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (vx[1:] + vx[:-1]) * np.diff(t))])
        ds = np.diff(cum[::dec])
    if slip is not None:
        t0, t1, ratio = slip
        m = (to[1:] > t0) & (to[1:] <= t1)
        ds = np.where(m, ds * (1 - ratio), ds)
    ro = stream(seed, "odometer")
    ds = ds * (1.0 + odo_scale) + ro.normal(0, noise.odometer_mps, len(ds)) * np.diff(to)
    odo = {"time_s": to, "odo_distance_m": np.concatenate([[0.0], np.cumsum(ds)]),
           "odo_count": np.zeros(len(to), np.int64)}
    # pendulums: the settled angle under the true specific force + white noise (matched)
    q = np.stack([truth[f"q_{a}"] for a in "xyzw"], 1)[::dec]
    C = rot.dcm_from_quat(q)
    rp = stream(seed, "pendulum")
    # a settled pendulum hangs along the specific force: f_b / g = C^T a_n / g + C[2, :]
    a_n = np.stack([truth[f"acc_{c}_mps2"] for c in "enu"], 1)[::dec]
    fb = np.einsum("kji,kj->ki", C, a_n) / 9.80665 + C[:, 2, :]
    pen = {"time_s": to, "b1_rad": np.arctan2(fb[:, 0], fb[:, 2]) + rp.normal(0, noise.pendulum_rad, len(to)),
           "b2_rad": np.arctan2(fb[:, 1], fb[:, 2]) + rp.normal(0, noise.pendulum_rad, len(to))}
    # initial state with errors drawn from the initial covariance
    ri = stream(seed, "init")
    psi = ri.normal(0, 1, 3) * np.array(init.attitude_rad)
    q0 = np.array([truth[f"q_{a}"][0] for a in "xyzw"])
    q0e = rot.quat_multiply(rot.quat_from_rotvec(-psi), q0)          # C_true = R(psi) C_c
    lat0, lon0, h0 = truth["lat_rad"][0], truth["lon_rad"][0], truth["height_m"][0]
    m_, n_ = geo.radii(lat0)
    dpos = ri.normal(0, 1, 3) * np.array([init.horizontal_m, init.horizontal_m, init.vertical_m])
    v0 = np.array([truth["vel_e_mps"][0], truth["vel_n_mps"][0], truth["vel_u_mps"][0]])
    v0e = v0 + ri.normal(0, init.velocity_mps, 3)
    state = NavState(float(t[0]), lat0 + dpos[1] / (m_ + h0), lon0 + dpos[0] / ((n_ + h0) * np.cos(lat0)),
                     h0 + dpos[2], v0e, q0e)
    mk = None
    if markers:
        rm = stream(seed, "markers")
        ks = [int(np.searchsorted(t, tm)) for tm, _ in markers]
        sig = np.array([s_ for _, s_ in markers], float)
        lat = np.asarray(truth["lat_rad"])[ks]
        mm, nn = geo.radii(lat)
        mk = {"marker_id": np.array([f"m{i}" for i in range(len(ks))], dtype=object), "time_s": t[ks].copy(),
              "arclength_m": np.asarray(truth["arclength_m"])[ks],
              "lat_rad": lat + rm.normal(0, 1, len(ks)) * sig / mm,
              "lon_rad": np.asarray(truth["lon_rad"])[ks] + rm.normal(0, 1, len(ks)) * sig / (nn * np.cos(lat)),
              "height_m": np.asarray(truth["height_m"])[ks] + rm.normal(0, 1, len(ks)) * sig,
              "sigma_h_m": sig, "sigma_v_m": sig}
    logs = SimpleNamespace(imu=imu, odometer=odo if odometer else None, pendulum=pen if pendulum else None,
                           markers=mk, meta={})
    initres = SimpleNamespace(state=state, gyro_bias=np.zeros(3), accel_bias=np.zeros(3))
    return logs, initres, truth, (bg, ba)


def nav_errors(table, truth):
    """Errors (computed - true) at the table times: position ENU [m], velocity, attitude psi, and
    the predicted sigmas, as (err (n, 9), sig (n, 9))."""
    t = np.asarray(truth["time_s"])
    k = np.searchsorted(t, table["time_s"] - 1e-9)
    assert np.allclose(t[k], table["time_s"], atol=1e-9)
    lat, lon, h = truth["lat_rad"][k], truth["lon_rad"][k], truth["height_m"][k]
    m, n = geo.radii(lat)
    de = (table["lon_rad"] - lon) * (n + h) * np.cos(lat)
    dn = (table["lat_rad"] - lat) * (m + h)
    du = table["height_m"] - h
    dv = np.stack([table["vel_e_mps"] - truth["vel_e_mps"][k], table["vel_n_mps"] - truth["vel_n_mps"][k],
                   table["vel_u_mps"] - truth["vel_u_mps"][k]], 1)
    qt = np.stack([truth[f"q_{a}"][k] for a in "xyzw"], 1)
    qe = np.stack([table[f"q_{a}"] for a in "xyzw"], 1)
    # C_true = R(psi) C_est  ->  R(psi) = C_true C_est^T
    dq = rot.quat_multiply(qt, rot.quat_conj(qe))
    psi = rot.rotvec_from_quat(dq)
    err = np.column_stack([de, dn, du, dv, psi])
    sig = np.column_stack([table["sigma_e_m"], table["sigma_n_m"], table["sigma_u_m"], table["sigma_vel_e_mps"],
                           table["sigma_vel_n_mps"], table["sigma_vel_u_mps"], table["sigma_roll_rad"],
                           table["sigma_pitch_rad"], table["sigma_heading_rad"]])
    return err, sig


def matched_config(**kw):
    base = dict(noise=MATCHED_NOISE, initial=MATCHED_INIT, use_zupt=True)
    base.update(kw)
    return EstimatorConfig(**base)


# ----------------------------------------------------------------------------- basic checks
def test_runner_beats_unaided_and_tracks_truth():
    from estimator.runner import estimate
    logs, init, truth, _ = synth_logs(3)
    sol = estimate(logs, init, matched_config(smooth=True))
    err, sig = nav_errors(sol.filter_table, truth)
    horiz_f = np.hypot(err[:, 0], err[:, 1])
    un = sol.unaided
    k = np.searchsorted(truth["time_s"], un["time_s"] - 1e-9)
    assert np.allclose(un["time_s"], sol.table["time_s"])
    m, n = geo.radii(truth["lat_rad"][k])
    un_h = np.hypot((un["lon_rad"] - truth["lon_rad"][k]) * n * np.cos(truth["lat_rad"][k]),
                    (un["lat_rad"] - truth["lat_rad"][k]) * m)
    assert horiz_f.max() < 2.0
    assert un_h.max() > 20 * horiz_f.max()
    err_s, _ = nav_errors(sol.table, truth)
    assert np.sqrt(np.mean(err_s[:, :3] ** 2)) < np.sqrt(np.mean(err[:, :3] ** 2))
