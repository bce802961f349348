"""Odometer dead reckoning: the "uncorrected" track of the seed's Fig. 6.

What a pig's logs give without any filter: the attitude from the gyros alone (strapdown attitude
integration from the static initialisation, Earth rate and transport rate removed, gyro biases from
the static segment), and the distance from the odometer, laid along the body x axis:

    q_k = q(-zeta) * q_{k-1} * q(dtheta - b_g dt),   zeta = (omega_ie + omega_en) dt
    dp_n = C_nb(k - 1/2) [d_odo(t_k) - d_odo(t_{k-1}), 0, 0]

No accelerometer is used after levelling, no pendulum, no odometer-velocity or non-holonomic
update; heading and pitch errors from the gyro biases grow freely, so the track bends away from
the truth. (``integrate`` with no aiding, the pure strapdown navigator, is the "unaided" solution.)
"""
from __future__ import annotations

import math

import numba
import numpy as np

from navcore.nbgeo import dcm_nb, euler_nb, quat_from_rotvec_nb, quat_mul_nb

from .mechanization import NavState, _nav_rates
from navcore.jit import jit


@jit
def _dr_loop(time_s, dtheta, dist, gb, q0, llh0, out_llh, out_v, out_q, out_e):
    n = time_s.shape[0]
    qx, qy, qz, qw = q0[0], q0[1], q0[2], q0[3]
    lat, lon, h = llh0[0], llh0[1], llh0[2]
    ve = vn = vu = 0.0
    for k in range(n):
        if k > 0:
            dt = time_s[k] - time_s[k - 1]
            dd = dist[k] - dist[k - 1]
            ie_y, ie_z, en_x, en_y, en_z, g, m, nn = _nav_rates(lat, h, ve, vn)
            # attitude: body rotation minus gyro bias, nav-frame rotation
            bx = dtheta[k, 0] - gb[0] * dt
            by = dtheta[k, 1] - gb[1] * dt
            bz = dtheta[k, 2] - gb[2] * dt
            ax, ay, az, aw = quat_from_rotvec_nb(bx, by, bz)
            nx, ny, nz, nw = quat_from_rotvec_nb(-en_x * dt, -(ie_y + en_y) * dt, -(ie_z + en_z) * dt)
            # half-step attitude for laying the distance increment
            hx, hy, hz, hw = quat_from_rotvec_nb(0.5 * bx, 0.5 * by, 0.5 * bz)
            mx, my, mz, mw = quat_mul_nb(qx, qy, qz, qw, hx, hy, hz, hw)
            c00, c01, c02, c10, c11, c12, c20, c21, c22 = dcm_nb(mx, my, mz, mw)
            de, dn, du = c00 * dd, c10 * dd, c20 * dd
            tx, ty, tz, tw = quat_mul_nb(qx, qy, qz, qw, ax, ay, az, aw)
            qx, qy, qz, qw = quat_mul_nb(nx, ny, nz, nw, tx, ty, tz, tw)
            r = 1.0 / math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
            qx, qy, qz, qw = qx * r, qy * r, qz * r, qw * r
            lat += dn / (m + h)
            lon += de / ((nn + h) * math.cos(lat))
            h += du
            if dt > 0:
                ve, vn, vu = de / dt, dn / dt, du / dt
        out_llh[k, 0], out_llh[k, 1], out_llh[k, 2] = lat, lon, h
        out_v[k, 0], out_v[k, 1], out_v[k, 2] = ve, vn, vu
        out_q[k, 0], out_q[k, 1], out_q[k, 2], out_q[k, 3] = qx, qy, qz, qw
        r_, p_, y_ = euler_nb(qx, qy, qz, qw)
        out_e[k, 0], out_e[k, 1], out_e[k, 2] = r_, p_, y_


def dead_reckon(time_s, dtheta, odo_time, odo_distance, init: NavState, gyro_bias=None) -> dict:
    """Dead-reckoned track from ``init`` at ``time_s[0]`` (IMU rows from the initial epoch on)."""
    t = np.ascontiguousarray(time_s, dtype=float)
    dth = np.ascontiguousarray(dtheta, dtype=float)
    d = np.interp(t, np.asarray(odo_time, float), np.asarray(odo_distance, float))
    gb = np.zeros(3) if gyro_bias is None else np.asarray(gyro_bias, float).reshape(3)
    n = t.size
    llh = np.empty((n, 3))
    v = np.empty((n, 3))
    q = np.empty((n, 4))
    e = np.empty((n, 3))
    _dr_loop(t, dth, d, gb, np.asarray(init.q_nb, float), np.array([init.lat_rad, init.lon_rad, init.height_m]),
             llh, v, q, e)
    return {"time_s": t, "lat_rad": llh[:, 0], "lon_rad": llh[:, 1], "height_m": llh[:, 2], "vel_n": v, "q_nb": q,
            "roll_rad": e[:, 0], "pitch_rad": e[:, 1], "heading_rad": e[:, 2], "distance_m": d - d[0]}
