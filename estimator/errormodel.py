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

Observations (seed eq. 12, each switchable; all "computed minus measured" except the pendulums,
which follow the seed's "B - Pitch"):

    0  v_x^b - v_odo      h = v_x^b(C_c, v_c) - (1 + dk) v_x^b(C_true, v_c - dv)
    1  v_y^b              h = v_y^b(C_c, v_c) - v_y^b(C_true, v_c - dv)
    2  v_z^b              (idem, z)
    3  B1 - B1(C_c)       h = B1(C_true) - B1(C_c),  B1(C) = atan2(C[2,0] + a_x/g, C[2,2] + a_z/g)
    4  B2 - B2(C_c)       h = B2(C_true) - B2(C_c),  B2(C) = atan2(C[2,1] + a_y/g, C[2,2] + a_z/g)
    5-7  ZUPT: v_c        h = dv
    8-10 marker: llh_c - llh_marker,  h = [dlat, dlon, dh]

The pendulum functions are the angles of the specific force f_b = a_b - C_bn g_n in body axes, i.e.
the direction a settled pendulum hangs in. With a_b = 0 they are the seed's static model (the exact
static-limit angles of docs/conventions.md: B1 is pitch only when roll is zero, B2 is roll). The
runner supplies a_b from the odometer and the gyros (along-track dv/dt, centripetal omega_z v and
-omega_y v), never from the accelerometers, whose specific force is what the pendulum also feels:
without it a pig in a bend reads the centripetal acceleration as roll (v^2 / (R g) rad), and the
NHC then turns that false roll into a false heading rate. Residual swing is covered by the noise.
Everything here is numba-compiled and callable from Python with float64 arrays.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from navcore import geodesy as _geo

from .filter_linalg import csr_rows

_A = float(_geo.A)
_E2 = float(_geo.E2)
_W = float(_geo.OMEGA_IE)

N_OBS = 11
OBS_NAMES = ("odometer", "nhc_y", "nhc_z", "pendulum_b1", "pendulum_b2", "zupt_e", "zupt_n", "zupt_u",
             "marker_lat", "marker_lon", "marker_h")
STATE_NAMES = ("psi_e", "psi_n", "psi_u", "dv_e", "dv_n", "dv_u", "dlat", "dlon", "dh",
               "eps_x", "eps_y", "eps_z", "nabla_x", "nabla_y", "nabla_z", "dk_odo")
CONSIDER_STATES = (2, 11)   # psi_u (heading), eps_z (z-gyro bias): the Schmidt consider states
PEND_G = 9.80665            # g that normalises the pendulums' kinematic acceleration (u = a_b / g)


@numba.njit(cache=True)
def _radii(lat):
    s = math.sin(lat)
    w2 = 1.0 - _E2 * s * s
    w = math.sqrt(w2)
    return _A * (1.0 - _E2) / (w2 * w), _A / w


@numba.njit(cache=True)
def _gravity(lat, h):
    # same formula as navcore.geodesy.normal_gravity
    s2 = math.sin(lat) ** 2
    g0 = 9.7803253359 * (1.0 + 0.00193185265241 * s2) / math.sqrt(1.0 - _E2 * s2)
    f = 1.0 / 298.257223563
    mr = _W ** 2 * _A ** 2 * (_A * (1.0 - f)) / 3.986004418e14
    return g0 * (1.0 - 2.0 / _A * (1.0 + f + mr - 2.0 * f * s2) * h + 3.0 * h * h / (_A * _A))


@numba.njit(cache=True)
def dcm_from_quat_nb(q, C):
    x, y, z, w = q[0], q[1], q[2], q[3]
    C[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    C[0, 1] = 2.0 * (x * y - z * w)
    C[0, 2] = 2.0 * (x * z + y * w)
    C[1, 0] = 2.0 * (x * y + z * w)
    C[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    C[1, 2] = 2.0 * (y * z - x * w)
    C[2, 0] = 2.0 * (x * z - y * w)
    C[2, 1] = 2.0 * (y * z + x * w)
    C[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@numba.njit(cache=True)
def rotvec_dcm_nb(px, py, pz, R):
    """Exact rotation matrix exp([p x]) (Rodrigues), stable near zero."""
    th2 = px * px + py * py + pz * pz
    if th2 < 1e-4:
        # series exact to double precision below 0.01 rad (next terms ~ th^8 / 9!)
        a = 1.0 - th2 / 6.0 * (1.0 - th2 / 20.0 * (1.0 - th2 / 42.0))
        b = 0.5 - th2 / 24.0 * (1.0 - th2 / 30.0 * (1.0 - th2 / 56.0))
    else:
        th = math.sqrt(th2)
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
    R[0, 0] = 1.0 - b * (py * py + pz * pz)
    R[0, 1] = -a * pz + b * px * py
    R[0, 2] = a * py + b * px * pz
    R[1, 0] = a * pz + b * px * py
    R[1, 1] = 1.0 - b * (px * px + pz * pz)
    R[1, 2] = -a * px + b * py * pz
    R[2, 0] = -a * py + b * px * pz
    R[2, 1] = a * px + b * py * pz
    R[2, 2] = 1.0 - b * (px * px + py * py)


@numba.njit(cache=True)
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
    m, n = _radii(lat)
    mh = m + h
    nh = n + h
    cl = math.cos(lat)
    sl = math.sin(lat)
    tl = sl / cl
    ve, vn = v[0], v[1]
    g = _gravity(lat, h)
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


@numba.njit(cache=True)
def discretize(F, G, dt, Phi, Gam, work):
    """Phi = I + F dt + F^2 dt^2/2 and Gam = (I + F dt/2) G dt (work: nx x nx scratch).

    F is sparse (about 50 of 225 entries): F^2 and F G use its row lists."""
    nx = F.shape[0]
    nw = G.shape[1]
    cnt = np.zeros(nx, np.int64)
    idx = np.zeros((nx, nx), np.int64)
    val = np.zeros((nx, nx))
    discretize_sparse(F, G, dt, Phi, Gam, work, cnt, idx, val)


@numba.njit(cache=True)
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


@numba.njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True, inline="always")
def _atan2_small(y, x):
    """atan2(y, x); a series when |y| << x (error < 1e-22 for |y/x| < 1e-2)."""
    if x > 0.0 and abs(y) < 1e-2 * x:
        u = y / x
        u2 = u * u
        return u * (1.0 - u2 * (1.0 / 3.0 - u2 * (0.2 - u2 * (1.0 / 7.0 - u2 / 9.0))))
    return math.atan2(y, x)


@numba.njit(cache=True, inline="always")
def _pend_accel(v):
    """(u_x, u_y, u_z) = a_b / g carried in v[3:6] (zero when v holds only the velocity)."""
    if v.shape[0] >= 6:
        return v[3], v[4], v[5]
    return 0.0, 0.0, 0.0


@numba.njit(cache=True)
def observe(x, C, v, dpos_scale_ok, out, R3, Ct):
    """Nonlinear h(x) for all N_OBS observations at computed attitude C (C_nb) and velocity v.

    ``out`` receives the 11 values; R3, Ct are 3x3 scratch. ``dpos_scale_ok`` is unused (kept for
    a stable signature). With x = 0 every h is exactly 0.
    """
    nx = x.shape[0]
    rotvec_dcm_nb(x[0], x[1], x[2], R3)
    for i in range(3):
        for j in range(3):
            Ct[i, j] = R3[i, 0] * C[0, j] + R3[i, 1] * C[1, j] + R3[i, 2] * C[2, j]
    vte = v[0] - x[3]
    vtn = v[1] - x[4]
    vtu = v[2] - x[5]
    dk = x[15] if nx > 15 else 0.0
    # body velocities: C^T v
    bc0 = C[0, 0] * v[0] + C[1, 0] * v[1] + C[2, 0] * v[2]
    bc1 = C[0, 1] * v[0] + C[1, 1] * v[1] + C[2, 1] * v[2]
    bc2 = C[0, 2] * v[0] + C[1, 2] * v[1] + C[2, 2] * v[2]
    bt0 = Ct[0, 0] * vte + Ct[1, 0] * vtn + Ct[2, 0] * vtu
    bt1 = Ct[0, 1] * vte + Ct[1, 1] * vtn + Ct[2, 1] * vtu
    bt2 = Ct[0, 2] * vte + Ct[1, 2] * vtn + Ct[2, 2] * vtu
    out[0] = bc0 - (1.0 + dk) * bt0
    out[1] = bc1 - bt1
    out[2] = bc2 - bt2
    # angle differences atan2(a_t, b_t) - atan2(a_c, b_c) in (-pi, pi], computed as one atan2
    # (accurate to an ulp of the difference itself, which matters for alpha = 0.01 sigma points).
    # The pendulums hang along the specific force f_b / g = C[2, :] + a_b / g (a_b: kinematic
    # acceleration in body axes, v[3:6] = a_b / g when given; zero = the seed's static model).
    ux, uy, uz = _pend_accel(v)
    at, bt, ac, bcc = Ct[2, 0] + ux, Ct[2, 2] + uz, C[2, 0] + ux, C[2, 2] + uz
    out[3] = _atan2_small(at * bcc - bt * ac, bt * bcc + at * ac)
    at, ac = Ct[2, 1] + uy, C[2, 1] + uy
    out[4] = _atan2_small(at * bcc - bt * ac, bt * bcc + at * ac)
    out[5] = x[3]
    out[6] = x[4]
    out[7] = x[5]
    out[8] = x[6]
    out[9] = x[7]
    out[10] = x[8]


@numba.njit(cache=True)
def observe_jacobian(C, v, H):
    """Analytic Jacobian of ``observe`` at x = 0 (H: N_OBS x nx, overwritten)."""
    nx = H.shape[1]
    H[:, :] = 0.0
    # v_b(true) = C^T (I - [psi x]) (v - dv) = C^T v - C^T dv - C^T (psi x v)
    # h_{0..2} = C^T dv + C^T (psi x v) = C^T dv - C^T [v x] psi ;  (odometer also + dk * v_b)
    vx, vy, vz = v[0], v[1], v[2]
    # -[v x] = [[0, vz, -vy], [-vz, 0, vx], [vy, -vx, 0]]
    for r in range(3):
        c0, c1, c2 = C[0, r], C[1, r], C[2, r]   # row r of C^T
        H[r, 0] = c1 * (-vz) + c2 * vy
        H[r, 1] = c0 * vz + c2 * (-vx)
        H[r, 2] = c0 * (-vy) + c1 * vx
        H[r, 3] = c0
        H[r, 4] = c1
        H[r, 5] = c2
    if nx > 15:
        H[0, 15] = -(C[0, 0] * v[0] + C[1, 0] * v[1] + C[2, 0] * v[2])
    # pendulums: d/dpsi of atan2(Ct[2,0] + ux, Ct[2,2] + uz) with Ct = (I + [psi x]) C
    # (u = a_b / g = v[3:6] when given, see ``observe``)
    # row 2 of [psi x] C: (-psi_n) C[0,:] + psi_e C[1,:]
    ux, uy, uz = _pend_accel(v)
    a, b = C[2, 0] + ux, C[2, 2] + uz
    den = a * a + b * b
    # dB1 = (b da - a db)/den ; da = -psi_n C00 + psi_e C10 ; db = -psi_n C02 + psi_e C12
    H[3, 0] = (b * C[1, 0] - a * C[1, 2]) / den
    H[3, 1] = (-b * C[0, 0] + a * C[0, 2]) / den
    a2 = C[2, 1] + uy
    den2 = a2 * a2 + b * b
    H[4, 0] = (b * C[1, 1] - a2 * C[1, 2]) / den2
    H[4, 1] = (-b * C[0, 1] + a2 * C[0, 2]) / den2
    for i in range(3):
        H[5 + i, 3 + i] = 1.0
        H[8 + i, 6 + i] = 1.0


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


def observe_np(x, C, v):
    out = np.zeros(N_OBS)
    observe(np.asarray(x, float), np.ascontiguousarray(C, float), np.asarray(v, float), True, out,
            np.zeros((3, 3)), np.zeros((3, 3)))
    return out


def jacobian_np(C, v, nx=15):
    H = np.zeros((N_OBS, nx))
    observe_jacobian(np.ascontiguousarray(C, float), np.asarray(v, float), H)
    return H
