"""The seed's 15-state psi-angle error model and its observations (Yang, Yang & Shen 2012, sec. 2).

Error state (``error = computed - true`` for velocity and position, as the seed's
"true = measured - error"):

    x = [psi (3), dv_n (3), dlat, dlon, dh, eps (3), nabla (3) (, dk)]
         0..2     3..5      6     7     8    9..11    12..14    15

- ``psi``: attitude error of the computed frame. The computed attitude C_c (= q_nb of the
  navigator) and the true one are related by ``C_true = R(psi) @ C_c`` with R the exact rotation of
  rotation vector psi (first order: ``C_true = (I + [psi x]) C_c``; the seed's eq. 11,
  ``C_n^c = I - [phi x]``). Closed-loop feedback: ``q_nb <- q(psi) * q_nb``.
- ``dv``: ENU velocity error; ``dlat, dlon`` [rad], ``dh`` [m]: position error.
- ``eps``: residual gyro bias (true bias minus the navigator's bias estimate), body axes, rad/s;
  ``nabla``: residual accelerometer bias, m/s^2. Feedback adds them to the bias estimates.
- ``dk`` (optional 16th state): residual odometer scale error, ``v_odo = (1 + dk) v_x^b``.

Psi-angle differential equations (seed eqs. 1-8, with the meridian / prime-vertical radii M, N
instead of one radius R, and rates taken at the computed position as the psi-angle model does):

    psi'   = -omega_in x psi - C_nb eps                                    (1)
    dv'    = f_n x psi + C_nb nabla - (2 omega_ie + omega_en) x dv + dg       (2)
             dg = [-g cos(lat) dlon, -g dlat, 2 g/(R) dh]  (gravity error of the psi model)
    dlat'  = dv_N/(M+h) - v_N dh/(M+h)^2                                   (6)
    dlon'  = dv_E sec/(N+h) + v_E tan sec dlat/(N+h) - v_E sec dh/(N+h)^2    (7)
    dh'    = dv_U                                                          (8)
    eps'   = -eps/tau_g + w_bg ,  nabla' = -nabla/tau_a + w_ba ,  dk' = w_k

White sensor noise enters through G (gyro noise into psi by -C_nb, accel noise into dv by C_nb).
Discretisation over an update interval dt (seed eq. 9): Phi = I + F dt + F^2 dt^2 / 2 and the
noise coefficient T = (I + F dt / 2) G dt acting on the per-interval noise W of covariance
Qw = diag(ARW^2, VRW^2) / dt (the seed's augmented process-noise states); bias driving noise is
additive, Q_add = diag(psd) dt.

Observations (seed eq. 12: odometer, NHC, pendulums; plus ZUPT and surveyed fixes) are one
module each in ``estimator.observations`` (prediction h, Jacobian H, noise, gate, time-reversal
parity, log columns), collected by the registry there.
Everything here is numba-compiled and callable from Python with float64 arrays.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from navcore.nbgeo import OMEGA_IE as _W
from navcore.nbgeo import normal_gravity_nb, radii_nb

from .filter_linalg import csr_rows
from navcore.jit import jit

STATE_NAMES = ("psi_e", "psi_n", "psi_u", "dv_e", "dv_n", "dv_u", "dlat", "dlon", "dh",
               "eps_x", "eps_y", "eps_z", "nabla_x", "nabla_y", "nabla_z", "dk_odo")
CONSIDER_STATES = (2, 11)   # psi_u (heading), eps_z (z-gyro bias): the Schmidt consider states


@jit
def error_model_F(C, v, llh, f_n, tau_g, tau_a, w_sign, F, G):
    """Continuous-time F (nx x nx) and G (nx x 6) at the computed state; F and G are overwritten.

    ``C`` = C_nb (3x3), ``v`` ENU velocity, ``llh`` [lat, lon, h], ``f_n`` specific force in n
    (mean over the interval), ``tau_*`` bias correlation times (inf = constant/random walk),
    ``w_sign`` = +1 (or -1 for the time-reversed navigator, whose Earth turns the other way).
    """
    nx = F.shape[0]
    F[:, :] = 0.0
    G[:, :] = 0.0
    lat, h = llh[0], llh[2]
    m, n = radii_nb(lat)
    mh = m + h
    nh = n + h
    cl = math.cos(lat)
    sl = math.sin(lat)
    tl = sl / cl
    ve, vn = v[0], v[1]
    g = normal_gravity_nb(lat, h)
    wie_y = w_sign * _W * cl
    wie_z = w_sign * _W * sl
    wen_x = -vn / mh
    wen_y = ve / nh
    wen_z = ve * tl / nh
    # psi' = -omega_in x psi - C eps
    wx, wy, wz = wen_x, wie_y + wen_y, wie_z + wen_z
    F[0, 1] = wz
    F[0, 2] = -wy
    F[1, 0] = -wz
    F[1, 2] = wx
    F[2, 0] = wy
    F[2, 1] = -wx
    for i in range(3):
        for j in range(3):
            F[i, 9 + j] = -C[i, j]
            F[3 + i, 12 + j] = C[i, j]
            G[i, j] = -C[i, j]
            G[3 + i, 3 + j] = C[i, j]
    # dv' = f x psi  ->  [f x] psi
    fx, fy, fz = f_n[0], f_n[1], f_n[2]
    F[3, 1] = -fz
    F[3, 2] = fy
    F[4, 0] = fz
    F[4, 2] = -fx
    F[5, 0] = -fy
    F[5, 1] = fx
    # - (2 w_ie + w_en) x dv
    cx, cy, cz = wen_x, 2.0 * wie_y + wen_y, 2.0 * wie_z + wen_z
    F[3, 4] = cz
    F[3, 5] = -cy
    F[4, 3] = -cz
    F[4, 5] = cx
    F[5, 3] = cy
    F[5, 4] = -cx
    # gravity error (psi model): tilt of the true vertical and the free-air gradient
    F[3, 7] = -g * cl
    F[4, 6] = -g
    F[5, 8] = 2.0 * g / math.sqrt(mh * nh)
    # position
    F[6, 4] = 1.0 / mh
    F[6, 8] = -vn / (mh * mh)
    F[7, 3] = 1.0 / (nh * cl)
    F[7, 6] = ve * tl / (nh * cl)
    F[7, 8] = -ve / (nh * nh * cl)
    F[8, 5] = 1.0
    if not math.isinf(tau_g):
        for i in range(9, 12):
            F[i, i] = -1.0 / tau_g
    if not math.isinf(tau_a):
        for i in range(12, 15):
            F[i, i] = -1.0 / tau_a


@jit
def discretize(F, G, dt, Phi, Gam, work):
    """Phi = I + F dt + F^2 dt^2/2 and Gam = (I + F dt/2) G dt (work: nx x nx scratch).

    F is sparse (about 50 of 225 entries): F^2 and F G use its row lists."""
    nx = F.shape[0]
    nw = G.shape[1]
    cnt = np.zeros(nx, np.int64)
    idx = np.zeros((nx, nx), np.int64)
    val = np.zeros((nx, nx))
    discretize_sparse(F, G, dt, Phi, Gam, work, cnt, idx, val)


@jit
def discretize_sparse(F, G, dt, Phi, Gam, work, cnt, idx, val):
    """``discretize`` with caller-provided row-list scratch (cnt, idx, val: nx, nx x nx, nx x nx)."""
    nx = F.shape[0]
    nw = G.shape[1]
    csr_rows(F, cnt, idx, val)
    h2 = 0.5 * dt * dt
    for i in range(nx):
        for j in range(nx):
            work[i, j] = 0.0
        for a in range(cnt[i]):
            k = idx[i, a]
            fik = val[i, a]
            for b in range(cnt[k]):
                work[i, idx[k, b]] += fik * val[k, b]
    for i in range(nx):
        for j in range(nx):
            Phi[i, j] = F[i, j] * dt + work[i, j] * h2
        Phi[i, i] += 1.0
    for i in range(nx):
        for j in range(nw):
            s = G[i, j]
            for a in range(cnt[i]):
                s += 0.5 * dt * val[i, a] * G[idx[i, a], j]
            Gam[i, j] = s * dt


# ----------------------------------------------------------------------------- numpy helpers
def continuous_model(C, v, llh, f_n, nx=15, tau_g=np.inf, tau_a=np.inf, w_sign=1.0):
    """(F, G) as new numpy arrays (convenience wrapper for tests and plots)."""
    F = np.zeros((nx, nx))
    G = np.zeros((nx, 6))
    error_model_F(np.ascontiguousarray(C, float), np.asarray(v, float), np.asarray(llh, float),
                  np.asarray(f_n, float), float(tau_g), float(tau_a), float(w_sign), F, G)
    return F, G


def discrete_model(F, G, dt):
    nx = F.shape[0]
    Phi = np.zeros((nx, nx))
    Gam = np.zeros((nx, G.shape[1]))
    discretize(F, G, float(dt), Phi, Gam, np.zeros((nx, nx)))
    return Phi, Gam


def process_noise(noise, dt, nx=15):
    """(Qw 6x6 covariance of the per-interval white noise, Q_add nx x nx additive bias noise)."""
    qw = np.diag([noise.gyro_arw_radps_rthz ** 2] * 3 + [noise.accel_vrw_mps2_rthz ** 2] * 3) / dt
    qa = np.zeros((nx, nx))
    for i in range(9, 12):
        qa[i, i] = noise.bias_psd("gyro") * dt
    for i in range(12, 15):
        qa[i, i] = noise.bias_psd("accel") * dt
    if nx > 15:
        qa[15, 15] = noise.odo_scale_rw_rts ** 2 * dt
    return qw, qa
