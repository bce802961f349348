"""Pendulums B1 (body x-z plane) and B2 (y-z plane): the direction of the specific force
(the seed's fourth and fifth observations, ``B - B(C_nb)``).

A settled pendulum hangs along f_b = a_b - C_bn g_n, so with ``u = a_b / g``

    B1(C) = atan2(C[2,0] + u_x, C[2,2] + u_z),   B2(C) = atan2(C[2,1] + u_y, C[2,2] + u_z)

(with u = 0 the seed's static model: the exact static-limit angles of docs/conventions.md, B1 is
pitch only when roll is zero, B2 is roll). The kinematic acceleration a_b = (dv/dt, omega_z v,
-omega_y v) comes from the odometer and the gyros (``pendulum_kinematics``), never from the
accelerometers, whose specific force is what the pendulum also feels: without it a pig in a bend
reads the centripetal acceleration as roll (v^2 / (R g) rad) and the NHC then turns that false
roll into a false heading rate. Residual swing is covered by the noise (``pendulum_rad``; B1 adds
``pendulum_b1_extra_rad`` root-sum-square for the along-track surge).

Data: (n_ep, 5) [B1, B2, a_x / g, omega_y, omega_z] and validity; time reversal: instantaneous,
omega odd (the reverse filter multiplies it by its own, also reversed, forward speed).
"""
from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from navcore import rotations as rot

from ._util import add_row, get, interp_ok
from .base import Observation
from navcore.jit import jit

PendulumPar = namedtuple("PendulumPar", "var_b1 var_b2 gate")

PEND_G = 9.80665            # g that normalises the pendulums' kinematic acceleration (u = a_b / g)


def pendulum_kinematics(logs, t_ep, cfg, gyro_bias=None) -> np.ndarray:
    """(n_ep, 3) [a_x / g, omega_y, omega_z]: what the pendulums feel besides gravity.

    dv/dt is the odometer's second difference over ``pendulum_accel_window_s`` (zero when the
    odometer is absent or not used) and omega the gyro rate averaged over the same window, minus
    ``gyro_bias``; the filter multiplies omega by its own forward speed at each epoch.
    """
    n = len(t_ep)
    out = np.zeros((n, 3))
    wdw = float(cfg.pendulum_accel_window_s)
    if not cfg.pendulum_accel_compensation or wdw <= 0:
        return out
    odo = get(logs, "odometer")
    if cfg.use_odometer and odo is not None and len(odo["time_s"]) >= 2:
        to = np.asarray(odo["time_s"], float)
        do = np.asarray(odo["odo_distance_m"], float)
        d = lambda tt: np.interp(np.clip(tt, to[0], to[-1]), to, do)  # noqa: E731
        out[:, 0] = (d(t_ep + wdw) - 2.0 * d(t_ep) + d(t_ep - wdw)) / (wdw * wdw) / PEND_G
    imu = get(logs, "imu")
    ti = np.asarray(imu["time_s"], float)
    gb = np.zeros(3) if gyro_bias is None else np.asarray(gyro_bias, float).reshape(3)
    for c, a in ((1, "y"), (2, "z")):
        th = np.concatenate([[0.0], np.cumsum(np.asarray(imu[f"dtheta_{a}_rad"], float)[1:])])
        lo = np.clip(t_ep - 0.5 * wdw, ti[0], ti[-1])
        hi = np.clip(t_ep + 0.5 * wdw, ti[0], ti[-1])
        span = np.maximum(hi - lo, 1e-9)
        out[:, c] = (np.interp(hi, ti, th) - np.interp(lo, ti, th)) / span - gb[c]
    return out


def prepare(logs, ctx):
    pen = get(logs, "pendulum")
    n_ep = ctx.n_ep
    if pen is None or len(pen["time_s"]) < 2:
        return np.zeros((n_ep, 5)), np.zeros(n_ep, bool)
    t_ep = ctx.t_ep
    tp = np.asarray(pen["time_s"], float)
    b1, ok1 = interp_ok(tp, np.unwrap(np.asarray(pen["b1_rad"], float)), t_ep)
    b2, _ = interp_ok(tp, np.unwrap(np.asarray(pen["b2_rad"], float)), t_ep)
    kin = pendulum_kinematics(logs, t_ep, ctx.cfg, ctx.gyro_bias)
    return np.ascontiguousarray(np.column_stack([rot.wrap_pi(b1), rot.wrap_pi(b2), kin])), ok1


def params(cfg, ctx):
    nm = cfg.noise
    s1 = math.hypot(nm.pendulum_rad, nm.pendulum_b1_extra_rad)
    return PendulumPar(s1 * s1, nm.pendulum_rad * nm.pendulum_rad, cfg.gate_sigma)


@jit
def _atan2_small(y, x):
    """atan2(y, x); a series when |y| << x (error < 1e-22 for |y/x| < 1e-2)."""
    if x > 0.0 and abs(y) < 1e-2 * x:
        u = y / x
        u2 = u * u
        return u * (1.0 - u2 * (1.0 / 3.0 - u2 * (0.2 - u2 * (1.0 / 7.0 - u2 / 9.0))))
    return math.atan2(y, x)


@jit
def candidates(ep, w, data, par, slot0, aux0, mem0, m):
    pend, pend_ok = data
    C, v, u = w.C_nb, w.v_n, w.aux
    if pend.shape[1] >= 5:
        # u = a_b / g = (a_x, omega_z v_x, -omega_y v_x) / g with the navigator's forward speed
        vbx = (C[0, 0] * v[0] + C[1, 0] * v[1] + C[2, 0] * v[2]) / PEND_G
        u[aux0] = pend[ep, 2]
        u[aux0 + 1] = pend[ep, 4] * vbx
        u[aux0 + 2] = -pend[ep, 3] * vbx
    if not pend_ok[ep]:
        return m
    b1c = math.atan2(C[2, 0] + u[aux0], C[2, 2] + u[aux0 + 2])
    b2c = math.atan2(C[2, 1] + u[aux0 + 1], C[2, 2] + u[aux0 + 2])
    z1 = (pend[ep, 0] - b1c + math.pi) % (2.0 * math.pi) - math.pi
    z2 = (pend[ep, 1] - b2c + math.pi) % (2.0 * math.pi) - math.pi
    m = add_row(w, m, slot0, z1, par.var_b1, -par.gate, par.gate)
    return add_row(w, m, slot0 + 1, z2, par.var_b2, -par.gate, par.gate)


@jit
def predict(w, slot0, aux0):
    """B(C_true) - B(C_nb) as one atan2 of the angle difference (accurate to an ulp of the
    difference itself, which matters for alpha = 0.01 sigma points)."""
    C, Ct, u = w.C_nb, w.C_true, w.aux
    ux, uy, uz = u[aux0], u[aux0 + 1], u[aux0 + 2]
    at, bt, ac, bcc = Ct[2, 0] + ux, Ct[2, 2] + uz, C[2, 0] + ux, C[2, 2] + uz
    w.hv[slot0] = _atan2_small(at * bcc - bt * ac, bt * bcc + at * ac)
    at, ac = Ct[2, 1] + uy, C[2, 1] + uy
    w.hv[slot0 + 1] = _atan2_small(at * bcc - bt * ac, bt * bcc + at * ac)


@jit
def jacobian(w, slot0, aux0):
    """d/dpsi of atan2(Ct[2,0] + u_x, Ct[2,2] + u_z) with Ct = (I + [psi x]) C: row 2 of
    [psi x] C is (-psi_n) C[0,:] + psi_e C[1,:]."""
    C, u, H = w.C_nb, w.aux, w.H
    a, b = C[2, 0] + u[aux0], C[2, 2] + u[aux0 + 2]
    den = a * a + b * b
    H[slot0, 0] = (b * C[1, 0] - a * C[1, 2]) / den
    H[slot0, 1] = (-b * C[0, 0] + a * C[0, 2]) / den
    a2 = C[2, 1] + u[aux0 + 1]
    den2 = a2 * a2 + b * b
    H[slot0 + 1, 0] = (b * C[1, 1] - a2 * C[1, 2]) / den2
    H[slot0 + 1, 1] = (-b * C[0, 1] + a2 * C[0, 2]) / den2


OBSERVATION = Observation(
    readmit=True,
    name="pendulum", slots=("pendulum_b1", "pendulum_b2"), use_field="use_pendulum",
    prepare=prepare, params=params, candidates=candidates, predict=predict, jacobian=jacobian, n_aux=3,
    reverse=("instant", "instant"), reverse_sign=((1.0, 1.0, 1.0, -1.0, -1.0), 1.0),
    noise_fields=("pendulum_rad", "pendulum_b1_extra_rad"), tunable=("pendulum_rad",),
    config_fields=("gate_sigma", "pendulum_accel_compensation", "pendulum_accel_window_s"),
    log_columns={"pendulum": ("time_s", "b1_rad", "b2_rad")}, doc=__doc__.splitlines()[0])
