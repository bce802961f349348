"""numba kernels for the ideal IMU (same algorithm as the numpy reference in sensors.imu._chunk).

Imported lazily by sensors.imu so that importing sensors stays light. ``cache=True`` keeps the
compiled code in __pycache__ between runs.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from navcore import geodesy as _geo
from navcore.nbgeo import quat_mul_nb

_A = _geo.A
_E2 = _geo.E2
_F = _geo.F
_W = _geo.OMEGA_IE
_GE = _geo.GAMMA_E
_GK = _geo.GAMMA_K
_MR = _geo.M_RATIO

_X, _WT = np.polynomial.legendre.leggauss(3)
TAU = 0.5 * (_X + 1.0)
WGT = 0.5 * _WT


@nb.njit(cache=True, fastmath=False)
def ideal_increments(t, lat, h, ve, vn, vu, ae, an, au, qx, qy, qz, qw, wx, wy, wz,
                     i0, i1, tau, wgt, dth, dv):
    """Increments over (t[k-1], t[k]] for k in [i0, i1) written to dth[k - i0], dv[k - i0]."""
    s1_prev = 0.0
    c1_prev = 1.0
    for k in range(i0, i1):
        j = k - 1
        dt = t[k] - t[j]
        # quaternion pair with sign continuity, and their derivatives 0.5 q (x) [w, 0]
        ax_, ay_, az_, aw_ = qx[j], qy[j], qz[j], qw[j]
        bx_, by_, bz_, bw_ = qx[k], qy[k], qz[k], qw[k]
        if ax_ * bx_ + ay_ * by_ + az_ * bz_ + aw_ * bw_ < 0.0:
            bx_, by_, bz_, bw_ = -bx_, -by_, -bz_, -bw_
        d0 = quat_mul_nb(ax_, ay_, az_, aw_, 0.5 * wx[j], 0.5 * wy[j], 0.5 * wz[j], 0.0)
        d1 = quat_mul_nb(bx_, by_, bz_, bw_, 0.5 * wx[k], 0.5 * wy[k], 0.5 * wz[k], 0.0)
        # latitude / height rates; sin/cos of the end-point latitudes (nodes use a Taylor step from
        # the nearer end point: |dlat| < 1e-6 rad over a sample, error < 1e-18)
        if k == i0:
            s0 = math.sin(lat[j])
            c0 = math.cos(lat[j])
        else:
            s0 = s1_prev
            c0 = c1_prev
        s1 = math.sin(lat[k])
        c1 = math.cos(lat[k])
        s1_prev = s1
        c1_prev = c1
        w0 = math.sqrt(1.0 - _E2 * s0 * s0)
        w1 = math.sqrt(1.0 - _E2 * s1 * s1)
        m0 = _A * (1.0 - _E2) / (w0 * w0 * w0)
        m1 = _A * (1.0 - _E2) / (w1 * w1 * w1)
        dlat0 = vn[j] / (m0 + h[j])
        dlat1 = vn[k] / (m1 + h[k])
        sx = 0.0
        sy = 0.0
        sz = 0.0
        fx = 0.0
        fy = 0.0
        fz = 0.0
        for g in range(tau.shape[0]):
            x = tau[g]
            x2 = x * x
            x3 = x2 * x
            h00 = 2 * x3 - 3 * x2 + 1
            h10 = x3 - 2 * x2 + x
            h01 = -2 * x3 + 3 * x2
            h11 = x3 - x2
            g00 = (6 * x2 - 6 * x) / dt
            g10 = 3 * x2 - 4 * x + 1
            g01 = (-6 * x2 + 6 * x) / dt
            g11 = 3 * x2 - 2 * x
            la = h00 * lat[j] + h10 * dt * dlat0 + h01 * lat[k] + h11 * dt * dlat1
            hh = h00 * h[j] + h10 * dt * vu[j] + h01 * h[k] + h11 * dt * vu[k]
            v_e = h00 * ve[j] + h10 * dt * ae[j] + h01 * ve[k] + h11 * dt * ae[k]
            v_n = h00 * vn[j] + h10 * dt * an[j] + h01 * vn[k] + h11 * dt * an[k]
            v_u = h00 * vu[j] + h10 * dt * au[j] + h01 * vu[k] + h11 * dt * au[k]
            a_e = g00 * ve[j] + g10 * ae[j] + g01 * ve[k] + g11 * ae[k]
            a_n = g00 * vn[j] + g10 * an[j] + g01 * vn[k] + g11 * an[k]
            a_u = g00 * vu[j] + g10 * au[j] + g01 * vu[k] + g11 * au[k]
            px = h00 * ax_ + h10 * dt * d0[0] + h01 * bx_ + h11 * dt * d1[0]
            py = h00 * ay_ + h10 * dt * d0[1] + h01 * by_ + h11 * dt * d1[1]
            pz = h00 * az_ + h10 * dt * d0[2] + h01 * bz_ + h11 * dt * d1[2]
            pw = h00 * aw_ + h10 * dt * d0[3] + h01 * bw_ + h11 * dt * d1[3]
            qdx = g00 * ax_ + g10 * d0[0] + g01 * bx_ + g11 * d1[0]
            qdy = g00 * ay_ + g10 * d0[1] + g01 * by_ + g11 * d1[1]
            qdz = g00 * az_ + g10 * d0[2] + g01 * bz_ + g11 * d1[2]
            qdw = g00 * aw_ + g10 * d0[3] + g01 * bw_ + g11 * d1[3]
            n2 = px * px + py * py + pz * pz + pw * pw
            o = quat_mul_nb(-px, -py, -pz, pw, qdx, qdy, qdz, qdw)
            onx = 2.0 * o[0] / n2
            ony = 2.0 * o[1] / n2
            onz = 2.0 * o[2] / n2
            # geodesy at the node
            if x < 0.5:
                dl = la - lat[j]
                sl = s0 + c0 * dl - 0.5 * s0 * dl * dl
                cl = c0 - s0 * dl - 0.5 * c0 * dl * dl
            else:
                dl = la - lat[k]
                sl = s1 + c1 * dl - 0.5 * s1 * dl * dl
                cl = c1 - s1 * dl - 0.5 * c1 * dl * dl
            s2 = sl * sl
            w = math.sqrt(1.0 - _E2 * s2)
            rn = _A / w
            rm = _A * (1.0 - _E2) / (w * w * w)
            g0 = _GE * (1.0 + _GK * s2) / w
            grav = g0 * (1.0 - 2.0 / _A * (1.0 + _F + _MR - 2.0 * _F * s2) * hh + 3.0 * hh * hh / (_A * _A))
            wie_n = _W * cl
            wie_u = _W * sl
            wen_e = -v_n / (rm + hh)
            wen_n = v_e / (rn + hh)
            wen_u = v_e * sl / cl / (rn + hh)
            # omega_in and the Coriolis / transport term
            win_e = wen_e
            win_n = wie_n + wen_n
            win_u = wie_u + wen_u
            ce = wen_e
            cn = 2.0 * wie_n + wen_n
            cu = 2.0 * wie_u + wen_u
            fe = a_e + (cn * v_u - cu * v_n)
            fn = a_n + (cu * v_e - ce * v_u)
            fu = a_u + (ce * v_n - cn * v_e) + grav
            # rotate n -> b with the DCM of the unit quaternion p/|p|
            inv = 1.0 / n2
            xx = px * px * inv
            yy = py * py * inv
            zz = pz * pz * inv
            xy = px * py * inv
            xz = px * pz * inv
            yz = py * pz * inv
            xw = px * pw * inv
            yw = py * pw * inv
            zw = pz * pw * inv
            c00 = 1 - 2 * (yy + zz)
            c01 = 2 * (xy - zw)
            c02 = 2 * (xz + yw)
            c10 = 2 * (xy + zw)
            c11 = 1 - 2 * (xx + zz)
            c12 = 2 * (yz - xw)
            c20 = 2 * (xz - yw)
            c21 = 2 * (yz + xw)
            c22 = 1 - 2 * (xx + yy)
            wg = wgt[g]
            sx += wg * (onx + c00 * win_e + c10 * win_n + c20 * win_u)
            sy += wg * (ony + c01 * win_e + c11 * win_n + c21 * win_u)
            sz += wg * (onz + c02 * win_e + c12 * win_n + c22 * win_u)
            fx += wg * (c00 * fe + c10 * fn + c20 * fu)
            fy += wg * (c01 * fe + c11 * fn + c21 * fu)
            fz += wg * (c02 * fe + c12 * fn + c22 * fu)
        r = k - i0
        dth[r, 0] = sx * dt
        dth[r, 1] = sy * dt
        dth[r, 2] = sz * dt
        dv[r, 0] = fx * dt
        dv[r, 1] = fy * dt
        dv[r, 2] = fz * dt


@nb.njit(cache=True, fastmath=False)
def apply_errors(t, rate, force, M, nl, G, b0, rng_, lsb, t0s, ds, slow, t0f, df, fast, white,
                 sos, zi, post, out):
    """Measured rates for one axis group (see sensors.imu_errors); updates the filter state ``zi``.

    rate, force, white, out: (n, 3); M, G: (3, 3); nl, b0: (3,); slow/fast: (m, 3) process values on
    uniform grids starting at t0s/t0f with steps ds/df; sos: (ns, 6) (ns = 0: no filter);
    zi: (ns, 2, 3); lsb <= 0: no quantization; post: (n, 3) added after the filter, before the range and
    quantization (the high band, sensors.imu_hf), or (0, 3) for none.
    """
    n = rate.shape[0]
    nsec = sos.shape[0]
    ms = slow.shape[0]
    mf = fast.shape[0]
    has_post = post.shape[0] > 0
    for k in range(n):
        r0 = rate[k, 0]
        r1 = rate[k, 1]
        r2 = rate[k, 2]
        f0 = force[k, 0]
        f1 = force[k, 1]
        f2 = force[k, 2]
        us = (t[k] - t0s) / ds
        i_s = min(max(int(us), 0), ms - 2)
        ws = us - i_s
        uf = (t[k] - t0f) / df
        i_f = min(max(int(uf), 0), mf - 2)
        wf = uf - i_f
        for a in range(3):
            ra = r0 if a == 0 else (r1 if a == 1 else r2)
            y = M[a, 0] * r0 + M[a, 1] * r1 + M[a, 2] * r2 + nl[a] * ra * abs(ra) / rng_
            y += G[a, 0] * f0 + G[a, 1] * f1 + G[a, 2] * f2 + b0[a]
            y += slow[i_s, a] + ws * (slow[i_s + 1, a] - slow[i_s, a])
            y += fast[i_f, a] + wf * (fast[i_f + 1, a] - fast[i_f, a])
            y += white[k, a]
            for s in range(nsec):
                # direct form II transposed biquad
                x = y
                y = sos[s, 0] * x + zi[s, 0, a]
                zi[s, 0, a] = sos[s, 1] * x - sos[s, 4] * y + zi[s, 1, a]
                zi[s, 1, a] = sos[s, 2] * x - sos[s, 5] * y
            if has_post:
                y += post[k, a]
            if y > rng_:
                y = rng_
            elif y < -rng_:
                y = -rng_
            if lsb > 0.0:
                y = np.round(y / lsb) * lsb
            out[k, a] = y


@nb.njit(cache=True, fastmath=False)
def hf_sample(x0, x1, x2, f0, f1, f2, G, M, j0, i0, i1, R, y, rng, sos, zi, out):
    """sensors.imu_hf's sampling of the high band for log rows i0..i1-1 in one pass (no (n, R, 3) copies).

    x0, x1, x2 (N,): the truth_hf column group (x, y, z) on its grid, plus G (3, 3) times f0, f1, f2 (the
    specific force columns: a gyro's g-sensitivity; G = 0 for the accelerometers); row i of the log
    covers grid samples j0 + (i - 1) R + 1 .. j0 + i R (row 0: sample j0, R times); y (n, 3): the
    interval-mean true rate; rng: the range (inf: no clipping); sos (S, 6) / zi (S, 2, 3): the sensor's
    Butterworth in scipy's second-order sections and its carried state (S = 0: an integrating sensor, the
    interval mean). Each instantaneous s = y + e (e = x + G f) is clipped at +-rng, e = clip(s) - y,
    filtered (direct form II transposed, scipy.signal.sosfilt's arithmetic) and the last sample of the
    interval taken, or averaged; then out = M @ that (scale factor, misalignment). Writes out (n, 3);
    returns the number of rows with any clipped sample."""
    n = i1 - i0
    sat = np.zeros(n, dtype=np.bool_)
    S = sos.shape[0]
    use_g = G[0, 0] != 0.0 or G[0, 1] != 0.0 or G[0, 2] != 0.0 or G[1, 0] != 0.0 or G[1, 1] != 0.0 \
        or G[1, 2] != 0.0 or G[2, 0] != 0.0 or G[2, 1] != 0.0 or G[2, 2] != 0.0
    for a in range(3):
        x = x0 if a == 0 else (x1 if a == 1 else x2)
        g0, g1, g2 = G[a, 0], G[a, 1], G[a, 2]
        if S > 0:
            b0, b1, b2, a1, a2 = sos[0, 0], sos[0, 1], sos[0, 2], sos[0, 4], sos[0, 5]
            z0, z1 = zi[0, 0, a], zi[0, 1, a]
        for r in range(n):
            i = i0 + r
            base = j0 + (i - 1) * R + 1 if i > 0 else j0
            step = 1 if i > 0 else 0
            yv = y[r, a]
            acc = 0.0
            for jj in range(R):
                j = base + step * jj
                e = x[j]
                if use_g:
                    e += g0 * f0[j] + g1 * f1[j] + g2 * f2[j]
                s = yv + e
                if s > rng:
                    e = rng - yv
                    sat[r] = True
                elif s < -rng:
                    e = -rng - yv
                    sat[r] = True
                if S == 0:
                    acc += e
                else:
                    o = b0 * e + z0
                    z0 = b1 * e - a1 * o + z1
                    z1 = b2 * e - a2 * o
                    for q in range(1, S):
                        v = o
                        o = sos[q, 0] * v + zi[q, 0, a]
                        zi[q, 0, a] = sos[q, 1] * v - sos[q, 4] * o + zi[q, 1, a]
                        zi[q, 1, a] = sos[q, 2] * v - sos[q, 5] * o
                    acc = o
            out[r, a] = acc / R if S == 0 else acc
        if S > 0:
            zi[0, 0, a] = z0
            zi[0, 1, a] = z1
    for r in range(n):
        u0, u1, u2 = out[r, 0], out[r, 1], out[r, 2]
        for a in range(3):
            out[r, a] = M[a, 0] * u0 + M[a, 1] * u1 + M[a, 2] * u2
    return int(sat.sum())
