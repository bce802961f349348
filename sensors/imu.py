"""Ideal IMU from a kinematic truth table (the sensors <-> estimator contract).

For every interval (t_{k-1}, t_k] the truth is interpolated consistently with its own derivatives:

- latitude / longitude / height: cubic Hermite with (dlat, dlon, dh)/dt from the ENU velocity,
- ENU velocity: cubic Hermite with the given acc_* (= d vel_n / dt),
- attitude: cubic Hermite of the quaternion with dq/dt = 0.5 q (x) [omega_nb; 0], the body rate
  along the interpolant being omega_nb = 2 vec(q* (x) dq/dt) / |q|^2 (exact for the normalised path).

Along that path the continuous rates are
    omega_ib_b = omega_nb_b + C_bn (omega_ie_n + omega_en_n)
    f_b        = C_bn (a_n + (2 omega_ie_n + omega_en_n) x v_n - g_n)
(WGS84 radii, Earth rate, transport rate and normal gravity from navcore.geodesy) and the
increments dtheta_k, dvel_k are their integrals over the interval by Gauss-Legendre quadrature
(4 nodes: exact for the degree-7 polynomial part). Rates are increment / dt (docs/conventions.md).
The first row has no previous interval: its increments are the instantaneous rates at t_0 times
(t_1 - t_0). Work is done in chunks so that memory stays bounded for long logs.
"""
from __future__ import annotations

import numpy as np

from navcore import geodesy as geo
from navcore.rotations import quat_multiply

_GL_X, _GL_W = np.polynomial.legendre.leggauss(3)
GL_TAU = 0.5 * (_GL_X + 1.0)        # nodes on (0, 1)
GL_W = 0.5 * _GL_W                  # weights summing to 1

IMU_COLUMNS = tuple(f"{p}_{a}_{u}" for p, u in (("gyro", "radps"), ("accel", "mps2"), ("dtheta", "rad"),
                                                ("dvel", "mps")) for a in "xyz")


def _rot_t_exact(q, v):
    u = q / np.linalg.norm(q, axis=-1, keepdims=True)
    uv = -u[..., :3]                    # conjugate: rotation by C^T
    w = u[..., 3:4]
    t = 2.0 * np.cross(uv, v)
    return v + w * t + np.cross(uv, t)


def _state(truth, sl):
    lat = truth["lat_rad"][sl]
    lon = truth["lon_rad"][sl]
    h = truth["height_m"][sl]
    vel = np.stack([truth["vel_e_mps"][sl], truth["vel_n_mps"][sl], truth["vel_u_mps"][sl]], axis=-1)
    acc = np.stack([truth["acc_e_mps2"][sl], truth["acc_n_mps2"][sl], truth["acc_u_mps2"][sl]], axis=-1)
    q = np.stack([truth["q_x"][sl], truth["q_y"][sl], truth["q_z"][sl], truth["q_w"][sl]], axis=-1)
    w = np.stack([truth["omega_nb_x_radps"][sl], truth["omega_nb_y_radps"][sl],
                  truth["omega_nb_z_radps"][sl]], axis=-1)
    return lat, lon, h, vel, acc, q, w


def _rates(lat, h, vel, acc, q, omega_nb):
    """Continuous omega_ib_b and f_b at given states (all arrays with matching leading shape)."""
    w_ie = geo.earth_rate_n(lat)
    w_en = geo.transport_rate_n(lat, h, vel)
    g_n = geo.gravity_n(lat, h)
    f_n = acc + np.cross(2.0 * w_ie + w_en, vel) - g_n
    return omega_nb + _rot_t_exact(q, w_ie + w_en), _rot_t_exact(q, f_n)


def _chunk(truth, i0, i1):
    """Increments for intervals ending at rows i0..i1-1 (i0 >= 1)."""
    lat, lon, h, vel, acc, q, w = _state(truth, slice(i0 - 1, i1))
    t = truth["time_s"][i0 - 1:i1]
    dt = np.diff(t)[:, None]
    # sign continuity of quaternion pairs
    q0, q1 = q[:-1], q[1:].copy()
    neg = np.sum(q0 * q1, axis=-1) < 0
    q1[neg] *= -1.0
    wq = np.concatenate([w, np.zeros(w.shape[:-1] + (1,))], axis=-1)
    qd0 = 0.5 * quat_multiply(q0, wq[:-1])
    qd1 = 0.5 * quat_multiply(q1, wq[1:])
    llr = geo.llh_rates(lat, h, vel)
    lat0, lat1, h0, h1 = lat[:-1], lat[1:], h[:-1], h[1:]
    dlat0, dlat1, dh0, dh1 = llr[:-1, 0], llr[1:, 0], llr[:-1, 2], llr[1:, 2]
    v0, v1, a0, a1 = vel[:-1], vel[1:], acc[:-1], acc[1:]
    dth = np.zeros((len(dt), 3))
    dv = np.zeros((len(dt), 3))
    d1 = dt[:, 0]
    for tau, wgt in zip(GL_TAU, GL_W):
        t2, t3 = tau * tau, tau ** 3
        h00, h10, h01, h11 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + tau, -2 * t3 + 3 * t2, t3 - t2
        g00, g10, g01, g11 = 6 * t2 - 6 * tau, 3 * t2 - 4 * tau + 1, -6 * t2 + 6 * tau, 3 * t2 - 2 * tau
        la = h00 * lat0 + h10 * d1 * dlat0 + h01 * lat1 + h11 * d1 * dlat1
        hh = h00 * h0 + h10 * d1 * dh0 + h01 * h1 + h11 * d1 * dh1
        vv = h00 * v0 + h10 * dt * a0 + h01 * v1 + h11 * dt * a1
        aa = (g00 * v0 + g01 * v1) / dt + g10 * a0 + g11 * a1
        qq = h00 * q0 + h10 * dt * qd0 + h01 * q1 + h11 * dt * qd1
        qdot = (g00 * q0 + g01 * q1) / dt + g10 * qd0 + g11 * qd1
        conj = qq * np.array([-1.0, -1.0, -1.0, 1.0])
        om = 2.0 * quat_multiply(conj, qdot)[:, :3] / np.sum(qq * qq, axis=-1, keepdims=True)
        w_ib, f_b = _rates(la, hh, vv, aa, qq, om)
        dth += wgt * w_ib
        dv += wgt * f_b
    return dth * dt, dv * dt


def _columns(truth):
    names = ("time_s", "lat_rad", "height_m", "vel_e_mps", "vel_n_mps", "vel_u_mps", "acc_e_mps2", "acc_n_mps2",
             "acc_u_mps2", "q_x", "q_y", "q_z", "q_w", "omega_nb_x_radps", "omega_nb_y_radps", "omega_nb_z_radps")
    return [np.ascontiguousarray(truth[c], dtype=np.float64) for c in names]


def first_row_rates(truth):
    """Instantaneous omega_ib_b and f_b at the first truth sample (shape (3,) each)."""
    lat, _lon, h, vel, acc, q, w = _state(truth, slice(0, 1))
    w_ib, f_b = _rates(lat, h, vel, acc, q, w)
    return w_ib[0], f_b[0]


def ideal_increments(truth, i0: int, i1: int, backend: str = "numba", cols=None):
    """(dtheta, dvel) of shape (i1 - i0, 3) for rows i0..i1-1 (row 0: instantaneous rate * dt)."""
    t = np.asarray(truth["time_s"])
    dth = np.empty((i1 - i0, 3))
    dv = np.empty((i1 - i0, 3))
    start = i0
    if i0 == 0:
        w_ib, f_b = first_row_rates(truth)
        dth[0] = w_ib * (t[1] - t[0])
        dv[0] = f_b * (t[1] - t[0])
        start = 1
    if start < i1:
        if backend == "numba":
            from . import _kernels as kern
            cols = cols if cols is not None else _columns(truth)
            kern.ideal_increments(*cols, start, i1, kern.TAU, kern.WGT, dth[start - i0:], dv[start - i0:])
        else:
            dth[start - i0:], dv[start - i0:] = _chunk(truth, start, i1)
    return dth, dv


def ideal_imu(truth, chunk: int = 20000, backend: str = "numba") -> dict[str, np.ndarray]:
    """Noise-free IMU table (navcore 'imu' columns) from a truth table; see the module docstring.

    ``backend``: "numba" (compiled kernel, default) or "numpy" (vectorised reference).
    """
    t = np.asarray(truth["time_s"], dtype=float)
    n = len(t)
    if n < 2:
        raise ValueError("ideal_imu needs at least two truth samples")
    dth = np.empty((n, 3))
    dv = np.empty((n, 3))
    cols = _columns(truth) if backend == "numba" else None
    for i0 in range(0, n, chunk):
        i1 = min(n, i0 + chunk)
        dth[i0:i1], dv[i0:i1] = ideal_increments(truth, i0, i1, backend, cols)
    dt = interval_lengths(t)
    out = {"time_s": t.copy()}
    for i, a in enumerate("xyz"):
        out[f"gyro_{a}_radps"] = dth[:, i] / dt
        out[f"accel_{a}_mps2"] = dv[:, i] / dt
        out[f"dtheta_{a}_rad"] = dth[:, i].copy()
        out[f"dvel_{a}_mps"] = dv[:, i].copy()
    return out


def interval_lengths(t):
    """dt of each row's interval (row 0 uses t1 - t0)."""
    t = np.asarray(t, dtype=float)
    dt = np.empty(len(t))
    dt[1:] = np.diff(t)
    dt[0] = t[1] - t[0]
    return dt
