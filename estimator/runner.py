"""Thin runner: logs + initial state + config -> Solution (filter, smoother, reverse combination).

Everything heavy runs in ``filter_core.run_closed_loop`` (numba). This module prepares the
per-epoch observation arrays (odometer speed over each update interval, pendulum angles, ZUPT
flags, marker fixes), calls the kernel, runs the backward smoother pass, and assembles the
navcore ``solution`` table.

Outputs are at the filter *epoch* rate (``update_rate_hz``, 100 Hz by default), not the IMU rate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from navcore import geodesy as geo
from navcore import rotations as rot
from navcore.errors import InputError

from .config import EstimatorConfig
from .errormodel import CONSIDER_STATES, N_OBS, PEND_G, STATE_NAMES
from .ukf import ukf_weights

__all__ = ["Solution", "estimate", "prepare_observations", "pendulum_kinematics", "initial_covariance"]

OBS_GROUPS = {"odometer": [0], "nhc": [1, 2], "pendulum": [3, 4], "zupt": [5, 6, 7], "markers": [8, 9, 10]}


@dataclass
class Solution:
    """The estimator's result.

    table: navcore 'solution' table dict: the forward/reverse combination if
        ``config.combine_reverse``, else the smoothed one if ``config.smooth``, else the filter's.
    filter_table: the forward filter's table (same columns); smoothed_table, reverse_table: the
        smoother's and the reverse filter's (None when not run).
    innovations: per observation group: time_s (k,), nis (k, n) normalised innovations,
        used (k, n) bool, rejected (k, n) bool (rows = epochs where the group was a candidate).
    states: time_s, names, dx (filter corrections fed back at each epoch), sigma (filter 1-sigma),
        and when smoothing: smoothed_dx (smoothed error of the filter state), smoothed_sigma.
    unaided: pure mechanization from the same initial state and biases (estimator.mechanization
        .integrate, kept at the epoch times).
    """

    table: dict
    filter_table: dict
    innovations: dict
    states: dict
    unaided: dict | None
    config: EstimatorConfig
    reverse_table: dict | None = None
    smoothed_table: dict | None = None
    notes: list = field(default_factory=list)


# ----------------------------------------------------------------------------- inputs
def _get(obj, name):
    if obj is None:
        return None
    if isinstance(obj, dict):
        return obj.get(name)
    return getattr(obj, name, None)


def _imu(logs):
    imu = _get(logs, "imu")
    if imu is None:
        raise InputError("logs have no IMU table", field="imu")
    t = np.ascontiguousarray(imu["time_s"], dtype=np.float64)
    th = np.ascontiguousarray(np.stack([imu[f"dtheta_{a}_rad"] for a in "xyz"], axis=1), dtype=np.float64)
    dv = np.ascontiguousarray(np.stack([imu[f"dvel_{a}_mps"] for a in "xyz"], axis=1), dtype=np.float64)
    return t, th, dv


def _init_parts(init):
    """(NavState, gyro_bias (3,), accel_bias (3,)) from an InitResult or a NavState."""
    state = _get(init, "state")
    if state is None:
        state = init
    gb = _get(init, "gyro_bias") if state is not init else None
    ab = _get(init, "accel_bias") if state is not init else None
    gb = np.zeros(3) if gb is None else np.asarray(gb, float).reshape(3)
    ab = np.zeros(3) if ab is None else np.asarray(ab, float).reshape(3)
    return state, gb, ab


def initial_covariance(cfg: EstimatorConfig, lat: float, h: float) -> np.ndarray:
    ini, nm = cfg.initial, cfg.noise
    m, n = geo.radii(lat)
    sg = ini.gyro_bias_radps if ini.gyro_bias_radps is not None else nm.gyro_bias_sigma_radps
    sa = ini.accel_bias_mps2 if ini.accel_bias_mps2 is not None else nm.accel_bias_sigma_mps2
    sg = max(sg, 1e-9)
    sa = max(sa, 1e-7)
    d = list(ini.attitude_rad) + [ini.velocity_mps] * 3 + [
        ini.horizontal_m / (m + h), ini.horizontal_m / ((n + h) * math.cos(lat)), ini.vertical_m] + [sg] * 3 + [sa] * 3
    if cfg.n_states > 15:
        d.append(nm.odo_scale_sigma)
    return np.diag(np.square(d))


def _interp_ok(t_src, y, t):
    """Linear interpolation of y(t_src) at t with a validity mask (inside the source span)."""
    if t_src is None or len(t_src) < 2:
        return np.zeros_like(t), np.zeros(len(t), bool)
    ok = (t >= t_src[0]) & (t <= t_src[-1])
    return np.interp(t, t_src, y), ok


def pendulum_kinematics(logs, t_ep, cfg: EstimatorConfig, gyro_bias=None) -> np.ndarray:
    """(n_ep, 3) [a_x / g, omega_y, omega_z]: what the pendulums feel besides gravity.

    A settled pendulum hangs along the specific force f_b = a_b - C_bn g_n. For a pig (body
    velocity ~ (v, 0, 0)) the kinematic body acceleration is a_b = (dv/dt, omega_z v, -omega_y v).
    Here dv/dt is the odometer's second difference over ``pendulum_accel_window_s`` (zero when the
    odometer is absent or not used) and omega the gyro rate averaged over the same window, minus
    ``gyro_bias``; the filter multiplies omega by its own forward speed at each epoch
    (filter_core). The accelerometers are not used: their specific force is what the pendulum
    measures too, so they would cancel the attitude information.
    """
    n = len(t_ep)
    out = np.zeros((n, 3))
    w = float(cfg.pendulum_accel_window_s)
    if not cfg.pendulum_accel_compensation or w <= 0:
        return out
    odo = _get(logs, "odometer")
    if cfg.use_odometer and odo is not None and len(odo["time_s"]) >= 2:
        to = np.asarray(odo["time_s"], float)
        do = np.asarray(odo["odo_distance_m"], float)
        d = lambda tt: np.interp(np.clip(tt, to[0], to[-1]), to, do)  # noqa: E731
        out[:, 0] = (d(t_ep + w) - 2.0 * d(t_ep) + d(t_ep - w)) / (w * w) / PEND_G
    imu = _get(logs, "imu")
    ti = np.asarray(imu["time_s"], float)
    gb = np.zeros(3) if gyro_bias is None else np.asarray(gyro_bias, float).reshape(3)
    for c, a in ((1, "y"), (2, "z")):
        th = np.concatenate([[0.0], np.cumsum(np.asarray(imu[f"dtheta_{a}_rad"], float)[1:])])
        lo = np.clip(t_ep - 0.5 * w, ti[0], ti[-1])
        hi = np.clip(t_ep + 0.5 * w, ti[0], ti[-1])
        span = np.maximum(hi - lo, 1e-9)
        out[:, c] = (np.interp(hi, ti, th) - np.interp(lo, ti, th)) / span - gb[c]
    return out


def prepare_observations(logs, t, k0, dec, cfg: EstimatorConfig, n_ep: int, gyro_bias=None) -> dict:
    """Per-epoch observation arrays for the kernel (epoch j = IMU sample k0 + j*dec).

    ``pend`` is (n_ep, 5): B1, B2 and ``pendulum_kinematics`` (a_x / g, omega_y, omega_z)."""
    t_ep = t[k0 + dec * np.arange(n_ep)]
    out = {"t_ep": t_ep}
    odo = _get(logs, "odometer")
    if odo is not None and len(odo["time_s"]) >= 2:
        to = np.asarray(odo["time_s"], float)
        d, ok = _interp_ok(to, np.asarray(odo["odo_distance_m"], float), t_ep)
        v = np.zeros(n_ep)
        v[1:] = np.diff(d) / np.diff(t_ep)
        okv = np.zeros(n_ep, bool)
        okv[1:] = ok[1:] & ok[:-1]
    else:
        v, okv = np.zeros(n_ep), np.zeros(n_ep, bool)
    out["odo_v"], out["odo_ok"] = v, okv
    pen = _get(logs, "pendulum")
    if pen is not None and len(pen["time_s"]) >= 2:
        tp = np.asarray(pen["time_s"], float)
        b1, ok1 = _interp_ok(tp, np.unwrap(np.asarray(pen["b1_rad"], float)), t_ep)
        b2, _ = _interp_ok(tp, np.unwrap(np.asarray(pen["b2_rad"], float)), t_ep)
        kin = pendulum_kinematics(logs, t_ep, cfg, gyro_bias)
        out["pend"] = np.ascontiguousarray(np.column_stack([rot.wrap_pi(b1), rot.wrap_pi(b2), kin]))
        out["pend_ok"] = ok1
    else:
        out["pend"], out["pend_ok"] = np.zeros((n_ep, 5)), np.zeros(n_ep, bool)
    out["zupt"] = detect_stationary(logs, t, k0, dec, n_ep, cfg, out["odo_v"], out["odo_ok"])
    mark = np.zeros((n_ep, 3))
    msig = np.ones((n_ep, 3))
    mok = np.zeros(n_ep, bool)
    mk = _get(logs, "markers")
    if mk is not None and len(mk["time_s"]):
        for i in range(len(mk["time_s"])):
            ts = float(mk["time_s"][i])
            if ts < t_ep[0] or ts > t_ep[-1]:
                continue
            j = int(np.clip(np.searchsorted(t_ep, ts), 1, n_ep - 1))
            if abs(t_ep[j - 1] - ts) < abs(t_ep[j] - ts) and j > 1:
                j -= 1
            mark[j] = [mk["lat_rad"][i], mk["lon_rad"][i], mk["height_m"][i]]
            msig[j] = [mk["sigma_h_m"][i], mk["sigma_h_m"][i], mk["sigma_v_m"][i]]
            mok[j] = True
    out["mark"], out["mark_sig"], out["mark_ok"] = mark, msig, mok
    return out


def detect_stationary(logs, t, k0, dec, n_ep, cfg, odo_v, odo_ok) -> np.ndarray:
    """ZUPT flags per epoch: IMU quiet (gyro and accel std over the window below thresholds) and,
    when an odometer exists, the wheel not moving over the window."""
    imu = _get(logs, "imu")
    g = np.stack([imu[f"gyro_{a}_radps"] for a in "xyz"], axis=1)
    f = np.stack([imu[f"accel_{a}_mps2"] for a in "xyz"], axis=1)
    rate = 1.0 / np.median(np.diff(t))
    w = max(3, int(round(cfg.zupt_window_s * rate)))

    def rolling_std(x):
        c1 = np.cumsum(np.vstack([np.zeros((1, 3)), x]), axis=0)
        c2 = np.cumsum(np.vstack([np.zeros((1, 3)), x * x]), axis=0)
        n = len(x)
        i1 = np.clip(np.arange(n) + w // 2 + 1, 0, n)
        i0 = np.clip(np.arange(n) - w // 2, 0, n)
        cnt = (i1 - i0)[:, None]
        m = (c1[i1] - c1[i0]) / cnt
        var = (c2[i1] - c2[i0]) / cnt - m * m
        return np.sqrt(np.maximum(var, 0).sum(axis=1))

    k = k0 + dec * np.arange(n_ep)
    quiet = (rolling_std(g)[k] < cfg.zupt_gyro_radps) & (rolling_std(f)[k] < cfg.zupt_accel_mps2)
    if np.any(odo_ok):
        nwin = max(1, int(round(cfg.zupt_window_s * cfg.update_rate_hz / 2)))
        sp = np.where(odo_ok, np.abs(odo_v), np.inf)
        pad = np.concatenate([np.full(nwin, np.inf), sp, np.full(nwin, np.inf)])
        win = np.lib.stride_tricks.sliding_window_view(pad, 2 * nwin + 1).max(axis=1)
        quiet &= win < cfg.zupt_odo_mps
    quiet[0] = False
    return quiet


# ----------------------------------------------------------------------------- kernel call
def _noise_vec(cfg):
    nm = cfg.noise
    return np.array([nm.gyro_arw_radps_rthz, nm.accel_vrw_mps2_rthz, nm.bias_psd("gyro"), nm.bias_psd("accel"),
                     nm.gyro_bias_tau_s, nm.accel_bias_tau_s, nm.odometer_mps, nm.nhc_mps, nm.pendulum_rad,
                     nm.zupt_mps, nm.odo_scale_rw_rts ** 2, math.hypot(nm.pendulum_rad, nm.pendulum_b1_extra_rad)])


def run_filter(t, dth, dvl, k0, dec, q0, v0, llh0, bias0, P0, obs, cfg: EstimatorConfig, w_sign=1.0,
               smooth=True, lever_arm=None):
    """Call the numba kernel; returns a dict of raw per-epoch arrays (and smoother nodes)."""
    from .filter_core import run_closed_loop
    nx = P0.shape[0]
    n_ep = len(obs["t_ep"])
    node_every = max(1, int(round(cfg.smoother_node_interval_s * cfg.update_rate_hz))) if smooth else 0
    n_nodes_max = (n_ep // max(node_every, 1)) + 2
    nav = np.zeros((n_ep, 10))
    bias = np.zeros((n_ep, 7))
    dx = np.zeros((n_ep, nx))
    dP = np.zeros((n_ep, nx))
    nrm = np.zeros((n_ep, N_OBS), np.float32)
    flag = np.zeros((n_ep, N_OBS), np.int8)
    ns = n_nodes_max if smooth else 1
    node_a = np.zeros((ns, nx))
    node_J = np.zeros((ns, nx, nx))
    node_W = np.zeros((ns, nx, nx))
    node_epoch = np.zeros(ns + 1, np.int64)
    P_last = np.zeros((nx, nx))
    use = np.array([cfg.use_odometer, cfg.use_nhc, cfg.use_pendulum, cfg.use_zupt,
                    cfg.use_markers and not cfg.marker_adjust, cfg.heading_consider], np.int64)
    n_aug = nx + 6
    up = np.array(ukf_weights(n_aug, cfg.ukf_alpha, cfg.ukf_beta, cfg.ukf_kappa))
    lever = np.zeros(3) if lever_arm is None else np.asarray(lever_arm, float)
    gates = np.array([-cfg.odo_gate_sigma, cfg.odo_gate_slip_sigma, cfg.gate_sigma,
                      cfg.odo_max_reject_s, cfg.odo_readmit_inflation, lever[0], lever[1], lever[2],
                      cfg.marker_gate_sigma])
    n_nodes = run_closed_loop(
        t, dth, dvl, int(k0), int(dec), np.asarray(q0, float).copy(), np.asarray(v0, float).copy(),
        np.asarray(llh0, float).copy(), np.asarray(bias0, float), np.ascontiguousarray(P0),
        obs["odo_v"], obs["odo_ok"], obs["pend"], obs["pend_ok"], obs["zupt"], obs["mark"], obs["mark_sig"],
        obs["mark_ok"], use, 0 if cfg.filter == "ukf" else 1, up, _noise_vec(cfg), gates, float(w_sign),
        node_every, nav, bias, dx, dP, nrm, flag, node_a, node_J, node_W, node_epoch, P_last)
    out = dict(t_ep=obs["t_ep"], nav=nav, bias=bias, dx=dx, dP=dP, nrm=nrm, flag=flag, P_end=P_last)
    if smooth:
        from .smoother import backward_pass, interpolate_corrections
        s_nodes = np.zeros((n_nodes + 1, nx))
        ps_nodes = np.zeros((n_nodes + 1, nx))
        backward_pass(node_a, node_J, node_W, n_nodes, P_last, s_nodes, ps_nodes)
        # Schmidt consider states (heading, z-gyro bias) keep the filter's value in the smoother too;
        # with in-filter marker fixes the smoother carries their heading information backwards
        keep = cfg.heading_consider and not (use[4] == 1 and np.any(obs["mark_ok"]))
        cons = list(CONSIDER_STATES)
        if keep:
            s_nodes[:, cons] = 0.0
        ne = node_epoch[:n_nodes + 1]
        s, ps = interpolate_corrections(ne, s_nodes, ps_nodes, dx, obs["t_ep"])
        if keep:
            ps[:, cons] = dP[:, cons]
        out.update(node_epoch=ne, s_nodes=s_nodes, ps_nodes=ps_nodes, s=s, ps=ps)
    return out


def apply_errors(nav, bias, s):
    """Correct a nav history (q, v, llh) and biases with estimated errors s (computed - true)."""
    nav = nav.copy()
    bias = bias.copy()
    dq = rot.quat_from_rotvec(s[:, 0:3])
    q = rot.quat_multiply(dq, nav[:, 0:4])
    nav[:, 0:4] = rot.quat_normalize(q)
    nav[:, 4:7] -= s[:, 3:6]
    nav[:, 7:10] -= s[:, 6:9]
    bias[:, 0:6] += s[:, 9:15]
    if s.shape[1] > 15:
        bias[:, 6] += s[:, 15]
    return nav, bias


def solution_table(t_ep, nav, bias, var, odo_scale=False) -> dict:
    lat, lon, h = nav[:, 7], nav[:, 8], nav[:, 9]
    v = nav[:, 4:7]
    roll, pitch, heading = rot.euler_from_dcm(rot.dcm_from_quat(nav[:, 0:4]))
    m, n = geo.radii(lat)
    sp = np.linalg.norm(v, axis=1)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (sp[1:] + sp[:-1]) * np.diff(t_ep))])
    sd = np.sqrt(np.maximum(var, 0))
    tab = {
        "time_s": t_ep, "arclength_m": arc, "lat_rad": lat, "lon_rad": lon, "height_m": h,
        "vel_e_mps": v[:, 0], "vel_n_mps": v[:, 1], "vel_u_mps": v[:, 2],
        "roll_rad": roll, "pitch_rad": pitch, "heading_rad": heading,
        "sigma_e_m": sd[:, 7] * (n + h) * np.cos(lat), "sigma_n_m": sd[:, 6] * (m + h), "sigma_u_m": sd[:, 8],
        "sigma_vel_e_mps": sd[:, 3], "sigma_vel_n_mps": sd[:, 4], "sigma_vel_u_mps": sd[:, 5],
        "sigma_roll_rad": sd[:, 0], "sigma_pitch_rad": sd[:, 1], "sigma_heading_rad": sd[:, 2],
    }
    for i, a in enumerate("xyz"):
        tab[f"gyro_bias_{a}_radps"] = bias[:, i]
        tab[f"accel_bias_{a}_mps2"] = bias[:, 3 + i]
    tab["q_x"], tab["q_y"], tab["q_z"], tab["q_w"] = (nav[:, i] for i in range(4))
    if odo_scale:
        tab["odo_scale_error"] = bias[:, 6]
        tab["sigma_odo_scale_error"] = sd[:, 15]
    return {k: np.ascontiguousarray(val, dtype=np.float64) for k, val in tab.items()}


def _innovations(t_ep, nrm, flag):
    """Per group: time_s (all epochs), nis (normalised innovations, 0 where not a candidate),
    used / rejected / available flags (views and small bool arrays, no per-group copies)."""
    out = {}
    for name, cols in OBS_GROUPS.items():
        sl = slice(cols[0], cols[-1] + 1)
        f = flag[:, sl]
        out[name] = {"time_s": t_ep, "nis": nrm[:, sl], "used": f == 1, "rejected": f == 2, "available": f > 0}
    return out


# ----------------------------------------------------------------------------- public
def estimate(logs, init, config: EstimatorConfig | None = None, *, unaided: bool = True) -> Solution:
    """Run the estimator on ``logs`` from ``init`` (InitResult or NavState at an IMU sample time)."""
    cfg = config or EstimatorConfig()
    t, dth, dvl = _imu(logs)
    state, gb, ab = _init_parts(init)
    k0 = int(np.argmin(np.abs(t - state.time_s)))
    if abs(t[k0] - state.time_s) > 1e-6:
        raise InputError(f"initial state time {state.time_s} is not an IMU sample time", field="time_s")
    rate = 1.0 / np.median(np.diff(t))
    dec = max(1, int(round(rate / cfg.update_rate_hz)))
    n_ep = (len(t) - 1 - k0) // dec + 1
    if n_ep < 3:
        raise InputError("too few IMU samples after the initial state", field="time_s")
    un = None
    if unaided:
        # pure mechanization from the same initial state, kept at the epoch rate (memory)
        from .mechanization import integrate
        full = integrate(t[k0:], dth[k0:], dvl[k0:], state, gb, ab)
        sel = slice(0, (n_ep - 1) * dec + 1, dec)
        un = {k: np.array(v[sel]) for k, v in full.items()}
        del full
    obs = prepare_observations(logs, t, k0, dec, cfg, n_ep, gyro_bias=gb)
    llh0 = np.array([state.lat_rad, state.lon_rad, state.height_m])
    P0 = initial_covariance(cfg, state.lat_rad, state.height_m)
    bias0 = np.concatenate([gb, ab, [0.0]])
    lever = cfg.odo_lever_arm_m
    if lever is None:
        meta = _get(logs, "meta") or {}
        la = meta.get("odometer_lever_arm_m") if isinstance(meta, dict) else None
        lever = tuple(float(x) for x in la) if la is not None and len(la) == 3 else (0.0, 0.0, 0.0)
    fw = run_filter(t, dth, dvl, k0, dec, state.q_nb, state.vel_n, llh0, bias0, P0, obs, cfg, 1.0, cfg.smooth,
                    lever_arm=lever)
    fw["lever_arm"] = lever
    osc = cfg.estimate_odo_scale
    ftab = solution_table(fw["t_ep"], fw["nav"], fw["bias"], fw["dP"], osc)
    states = {"time_s": fw["t_ep"], "names": STATE_NAMES[:P0.shape[0]], "dx": fw["dx"], "sigma": fw["dP"]}
    notes = []
    table = ftab
    sm_nav, sm_var, sm_bias = None, None, None
    if cfg.smooth:
        sm_nav, sm_bias = apply_errors(fw["nav"], fw["bias"], fw["s"])
        sm_var = fw["ps"]
        table = solution_table(fw["t_ep"], sm_nav, sm_bias, sm_var, osc)
        states.update(smoothed_dx=fw["s"], smoothed_sigma=np.sqrt(np.maximum(fw["ps"], 0)),
                      node_epoch=fw["node_epoch"], node_sigma=np.sqrt(np.maximum(fw["ps_nodes"], 0)))
    rtab = None
    smtab = table if cfg.smooth else None
    if cfg.combine_reverse:
        from .reverse import run_reverse_and_combine
        table, rtab, note = run_reverse_and_combine(logs, t, dth, dvl, k0, dec, obs, fw, cfg, table,
                                                    sm_nav, sm_var, sm_bias)
        notes.append(note)
    mk = _get(logs, "markers")
    if cfg.marker_adjust and cfg.use_markers and mk is not None and len(mk["time_s"]):
        from .markeradjust import adjust_to_fixes
        nm = cfg.noise
        table = adjust_to_fixes(table, mk, gyro_bias_sigma_radps=nm.gyro_bias_sigma_radps,
                                gyro_bias_rw_radps_rts=nm.gyro_bias_rw_radps_rts,
                                gyro_arw_radps_rthz=nm.gyro_arw_radps_rthz, odo_scale_sigma=nm.odo_scale_sigma)
        notes.append(f"closure-adjusted to {len(mk['time_s'])} surveyed fixes (estimator.markeradjust)")
    np.sqrt(fw["dP"], out=fw["dP"])          # states["sigma"], in place (memory)
    return Solution(table=table, filter_table=ftab, innovations=_innovations(fw["t_ep"], fw["nrm"], fw["flag"]),
                    states=states, unaided=un, config=cfg, reverse_table=rtab,
                    smoothed_table=smtab, notes=notes)
