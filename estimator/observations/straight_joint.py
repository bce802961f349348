"""Straight joints: between two girth welds the pipe is a straight joint, so while both cups ride in
it the pig's axis does not turn, and the mean of what the y and z gyros measure there is the Earth's
rate plus their biases (issue 16; Sahli & El-Sheimy 2016 use constant pitch and heading between
detected junctions).

Windows. A cup crossing a weld bead is a lateral velocity transient the IMU sees above its
datasheet noise (estimator.shocks; twin/weldshock.py). Front and rear cups cross each weld L_cups
apart, so the gaps between detected transients alternate short (one weld under the pig) and long
(both cups in one joint). A window is a gap between transients, trimmed by ``JOINT_MARGIN_S`` at each
end, over which the odometer advanced at least ``joint_min_m`` (1.5 m: more than the cup spacing of
pigs for 6-24 in lines, 0.3-1 m, so the short gap with a weld between the cups, where the body's chord
turns through the dogleg, is never a window; without an odometer, 2 s), and that is cut (the body's bounce settles in ~0.1 s) and cut into pieces of at most
``JOINT_MAX_S`` (a bend inside a window costs at most that much of the constraint; seamless or
weld-free lines then still get windows). The doglegs at the welds (construction misalignment) fall
between windows, not inside them. A window that holds a bend is not straight: its innovation is the
bend's mean rate, many sigma out, and the gate (``gate_sigma``) rejects it; it is never re-admitted.

Observation at the window's last epoch, body y and z:

    q = mean(omega_meas) - b_g - s C_bn omega_ie^n,      "measured" 0,   h = eps_{y,z},

(eps = true minus estimated gyro bias, states 10, 11; s = +1, -1 in the time-reversed run, whose Earth
turns the other way and whose gyro data and bias change sign). The transport rate (v / R_earth,
3e-7 rad/s at 2 m/s) is left out. Variance per axis:

    r = ARW^2 / T + 2 sigma_axis^2 / T^2 + (k_g |f_w - f_run|)^2

ARW the filter's gyro random walk (NoiseModel.gyro_arw_radps_rthz, from the datasheet when the log
has one); sigma_axis (NoiseModel.joint_axis_rad) the direction of the pig's axis at one end of the
window against the joint's mean axis: the joint's own straightness (API 5L allows a bow of 0.2 % of
the length, which puts the ends of a 12 m joint at the limit 0.46 deg off its chord; mill pipe is
typically an order of magnitude straighter) and the body's tilt in the cups' compliance (vibration:
1e-4 rad): 0.05 deg, one sigma, by that rule. x (roll) is not constrained: the pig rolls in the pipe.
The last term is the gyros' g-sensitivity, which the 15-state model does not carry: the bias the
windows see is b + G f, and the filter's bias is the average over windows whose specific force is near
the run's median f_run; a window on a slope or in a roll sees G (f_w - f_run) more (a 5 deg grade at
36 deg/h/g, the ADIS16465's datasheet figure: 3 deg/h). k_g is the datasheet's
``g_sensitivity_deg_h_per_g`` (meta.json), 0 without a datasheet; f_w the window's mean specific force.

It observes the y and z gyro biases between fixes, and through the filter's correlations the heading
drift they cause; with ``heading_consider`` it releases the consider states (eps_z is one). A release
holds for every row of its epoch, and the odometer / NHC / pendulum rows must not turn the heading
(estimator.stages.consider_unseen: their lateral innovations are unmodelled accelerometer error and pig
motion; measured on hilly-10km-markers-v3 with the launcher and receiver only, smoother horizontal RMS
23.7 m without the constraint, 29.2 m with it and those rows released, filter 134 -> 143 m), so in the
one epoch at the end of each window (one in ~500 at 100 Hz) it replaces them, the joint-length rows and the ZUPT
(``suppresses``); it is first in the registry so that the replacement is decided in the same epoch.
Switch: ``EstimatorConfig.use_straight_joint`` (off by default until it earns its place).
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from navcore.jit import jit
from navcore.nbgeo import earth_rate_nb

from ._util import add_row, get
from .base import Observation

JointPar = namedtuple("JointPar", "arw2 axis2 dog2 gate")

JOINT_MARGIN_S = 0.3       # trimmed at each end of a gap between transients (bounce decay ~0.1 s, x3)
JOINT_MAX_S = 30.0         # longest window
JOIN_SIGMA = 4.0           # windows whose mean rates differ by more are not joined into one span


def shock_times(logs, t, cfg) -> np.ndarray:
    """Times [s] of the lateral shocks the IMU log shows: estimator.welds.shock_train (the weld tally's
    band-limited, background-adaptive detector) when this tree has it, else the samples where
    estimator.shocks' velocity transient is above its datasheet threshold."""
    try:
        from ..welds import shock_train
    except ImportError:
        shock_train = None
    if shock_train is not None:
        return np.asarray(shock_train(logs)["time_s"], float)
    from ..shocks import _detected

    u, _h = _detected(logs, t, cfg)
    return np.zeros(0) if u is None else t[(u > 0).any(axis=1)]


def joint_windows(logs, t, cfg):
    """(starts, ends) [s] of the straight-joint windows: gaps between the IMU's detected lateral
    shocks (``shock_times``), trimmed, with at least ``cfg.joint_min_m`` of odometer distance (2 s
    without an odometer), cut at JOINT_MAX_S."""
    t = np.asarray(t, float)
    if len(t) < 3:
        return np.zeros(0), np.zeros(0)
    hits = shock_times(logs, t, cfg)
    edges = np.r_[t[0], hits, t[-1]]
    a, b = edges[:-1] + JOINT_MARGIN_S, edges[1:] - JOINT_MARGIN_S
    odo = get(logs, "odometer")
    if odo is not None and len(odo["time_s"]) >= 2 and cfg.use_odometer:
        to, do = np.asarray(odo["time_s"], float), np.asarray(odo["odo_distance_m"], float)
        keep = (b > a) & (np.interp(b, to, do) - np.interp(a, to, do) >= float(cfg.joint_min_m))
    else:
        keep = (b - a) >= 2.0
    starts, ends = [], []
    for lo, hi in zip(a[keep], b[keep]):
        n = max(1, int(math.ceil((hi - lo) / JOINT_MAX_S)))
        cut = np.linspace(lo, hi, n + 1)
        starts.extend(cut[:-1])
        ends.extend(cut[1:])
    return np.asarray(starts), np.asarray(ends)


def joint_spans(logs, starts, ends, cfg, rates=None, sig=None):
    """Consecutive joint windows grouped into spans of at most ``cfg.joint_span_s`` [s] (0: one window
    each): (starts, ends, welds inside). A window joins the span before it when the odometer moved less
    than 2 joint_min_m between them (one weld crossed: its two cup shocks) and, given the windows' mean
    y / z ``rates`` (n, 2) and their sigmas ``sig`` (n,), when its rates agree with the previous window's
    within JOIN_SIGMA (a joint in a bend or its transition is not joined: it stays alone and meets the
    gate by itself). A span is a run of straight joints; its direction changes only by the doglegs of the
    welds inside it."""
    n = len(starts)
    if n == 0 or cfg.joint_span_s <= 0:
        return starts, ends, np.zeros(n)
    odo = get(logs, "odometer")
    if odo is not None and len(odo["time_s"]) >= 2 and cfg.use_odometer:
        to, do = np.asarray(odo["time_s"], float), np.asarray(odo["odo_distance_m"], float)
        gap = np.interp(starts[1:], to, do) - np.interp(ends[:-1], to, do)
        joined = gap < 2.0 * float(cfg.joint_min_m)
    else:
        joined = (starts[1:] - ends[:-1]) < 2.0
    if rates is not None:
        d = np.abs(rates[1:] - rates[:-1]).max(axis=1)
        joined &= d < JOIN_SIGMA * np.hypot(sig[1:], sig[:-1])
    S, E, W = [starts[0]], [ends[0]], [0]
    for k in range(1, n):
        if joined[k - 1] and ends[k] - S[-1] <= cfg.joint_span_s:
            E[-1] = ends[k]
            W[-1] += 1 if starts[k] > ends[k - 1] + 1e-9 else 0    # a JOINT_MAX_S cut is not a weld
        else:
            S.append(starts[k])
            E.append(ends[k])
            W.append(0)
    return np.asarray(S), np.asarray(E), np.asarray(W, float)


def _window_rates(imu, t, s, e):
    """Mean measured y, z rate over windows [s, e] (n, 2)."""
    out = np.zeros((len(s), 2))
    for c, a in ((0, "y"), (1, "z")):
        th = np.concatenate([[0.0], np.cumsum(np.asarray(imu[f"dtheta_{a}_rad"], float)[1:])])
        out[:, c] = (np.interp(e, t, th) - np.interp(s, t, th)) / (e - s)
    return out


def prepare(logs, ctx):
    """Per epoch: mean measured y, z rate over the window ending at that epoch (n_ep, 2), the window's
    length T (0: no window ends here), the Earth-rate sign (+1; -1 in the reversed run), the
    g-sensitivity variance of the window and its dogleg count over T^2 (times joint_dogleg_rad^2 at
    ``params`` time, so a tuner's dogleg noise reaches the rows without preparing them again)."""
    n_ep = ctx.n_ep
    mean = np.zeros((n_ep, 2))
    T = np.zeros(n_ep)
    sign = np.ones(n_ep)
    extra = np.zeros(n_ep)
    ndog = np.zeros(n_ep)
    imu = get(logs, "imu")
    if imu is None or n_ep < 2:
        return mean, T, sign, extra, ndog
    t = np.asarray(ctx.t, float)
    t_ep = ctx.t_ep
    s, e = joint_windows(logs, t, ctx.cfg)
    if len(s):
        nm = ctx.cfg.noise
        Tw = e - s
        sig = np.sqrt(nm.gyro_arw_radps_rthz ** 2 / Tw + 2.0 * nm.joint_axis_rad ** 2 / (Tw * Tw))
        s, e, nw = joint_spans(logs, s, e, ctx.cfg, _window_rates(imu, t, s, e), sig)
    if len(s) == 0:
        return mean, T, sign, extra, ndog
    # snap to epochs: the window ends at the last epoch inside it and starts at the first one
    j1 = np.searchsorted(t_ep, e, side="right") - 1
    j0 = np.searchsorted(t_ep, s, side="left")
    ok = (j1 > j0) & (j0 >= 1)
    j0, j1, nw = j0[ok], j1[ok], nw[ok]
    idx = ctx.k0 + ctx.dec * np.arange(n_ep)
    for c, a in ((0, "y"), (1, "z")):
        th = np.concatenate([[0.0], np.cumsum(np.asarray(imu[f"dtheta_{a}_rad"], float)[1:])])  # theta(t_k)
        mean[j1, c] = (th[idx[j1]] - th[idx[j0]]) / (t[idx[j1]] - t[idx[j0]])
    T[j1] = t[idx[j1]] - t[idx[j0]]
    ndog[j1] = nw / (T[j1] * T[j1])                  # the doglegs inside a span (x joint_dogleg_rad^2)
    kg = _g_sensitivity(logs)
    if kg > 0:
        dtk = np.diff(t, prepend=t[0])
        dtk[0] = dtk[1] if len(dtk) > 1 else 1.0
        fw = np.zeros((len(j1), 3))
        f_all = np.zeros((len(t), 3))
        for c, a in enumerate("xyz"):
            dv = np.asarray(imu[f"dvel_{a}_mps"], float)
            f_all[:, c] = dv / dtk
            cv = np.concatenate([[0.0], np.cumsum(dv[1:])])
            fw[:, c] = (cv[idx[j1]] - cv[idx[j0]]) / (t[idx[j1]] - t[idx[j0]])
        f_run = np.median(f_all, axis=0)
        extra[j1] += (kg * np.linalg.norm(fw - f_run, axis=1)) ** 2
    return np.ascontiguousarray(mean), T, sign, extra, ndog


def _g_sensitivity(logs) -> float:
    """The gyros' g-sensitivity from the log's IMU datasheet [rad/s per m/s^2] (0 without one)."""
    from ..datasheet import datasheet_from_meta

    ds = datasheet_from_meta(get(logs, "meta") or {})
    if ds is None:
        return 0.0
    v = float(ds.gyro.get("g_sensitivity_deg_h_per_g", 0.0) or 0.0)
    return math.radians(v) / 3600.0 / 9.80665 if math.isfinite(v) else 0.0


def params(cfg, ctx):
    nm = cfg.noise
    return JointPar(nm.gyro_arw_radps_rthz ** 2, nm.joint_axis_rad ** 2, nm.joint_dogleg_rad ** 2, cfg.gate_sigma)


@jit
def candidates(ep, w, data, par, slot0, aux0, mem0, m):
    mean, T, sign, extra, ndog = data
    Tw = T[ep]
    if Tw <= 0.0:
        return m
    C = w.C_nb
    lat = w.llh[0]
    wn, wu = earth_rate_nb(lat)                      # omega_ie^n = (0, cos lat, sin lat) Omega (ENU)
    we_n = wn * sign[ep]
    we_u = wu * sign[ep]
    r = par.arw2 / Tw + 2.0 * par.axis2 / (Tw * Tw) + par.dog2 * ndog[ep] + extra[ep]
    for i in range(2):
        b = i + 1                                    # body y, z
        earth = C[1, b] * we_n + C[2, b] * we_u      # (C_bn omega_ie^n)_b
        q = mean[ep, i] - w.b_g[b] - earth
        m = add_row(w, m, slot0 + i, q, r, -par.gate, par.gate)
    return m


@jit
def predict(w, slot0, aux0):
    """q(navigator) - q(true) = eps_y, eps_z (true minus estimated gyro bias)."""
    w.hv[slot0] = w.xs[10]
    w.hv[slot0 + 1] = w.xs[11]


@jit
def jacobian(w, slot0, aux0):
    w.H[slot0, 10] = 1.0
    w.H[slot0 + 1, 11] = 1.0


OBSERVATION = Observation(
    name="straight_joint", slots=("joint_wy", "joint_wz"), use_field="use_straight_joint",
    prepare=prepare, params=params, candidates=candidates, predict=predict, jacobian=jacobian,
    reverse=("instant", "instant", "instant", "instant", "instant"), reverse_sign=(-1.0, 1.0, -1.0, 1.0, 1.0),
    gate_is_classifier=True, releases_consider=True, suppresses=("zupt", "joint_length", "odometer", "nhc", "pendulum"),
    # tunable by the issue-18 study (scenarios.gym_env.tunable_params); NoiseTuning-v0's DEFAULT_PARAMS
    # and observation statistics stay the released odometer / NHC / pendulum ones
    noise_fields=("gyro_arw_radps_rthz", "joint_axis_rad", "joint_dogleg_rad"),
    tunable=("joint_axis_rad", "joint_dogleg_rad"),
    config_fields=("gate_sigma", "joint_min_m"),
    log_columns={"imu": ("time_s", "dtheta_y_rad", "dtheta_z_rad", "dvel_y_mps", "dvel_z_mps"),
                 "odometer": ("time_s", "odo_distance_m")},
    doc=__doc__.splitlines()[0])
