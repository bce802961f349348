"""Strapdown inertial mechanization on WGS84 in the ENU navigation frame (docs/conventions.md).

One IMU step (``mech_step``) is the two-sample algorithm of Savage (1998) / Shin (2005) as used by
KF-GINS, written for ENU and a scalar-last quaternion ``q_nb``:

1. **Velocity** (first): body-frame specific-force integral with the rotation and two-sample
   sculling corrections

       dv_b = dvel + 1/2 dtheta x dvel + 1/12 (dtheta_prev x dvel + dvel_prev x dtheta),

   plus the second-order rotation term ``1/6 dtheta x (dtheta x dvel)`` (next term of the exact
   constant-rate expansion; it turns the velocity error under vigorous rotation from O(dt^2) into
   O(dt^3) globally at the cost of two cross products), projected into n with the attitude at t_{k-1} and the half nav-frame rotation
   ``(I - [zeta/2 x])``, zeta = (omega_ie + omega_en) dt; gravity (Somigliana, second-order
   free-air) and Coriolis ``-(2 omega_ie + omega_en) x v``. The nav-frame quantities are taken at
   the interval midpoint, extrapolated from a first predictor pass at t_{k-1}.
2. **Position**: trapezoidal velocity ``(v_{k-1} + v_k)/2`` with the curvature radii at the
   midpoint latitude/height.
3. **Attitude**: ``q_k = q(-zeta) * q_{k-1} * q(phi)`` with the two-sample coning vector
   ``phi = dtheta + 1/12 dtheta_prev x dtheta`` and zeta evaluated at the midpoint of the now
   known positions and velocities; exact rotation-vector quaternions, renormalised each step.

Increments in a row at t_k are integrals over (t_{k-1}, t_k] (docs/conventions.md "Time base").
Everything is scalar code inside numba (no temporary arrays), which is what makes the public
``integrate`` run at several million samples per second on one core.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from navcore import geodesy as _geo
from navcore import rotations as _rot

from navcore.nbgeo import (dcm_nb, earth_rate_nb, euler_nb, normal_gravity_nb, quat_from_rotvec_nb, quat_mul_nb,
                           radii_nb)
from navcore.jit import jit

__all__ = ["NavState", "mech_step", "integrate", "euler_from_quat", "state_at",
           "free_inertial_sigmas", "unaided_solution"]


# ----------------------------------------------------------------------------- state
@dataclass(frozen=True)
class NavState:
    """Navigation state: geodetic position, ENU velocity, attitude quaternion q_nb (x, y, z, w)."""

    time_s: float
    lat_rad: float
    lon_rad: float
    height_m: float
    vel_n: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q_nb: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))

    def __post_init__(self):
        v = np.array(self.vel_n, dtype=float).reshape(3)
        q = np.array(self.q_nb, dtype=float).reshape(4)
        nq = np.linalg.norm(q)
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(q)) and nq > 0):
            raise ValueError("NavState: velocity and quaternion must be finite, quaternion non-zero")
        for name in ("time_s", "lat_rad", "lon_rad", "height_m"):
            if not math.isfinite(float(getattr(self, name))):
                raise ValueError(f"NavState: {name} must be finite")
        v.setflags(write=False)
        q = q / nq
        q.setflags(write=False)
        object.__setattr__(self, "vel_n", v)
        object.__setattr__(self, "q_nb", q)
        for name in ("time_s", "lat_rad", "lon_rad", "height_m"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def from_euler(cls, time_s, lat_rad, lon_rad, height_m, vel_n, roll_rad, pitch_rad, heading_rad) -> "NavState":
        q = _rot.quat_from_dcm(_rot.dcm_from_euler(roll_rad, pitch_rad, heading_rad))
        return cls(time_s, lat_rad, lon_rad, height_m, np.asarray(vel_n, float), q)

    @property
    def llh(self) -> np.ndarray:
        return np.array([self.lat_rad, self.lon_rad, self.height_m])

    @property
    def euler(self) -> tuple[float, float, float]:
        """(roll, pitch, heading) [rad], navigation convention."""
        r, p, h = _rot.euler_from_dcm(_rot.dcm_from_quat(self.q_nb))
        return float(r), float(p), float(h)


# ----------------------------------------------------------------------------- numba helpers
@jit
def _nav_rates(lat, h, ve, vn):
    """omega_ie_n, omega_en_n (ENU) and gravity magnitude at (lat, h) with velocity (ve, vn)."""
    m, n = radii_nb(lat)
    sl = math.sin(lat)
    cl = math.cos(lat)
    ie_y, ie_z = earth_rate_nb(lat)
    en_x = -vn / (m + h)
    en_y = ve / (n + h)
    en_z = ve * sl / cl / (n + h)
    g = normal_gravity_nb(lat, h)
    return ie_y, ie_z, en_x, en_y, en_z, g, m, n


@jit
def _vel_increment(c, b, rates, vel, dt):
    """n-frame velocity change from the body specific-force integral b and gravity/Coriolis
    (c: C_nb as nine scalars, rates: (ie_y, ie_z, en_x, en_y, en_z, g), vel: (ve, vn, vu))."""
    c00, c01, c02, c10, c11, c12, c20, c21, c22 = c
    bx, by, bz = b
    ie_y, ie_z, en_x, en_y, en_z, g = rates
    ve, vn, vu = vel
    # C_nb(k-1) @ dv_b
    fx = c00 * bx + c01 * by + c02 * bz
    fy = c10 * bx + c11 * by + c12 * bz
    fz = c20 * bx + c21 * by + c22 * bz
    # (I - [zeta/2 x]) f, zeta = (omega_ie + omega_en) dt ; [a x] f = a x f
    zx = 0.5 * en_x * dt
    zy = 0.5 * (ie_y + en_y) * dt
    zz = 0.5 * (ie_z + en_z) * dt
    dfx = fx - (zy * fz - zz * fy)
    dfy = fy - (zz * fx - zx * fz)
    dfz = fz - (zx * fy - zy * fx)
    # gravity and Coriolis: (g_n - (2 w_ie + w_en) x v) dt
    wx = en_x
    wy = 2.0 * ie_y + en_y
    wz = 2.0 * ie_z + en_z
    dgx = -(wy * vu - wz * vn) * dt
    dgy = -(wz * ve - wx * vu) * dt
    dgz = (-g - (wx * vn - wy * ve)) * dt
    return dfx + dgx, dfy + dgy, dfz + dgz


@jit
def mech_core(q, vel, pos, th, dv, th_prev, dv_prev, dt):
    """One strapdown step on scalar tuples (q_nb, v_n, llh, dtheta, dvel and the previous
    increments); returns (qx, qy, qz, qw, ve, vn, vu, lat, lon, h)."""
    qx, qy, qz, qw = q
    ve, vn, vu = vel
    lat, lon, h = pos
    tx, ty, tz = th
    ax, ay, az = dv
    tpx, tpy, tpz = th_prev
    apx, apy, apz = dv_prev
    # ---- body-frame specific force integral with rotation + sculling
    bx = ax + 0.5 * (ty * az - tz * ay) + (tpy * az - tpz * ay + apy * tz - apz * ty) / 12.0
    by = ay + 0.5 * (tz * ax - tx * az) + (tpz * ax - tpx * az + apz * tx - apx * tz) / 12.0
    bz = az + 0.5 * (tx * ay - ty * ax) + (tpx * ay - tpy * ax + apx * ty - apy * tx) / 12.0
    # second-order rotation term 1/6 dtheta x (dtheta x dvel) (exact expansion for constant rates)
    cx = ty * az - tz * ay
    cy = tz * ax - tx * az
    cz = tx * ay - ty * ax
    bx += (ty * cz - tz * cy) / 6.0
    by += (tz * cx - tx * cz) / 6.0
    bz += (tx * cy - ty * cx) / 6.0
    c = dcm_nb(qx, qy, qz, qw)

    # ---- predictor at t_{k-1}, then nav quantities at the extrapolated midpoint
    ie_y, ie_z, en_x, en_y, en_z, g, m, n = _nav_rates(lat, h, ve, vn)
    dve, dvn, dvu = _vel_increment(c, (bx, by, bz), (ie_y, ie_z, en_x, en_y, en_z, g), (ve, vn, vu), dt)
    vme = ve + 0.5 * dve
    vmn = vn + 0.5 * dvn
    vmu = vu + 0.5 * dvu
    latm = lat + 0.5 * dt * vmn / (m + h)
    hm = h + 0.5 * dt * vmu
    ie_y, ie_z, en_x, en_y, en_z, g, m, n = _nav_rates(latm, hm, vme, vmn)
    dve, dvn, dvu = _vel_increment(c, (bx, by, bz), (ie_y, ie_z, en_x, en_y, en_z, g), (vme, vmn, vmu), dt)
    ve1 = ve + dve
    vn1 = vn + dvn
    vu1 = vu + dvu

    # ---- position: trapezoidal velocity, radii at the midpoint
    vme = 0.5 * (ve + ve1)
    vmn = 0.5 * (vn + vn1)
    vmu = 0.5 * (vu + vu1)
    m0, n0 = radii_nb(lat)
    latm = lat + 0.5 * dt * vmn / (m0 + h)
    hm = h + 0.5 * dt * vmu
    ie_y, ie_z, en_x, en_y, en_z, g, m, n = _nav_rates(latm, hm, vme, vmn)
    lat1 = lat + dt * vmn / (m + hm)
    lon1 = lon + dt * vme / ((n + hm) * math.cos(latm))
    h1 = h + dt * vmu

    # ---- attitude: q(-zeta) * q * q(phi)
    px = tx + (tpy * tz - tpz * ty) / 12.0
    py = ty + (tpz * tx - tpx * tz) / 12.0
    pz = tz + (tpx * ty - tpy * tx) / 12.0
    bqx, bqy, bqz, bqw = quat_from_rotvec_nb(px, py, pz)
    nqx, nqy, nqz, nqw = quat_from_rotvec_nb(-en_x * dt, -(ie_y + en_y) * dt, -(ie_z + en_z) * dt)
    rx, ry, rz, rw = quat_mul_nb(qx, qy, qz, qw, bqx, bqy, bqz, bqw)
    rx, ry, rz, rw = quat_mul_nb(nqx, nqy, nqz, nqw, rx, ry, rz, rw)
    s = 1.0 / math.sqrt(rx * rx + ry * ry + rz * rz + rw * rw)
    if rw < 0.0:
        s = -s
    return rx * s, ry * s, rz * s, rw * s, ve1, vn1, vu1, lat1, lon1, h1


# ----------------------------------------------------------------------------- public kernel
@jit
def mech_step(q, v, llh, dtheta, dvel, dtheta_prev, dvel_prev, dt, out_q, out_v, out_llh):
    """One strapdown step from t_{k-1} to t_k (float64 1-D arrays; outputs may alias inputs).

    q: q_nb (x, y, z, w) at t_{k-1}; v: ENU velocity; llh: [lat, lon, h];
    dtheta, dvel: body increments over (t_{k-1}, t_k]; dtheta_prev, dvel_prev: the previous
    interval's increments (two-sample coning/sculling); dt = t_k - t_{k-1}.
    """
    r = mech_core((q[0], q[1], q[2], q[3]), (v[0], v[1], v[2]), (llh[0], llh[1], llh[2]),
                   (dtheta[0], dtheta[1], dtheta[2]), (dvel[0], dvel[1], dvel[2]),
                   (dtheta_prev[0], dtheta_prev[1], dtheta_prev[2]), (dvel_prev[0], dvel_prev[1], dvel_prev[2]), dt)
    out_q[0] = r[0]
    out_q[1] = r[1]
    out_q[2] = r[2]
    out_q[3] = r[3]
    out_v[0] = r[4]
    out_v[1] = r[5]
    out_v[2] = r[6]
    out_llh[0] = r[7]
    out_llh[1] = r[8]
    out_llh[2] = r[9]


@jit
def euler_from_quat(q):
    """(roll, pitch, heading) of q_nb (x, y, z, w), heading in [0, 2 pi)."""
    return euler_nb(q[0], q[1], q[2], q[3])


@jit
def _integrate_loop(time_s, dtheta, dvel, gb, ab, q0, v0, llh0, out_llh, out_v, out_q, out_e):
    n = time_s.shape[0]
    nbg = gb.shape[0]
    nba = ab.shape[0]
    qx, qy, qz, qw = q0[0], q0[1], q0[2], q0[3]
    ve, vn, vu = v0[0], v0[1], v0[2]
    lat, lon, h = llh0[0], llh0[1], llh0[2]
    out_llh[0, 0] = lat
    out_llh[0, 1] = lon
    out_llh[0, 2] = h
    out_v[0, 0] = ve
    out_v[0, 1] = vn
    out_v[0, 2] = vu
    out_q[0, 0] = qx
    out_q[0, 1] = qy
    out_q[0, 2] = qz
    out_q[0, 3] = qw
    r, p, y = euler_nb(qx, qy, qz, qw)
    out_e[0, 0] = r
    out_e[0, 1] = p
    out_e[0, 2] = y
    # previous (bias-corrected) increments: the interval ending at time_s[0]
    if n > 1:
        dt0 = time_s[1] - time_s[0]
    else:
        dt0 = 0.0
    i = 0
    tpx = dtheta[0, 0] - gb[0, 0] * dt0
    tpy = dtheta[0, 1] - gb[0, 1] * dt0
    tpz = dtheta[0, 2] - gb[0, 2] * dt0
    apx = dvel[0, 0] - ab[0, 0] * dt0
    apy = dvel[0, 1] - ab[0, 1] * dt0
    apz = dvel[0, 2] - ab[0, 2] * dt0
    for k in range(1, n):
        dt = time_s[k] - time_s[k - 1]
        ig = k if nbg > 1 else 0
        ia = k if nba > 1 else 0
        tx = dtheta[k, 0] - gb[ig, 0] * dt
        ty = dtheta[k, 1] - gb[ig, 1] * dt
        tz = dtheta[k, 2] - gb[ig, 2] * dt
        ax = dvel[k, 0] - ab[ia, 0] * dt
        ay = dvel[k, 1] - ab[ia, 1] * dt
        az = dvel[k, 2] - ab[ia, 2] * dt
        qx, qy, qz, qw, ve, vn, vu, lat, lon, h = mech_core(
            (qx, qy, qz, qw), (ve, vn, vu), (lat, lon, h), (tx, ty, tz), (ax, ay, az),
            (tpx, tpy, tpz), (apx, apy, apz), dt)
        tpx, tpy, tpz, apx, apy, apz = tx, ty, tz, ax, ay, az
        out_llh[k, 0] = lat
        out_llh[k, 1] = lon
        out_llh[k, 2] = h
        out_v[k, 0] = ve
        out_v[k, 1] = vn
        out_v[k, 2] = vu
        out_q[k, 0] = qx
        out_q[k, 1] = qy
        out_q[k, 2] = qz
        out_q[k, 3] = qw
        r, p, y = euler_nb(qx, qy, qz, qw)
        out_e[k, 0] = r
        out_e[k, 1] = p
        out_e[k, 2] = y
        i += 1
    return i


def _bias_array(b, n, name):
    if b is None:
        return np.zeros((1, 3))
    b = np.ascontiguousarray(np.asarray(b, dtype=np.float64))
    if b.shape == (3,):
        return b.reshape(1, 3)
    if b.shape == (n, 3):
        return b
    raise ValueError(f"{name} must have shape (3,) or ({n}, 3), got {b.shape}")


def integrate(time_s, dtheta, dvel, init: NavState, gyro_bias=None, accel_bias=None) -> dict:
    """Integrate IMU increments from ``init`` (the state at ``time_s[0]``) over all samples.

    ``dtheta[k]``, ``dvel[k]`` (body FLU, rad and m/s) are the increments over
    (time_s[k-1], time_s[k]]; row 0 only serves as the "previous" sample of the first step's
    coning/sculling terms. Biases (rad/s, m/s^2; shape (3,) or (N, 3)) are subtracted as
    ``bias * dt``. Returns a dict of arrays: time_s, lat_rad, lon_rad, height_m, vel_n (N, 3),
    q_nb (N, 4), roll_rad, pitch_rad, heading_rad.
    """
    t = np.ascontiguousarray(np.asarray(time_s, dtype=np.float64))
    n = t.shape[0]
    th = np.ascontiguousarray(np.asarray(dtheta, dtype=np.float64))
    dv = np.ascontiguousarray(np.asarray(dvel, dtype=np.float64))
    if n == 0:
        raise ValueError("integrate: no samples")
    if th.shape != (n, 3) or dv.shape != (n, 3):
        raise ValueError(f"integrate: dtheta/dvel must have shape ({n}, 3), got {th.shape}, {dv.shape}")
    if n > 1 and not np.all(np.diff(t) > 0):
        raise ValueError("integrate: time_s must be strictly increasing")
    if abs(init.time_s - t[0]) > 1e-9 * max(1.0, abs(t[0])):
        raise ValueError(f"integrate: init.time_s={init.time_s} must equal time_s[0]={t[0]}")
    gb = _bias_array(gyro_bias, n, "gyro_bias")
    ab = _bias_array(accel_bias, n, "accel_bias")
    out_llh = np.empty((n, 3))
    out_v = np.empty((n, 3))
    out_q = np.empty((n, 4))
    out_e = np.empty((n, 3))
    _integrate_loop(t, th, dv, gb, ab, np.asarray(init.q_nb, np.float64), np.asarray(init.vel_n, np.float64),
                    init.llh, out_llh, out_v, out_q, out_e)
    return {
        "time_s": t,
        "lat_rad": out_llh[:, 0],
        "lon_rad": out_llh[:, 1],
        "height_m": out_llh[:, 2],
        "vel_n": out_v,
        "q_nb": out_q,
        "roll_rad": out_e[:, 0],
        "pitch_rad": out_e[:, 1],
        "heading_rad": out_e[:, 2],
    }


def state_at(result: dict, k: int) -> NavState:
    """The NavState of row ``k`` of an ``integrate`` result."""
    return NavState(float(result["time_s"][k]), float(result["lat_rad"][k]), float(result["lon_rad"][k]),
                    float(result["height_m"][k]), result["vel_n"][k], result["q_nb"][k])


# ----------------------------------------------------------------------------- unaided solution
def free_inertial_sigmas(time_s, arclength_m, lat_rad, *, gyro_arw=None, accel_vrw=None, gyro_bias=None,
                         accel_bias=None, tilt0=(0.1 * math.pi / 180, 0.1 * math.pi / 180),
                         heading0=1.0 * math.pi / 180, vel0=0.01, pos0=0.1) -> dict:
    """Approximate 1-sigma error envelope of a free (unaided) INS, for ``--no-aiding`` solutions.

    Not a filter covariance: the classical single-channel error responses of a strapdown INS
    (Titterton & Weston, *Strapdown Inertial Navigation Technology*, 2nd ed., ch. 12) combined in
    quadrature, per horizontal axis with Schuler frequency ws = sqrt(g/R):
    initial position pos0; initial velocity vel0 sin(ws t)/ws; initial tilt R tilt0 (1 - cos ws t);
    accelerometer bias b_a (1 - cos ws t)/ws^2; gyro bias R b_g (t - sin(ws t)/ws); VRW
    q_v sqrt(t^3/3); ARW g q_g sqrt(t^5/20); and across track the heading error times the distance
    travelled, heading0 s + b_g t s / 2. Vertical: (pos0 + b_a/(2 ws^2)) cosh(sqrt2 ws t) growth of
    the unstable height channel. Noise values in SI (rad/sqrt(s), m/s/sqrt(s), rad/s, m/s^2);
    defaults are those of estimator.config.NoiseModel when it is importable.
    """
    if None in (gyro_arw, accel_vrw, gyro_bias, accel_bias):
        try:
            from .config import NoiseModel

            nm = NoiseModel()
            d = {"gyro_arw": nm.gyro_arw_radps_rthz, "accel_vrw": nm.accel_vrw_mps2_rthz,
                 "gyro_bias": nm.gyro_bias_sigma_radps, "accel_bias": nm.accel_bias_sigma_mps2}
        except Exception:  # part B's config not installed: datasheet-typical MEMS values
            d = {"gyro_arw": 0.3 * math.pi / 180 / 60, "accel_vrw": 0.05 / 60,
                 "gyro_bias": 10 * math.pi / 180 / 3600, "accel_bias": 1e-3 * 9.80665}
        gyro_arw = d["gyro_arw"] if gyro_arw is None else gyro_arw
        accel_vrw = d["accel_vrw"] if accel_vrw is None else accel_vrw
        gyro_bias = d["gyro_bias"] if gyro_bias is None else gyro_bias
        accel_bias = d["accel_bias"] if accel_bias is None else accel_bias
    t = np.asarray(time_s, float) - float(time_s[0])
    s = np.asarray(arclength_m, float) - float(arclength_m[0])
    g = float(_geo.normal_gravity(float(np.mean(lat_rad)), 0.0))
    r = float(np.sqrt(np.prod(_geo.radii(float(np.mean(lat_rad))))))
    ws = math.sqrt(g / r)
    c, sn = np.cos(ws * t), np.sin(ws * t)
    tilt = float(np.hypot(*tilt0)) / math.sqrt(2.0)
    along = np.sqrt(pos0 ** 2 + (vel0 * sn / ws) ** 2 + (r * tilt * (1 - c)) ** 2
                    + (accel_bias * (1 - c) / ws ** 2) ** 2 + (r * gyro_bias * (t - sn / ws)) ** 2
                    + accel_vrw ** 2 * t ** 3 / 3 + (g * gyro_arw) ** 2 * t ** 5 / 20)
    across = np.sqrt(along ** 2 + (heading0 * s) ** 2 + (gyro_bias * t * s / 2) ** 2
                     + gyro_arw ** 2 * t * s ** 2 / 3)
    ch = np.cosh(math.sqrt(2.0) * ws * t)
    up = np.sqrt((pos0 * ch) ** 2 + (accel_bias * (ch - 1) / (2 * ws ** 2)) ** 2 + accel_vrw ** 2 * t ** 3 / 3)
    vel_h = np.sqrt(vel0 ** 2 + (g * tilt * sn / ws) ** 2 + (accel_bias * sn / ws) ** 2
                    + (g * gyro_bias * (1 - c) / ws) ** 2 + accel_vrw ** 2 * t)
    vel_u = np.sqrt(vel0 ** 2 + (accel_bias * t) ** 2 + accel_vrw ** 2 * t)
    att_h = np.sqrt(tilt ** 2 + (gyro_bias * sn / ws) ** 2 + gyro_arw ** 2 * t)
    att_z = np.sqrt(heading0 ** 2 + (gyro_bias * t) ** 2 + gyro_arw ** 2 * t)
    return {"along_m": along, "across_m": across, "up_m": up, "vel_h_mps": vel_h, "vel_u_mps": vel_u,
            "tilt_rad": att_h, "heading_rad": att_z}


def unaided_solution(time_s, dtheta, dvel, init: NavState, gyro_bias=None, accel_bias=None, *,
                     output_rate_hz: float | None = 100.0, sigma_kw: dict | None = None) -> dict:
    """Free-inertial navigation solution as a navcore 'solution' table dict (plus q_x..q_w).

    Integrates at the IMU rate, then keeps every k-th row so that the output rate is at most
    ``output_rate_hz`` (None: every IMU sample). Arclength is the trapezoidal integral of the
    speed at the IMU rate. Sigmas are the ``free_inertial_sigmas`` envelope, resolved along /
    across the direction of travel into east/north.
    """
    r = integrate(time_s, dtheta, dvel, init, gyro_bias, accel_bias)
    t = r["time_s"]
    v = r["vel_n"]
    sp = np.linalg.norm(v, axis=1)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (sp[1:] + sp[:-1]) * np.diff(t))])
    if output_rate_hz is not None and len(t) > 2:
        rate = 1.0 / float(np.median(np.diff(t)))
        dec = max(1, int(round(rate / float(output_rate_hz))))
    else:
        dec = 1
    idx = np.arange(0, len(t), dec)
    if idx[-1] != len(t) - 1:
        idx = np.r_[idx, len(t) - 1]
    sg = free_inertial_sigmas(t[idx], arc[idx], r["lat_rad"][idx], **(sigma_kw or {}))
    hd = r["heading_rad"][idx]
    se = np.sqrt((sg["along_m"] * np.sin(hd)) ** 2 + (sg["across_m"] * np.cos(hd)) ** 2)
    sn = np.sqrt((sg["along_m"] * np.cos(hd)) ** 2 + (sg["across_m"] * np.sin(hd)) ** 2)
    gb = np.zeros(3) if gyro_bias is None else np.broadcast_to(np.asarray(gyro_bias, float), (len(t), 3))[idx]
    ab = np.zeros(3) if accel_bias is None else np.broadcast_to(np.asarray(accel_bias, float), (len(t), 3))[idx]
    gb = np.broadcast_to(gb, (len(idx), 3))
    ab = np.broadcast_to(ab, (len(idx), 3))
    tab = {
        "time_s": t[idx], "arclength_m": arc[idx], "lat_rad": r["lat_rad"][idx], "lon_rad": r["lon_rad"][idx],
        "height_m": r["height_m"][idx], "vel_e_mps": v[idx, 0], "vel_n_mps": v[idx, 1], "vel_u_mps": v[idx, 2],
        "roll_rad": r["roll_rad"][idx], "pitch_rad": r["pitch_rad"][idx], "heading_rad": hd,
        "sigma_e_m": se, "sigma_n_m": sn, "sigma_u_m": sg["up_m"],
        "sigma_vel_e_mps": sg["vel_h_mps"], "sigma_vel_n_mps": sg["vel_h_mps"], "sigma_vel_u_mps": sg["vel_u_mps"],
        "sigma_roll_rad": sg["tilt_rad"], "sigma_pitch_rad": sg["tilt_rad"], "sigma_heading_rad": sg["heading_rad"],
    }
    for i, a in enumerate("xyz"):
        tab[f"gyro_bias_{a}_radps"] = gb[:, i]
        tab[f"accel_bias_{a}_mps2"] = ab[:, i]
    for i, a in enumerate("xyzw"):
        tab[f"q_{a}"] = r["q_nb"][idx, i]
    return {k: np.ascontiguousarray(val, dtype=np.float64) for k, val in tab.items()}
