"""The one compiled (numba) copy of the geodesy and rotation helpers used inside kernels.

Same formulas and constants as the numpy versions in ``navcore.geodesy`` and
``navcore.rotations`` (tested against them in tests/test_navcore.py); scalar in, scalar out so
that numba keeps everything in registers. Conventions as everywhere (docs/conventions.md): ENU
navigation frame, body x forward / y left / z up, ``C_nb`` with ``v_n = C_nb @ v_b``,
quaternions scalar-last ``(x, y, z, w)``, Hamilton product.

Imported only by compiled code (estimator, sensors); importing ``navcore`` itself does not
import numba.
"""
from __future__ import annotations

import math

import numba

from . import geodesy as _geo
from navcore.jit import jit

# plain floats so numba freezes them into the machine code
A = float(_geo.A)
F = float(_geo.F)
E2 = float(_geo.E2)
OMEGA_IE = float(_geo.OMEGA_IE)
GAMMA_E = float(_geo.GAMMA_E)
GAMMA_K = float(_geo.GAMMA_K)
M_RATIO = float(_geo.M_RATIO)

__all__ = ["radii_nb", "normal_gravity_nb", "earth_rate_nb", "quat_mul_nb", "quat_from_rotvec_nb",
           "quat_rotvec_left_nb", "dcm_nb", "dcm_into_nb", "rotvec_dcm_into_nb", "euler_nb"]


@jit
def radii_nb(lat):
    """Meridian (M) and prime-vertical (N) radii [m] (navcore.geodesy.radii)."""
    s = math.sin(lat)
    w2 = 1.0 - E2 * s * s
    w = math.sqrt(w2)
    return A * (1.0 - E2) / (w2 * w), A / w


@jit
def normal_gravity_nb(lat, h):
    """WGS84 normal gravity magnitude [m/s^2] (navcore.geodesy.normal_gravity)."""
    s2 = math.sin(lat) ** 2
    g0 = GAMMA_E * (1.0 + GAMMA_K * s2) / math.sqrt(1.0 - E2 * s2)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) * h + 3.0 * h * h / (A * A))


@jit
def earth_rate_nb(lat):
    """(north, up) components of omega_ie in ENU (east is zero) (navcore.geodesy.earth_rate_n)."""
    return OMEGA_IE * math.cos(lat), OMEGA_IE * math.sin(lat)


@jit
def quat_mul_nb(px, py, pz, pw, qx, qy, qz, qw):
    """Hamilton product p * q, scalar-last (navcore.rotations.quat_multiply)."""
    return (pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz)


@jit
def quat_from_rotvec_nb(x, y, z):
    """Exact rotation-vector quaternion (navcore.rotations.quat_from_rotvec), series near zero."""
    th2 = x * x + y * y + z * z
    if th2 < 1e-12:
        # sin(t/2)/t = 1/2 - t^2/48 + t^4/3840 ; cos(t/2) = 1 - t^2/8 + t^4/384
        k = 0.5 - th2 / 48.0 + th2 * th2 / 3840.0
        w = 1.0 - th2 / 8.0 + th2 * th2 / 384.0
    else:
        th = math.sqrt(th2)
        k = math.sin(0.5 * th) / th
        w = math.cos(0.5 * th)
    return x * k, y * k, z * k, w


@jit
def quat_rotvec_left_nb(q, px, py, pz):
    """q <- q(p) * q in place (a rotation p on the navigation side), normalised with w >= 0."""
    ax, ay, az, aw = quat_from_rotvec_nb(px, py, pz)
    rx, ry, rz, rw = quat_mul_nb(ax, ay, az, aw, q[0], q[1], q[2], q[3])
    s = 1.0 / math.sqrt(rx * rx + ry * ry + rz * rz + rw * rw)
    if rw < 0:
        s = -s
    q[0] = rx * s
    q[1] = ry * s
    q[2] = rz * s
    q[3] = rw * s


@jit
def dcm_nb(qx, qy, qz, qw):
    """C_nb of q_nb as nine scalars, row-major (navcore.rotations.dcm_from_quat, unit q)."""
    return (1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qz * qw), 2.0 * (qx * qz + qy * qw),
            2.0 * (qx * qy + qz * qw), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qx * qw),
            2.0 * (qx * qz - qy * qw), 2.0 * (qy * qz + qx * qw), 1.0 - 2.0 * (qx * qx + qy * qy))


@jit
def dcm_into_nb(q, C):
    """C[:, :] = C_nb of q (array form of ``dcm_nb``)."""
    c = dcm_nb(q[0], q[1], q[2], q[3])
    C[0, 0], C[0, 1], C[0, 2] = c[0], c[1], c[2]
    C[1, 0], C[1, 1], C[1, 2] = c[3], c[4], c[5]
    C[2, 0], C[2, 1], C[2, 2] = c[6], c[7], c[8]


@jit
def rotvec_dcm_into_nb(px, py, pz, R):
    """R[:, :] = exp([p x]) (Rodrigues), series exact to double precision below 0.01 rad."""
    th2 = px * px + py * py + pz * pz
    if th2 < 1e-4:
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


@jit
def euler_nb(qx, qy, qz, qw):
    """(roll, pitch, heading) of q_nb, heading in [0, 2 pi) (navcore.rotations.euler_from_dcm)."""
    c00, c01, c02, c10, c11, c12, c20, c21, c22 = dcm_nb(qx, qy, qz, qw)
    roll = math.atan2(c21, c22)
    pitch = math.atan2(c20, math.sqrt(c21 * c21 + c22 * c22))
    heading = math.atan2(c00, c10)
    two_pi = 2.0 * math.pi
    if heading < 0.0:
        heading += two_pi
    if heading >= two_pi:
        heading -= two_pi
    return roll, pitch, heading
