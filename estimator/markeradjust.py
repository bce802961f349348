"""Closure adjustment of a navigation solution to surveyed fixes (launcher, receiver, above-ground
markers): the pipeline surveyor's "fit the run to the reference points", done as a small weighted
least-squares problem per stretch between consecutive fixes.

Why it exists: with ``EstimatorConfig.heading_consider`` the filter never lets the odometer, NHC
or pendulums move the heading (they cannot observe it, and through unmodelled accelerometer errors
they corrupt it), so the heading is the gyro's. Between two surveyed points the track is then the
right shape up to a heading error that starts at some value and drifts with the z-gyro bias, and
an along-track (odometer) scale error. For the stretch from fix a (time t_a) to fix b this module
models

    delta(t) = delta_0 + beta (t - t_a) + gamma Theta(t)   CCW rotation (about up) of the estimated track [rad]
    s                                                       scale error of the estimated increments

(Theta(t): the heading turned since t_a, from the solution's unwrapped heading; gamma: the z-gyro
scale factor + misalignment, prior N(0, gyro_scale_sigma^2) from the datasheet's scale_factor_ppm
1e-6 + misalignment_mrad 1e-3, ``NoiseModel.gyro_scale_misalignment``, the same constant whose
turn term ``estimator.headingvar`` puts into ``track_var``; one gamma per stretch, each from that
prior)

and solves for x = (delta_0, beta, gamma, s) from the horizontal misclosure
``e = (m_a + sum dr_i) - m_b`` (the estimated increments dr_i laid out from the surveyed m_a):
``sum_i [delta(t_i) z x dr_i + s dr_i] = e``, with Gaussian priors on x (the filter's heading
sigma at t_a, the z-gyro bias sigma and random walks, gamma Theta Theta^T sigma^2, the odometer scale
sigma) and the survey sigmas, iterated to
the exact rotation. Corrected increments are ``(1 - s) R(-delta(t_i)) dr_i``; heading, velocity and
the attitude quaternion are rotated by the same angle; height misclosure is spread linearly in
distance. The part before the first fix is translated onto it; after the last fix the last
stretch's correction continues (rotation held at its end value). Horizontal standard deviations:
the posterior of the same Gaussian model (the corrected track laid out from the previous fix, given
the misclosure, less the part of that fix's survey error the fit cancels downstream) plus that
fix's survey sigma, on top of what the filter/smoother's sigma holds
besides its heading and odometer-scale part (``track_var``); the others are the filter/smoother's.

Pure numpy; frames as in docs/conventions.md (ENU, heading clockwise from north, scalar-last
quaternions of C_nb).
"""
from __future__ import annotations

import math

import numpy as np

from navcore import geodesy as geo
from navcore import rotations as rot

__all__ = ["adjust_to_fixes"]

CHI2_2DOF_99 = 9.21     # 99 % point of the chi-square distribution with 2 degrees of freedom


def _apply_rotation(dr, ang, scale):
    """(1 - scale) R(-ang) dr for (n, 2) increments and (n,) angles."""
    c, s = np.cos(ang), -np.sin(ang)
    x = c * dr[:, 0] - s * dr[:, 1]
    y = s * dr[:, 0] + c * dr[:, 1]
    return (1.0 - scale) * np.stack([x, y], axis=1)


def _heading_cov(ta, tb, s0, sb, q, arw):
    """Covariance K(t, t') of the heading error delta(t) = delta_0 + b (t - t_a) + integrated bias
    random walk + angle random walk, for tau = t - t_a >= 0 (vectors ta, tb of tau)."""
    a, b = np.minimum(ta[:, None], tb[None, :]), np.maximum(ta[:, None], tb[None, :])
    return (s0 * s0 + sb * sb * ta[:, None] * tb[None, :]
            + q * q * (a * a * b / 2.0 - a ** 3 / 6.0) + arw * arw * a)


def _solve(A, b):
    """A^-1 b for the 2x2 misclosure covariance; least squares when it is singular (a stretch whose
    increments vanish or are collinear)."""
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, b, rcond=None)[0]


def _fit_stretch(dr, tm, ta, target, sig_e, prior, mu0=0.0, n_max=800, turned=None, sig_a=0.0):
    """Posterior mean of the heading-error path delta(t) and the scale error s given the stretch's
    misclosure (Gaussian conditioning; increments grouped into <= n_max blocks). The prior of
    delta has mean ``mu0`` (the previous stretch's end value) and covariance ``_heading_cov`` plus,
    with ``turned`` (heading turned since t_a at each increment [rad]) and a gyro scale-factor sigma
    sg (prior[5]), the scale-factor term gamma Theta(t), gamma ~ N(0, sg^2): sg^2 Theta Theta^T.
    ``sig_a``: fix a's survey sigma (part of ``sig_e``), for the laid-out variance.

    Returns (delta at tm (len(dr),), s, posterior variance of delta at the stretch's end)."""
    s0, sb, q, arw, ss = prior[:5]
    sg = prior[5] if len(prior) > 5 else 0.0
    n = len(dr)
    k = max(1, int(np.ceil(n / n_max)))
    nb = (n + k - 1) // k
    pad = nb * k - n
    drp = np.vstack([dr, np.zeros((pad, 2))]).reshape(nb, k, 2).sum(axis=1)     # block increments
    tmp = np.concatenate([tm, np.full(pad, tm[-1])]).reshape(nb, k).mean(axis=1) - ta
    delta_b = np.full(nb, float(mu0))
    s = 0.0
    K = _heading_cov(tmp, tmp, s0, sb, q, arw)
    if turned is not None and sg > 0.0:
        thb = np.concatenate([turned, np.full(pad, turned[-1])]).reshape(nb, k).mean(axis=1)
        K = K + sg * sg * np.outer(thb, thb)
    if not (np.all(np.isfinite(drp)) and np.all(np.isfinite(target)) and np.all(np.isfinite(K))):
        # a diverged solution (non-finite track): nothing to adjust; the health report says why
        return (np.full(len(tm), float(mu0)), 0.0, float(K[-1, -1]) if np.isfinite(K[-1, -1]) else 0.0, tmp,
                np.full((nb, 3), np.inf))
    for _ in range(4):
        # iterated (Gauss-Newton) MAP with the prior z = (delta, s) ~ N((mu0, 0), diag(K, ss^2)):
        # z+ = mu + P J^T (J P J^T + R)^-1 (J (z - mu) - mis(z)),  J = d mis / d z at the current z
        cur = _apply_rotation(drp, delta_b, s)
        mis = cur.sum(axis=0) - target
        A = np.stack([cur[:, 1], -cur[:, 0]], axis=1)          # d cur_i / d delta_i = -(z x cur_i)
        c = -cur.sum(axis=0) / max(1.0 - s, 1e-9)             # d mis / d s
        KA = K @ A
        Ce = A.T @ KA + ss * ss * np.outer(c, c) + np.eye(2) * sig_e ** 2
        w = _solve(Ce, A.T @ (delta_b - mu0) + c * s - mis)
        delta_b = mu0 + KA @ w
        s = ss * ss * float(c @ w)
    var_end = float(K[-1, -1] - KA[-1] @ _solve(Ce, KA[-1]))
    pos_var = _laid_out_variance(A, c, K, KA, ss, Ce, cur, s, sig_a * sig_a)
    # a posteriori variance factor (least-squares adjustment practice): the fit's normalised
    # misclosure w^T Ce w (= prior deviation + residual misclosure, chi-square with 2 dof when the
    # model holds); beyond its 99 % point (9.21) the model does not describe this stretch (a heading
    # error too large for the small-angle prior, a slip the constant scale cannot absorb) and the
    # posterior variances are scaled by it / 2 instead of claiming the model's precision
    nis = float(w @ Ce @ w)
    if np.isfinite(nis) and nis > CHI2_2DOF_99:
        pos_var = pos_var * (nis / 2.0)
        var_end *= nis / 2.0
    # delta at each original increment: interpolate the block values
    return np.interp(tm - ta, tmp, delta_b), s, max(var_end, 0.0), tmp, pos_var


def _laid_out_variance(A, c, K, KA, ss, Ce, cur, s, ra=0.0):
    """Covariance (nb, 3: EE, NN, EN) of the corrected track laid out from fix a, at the end of each
    block, less fix a's own survey variance ``ra`` (the caller adds it): the track there is L_b z
    with L_b = [A_0 .. A_b, 0 .., c_b] (d position / d delta_i, d position / d s), z ~ N(., P_z =
    diag(K, ss^2)) conditioned on the misclosure (gain G = P_z J^T Ce^-1, J = [A^T, c]):
    L_b P_z L_b^T - (L_b P_z J^T) Ce^-1 (L_b P_z J^T)^T. The track is pinned at the surveyed fix a,
    whose error e_a also enters the misclosure, so the fit's response to it cancels part of it
    downstream: the error at b is (I - L_b G) e_a + L_b G e_b + L_b (I - G J) z, whose covariance
    is ra I + the above - ra (L_b G + (L_b G)^T)."""
    cb = -np.cumsum(cur, axis=0) / max(1.0 - s, 1e-9)          # d (position at block b) / d s
    prior = np.empty((A.shape[0], 2, 2))
    for p_ in range(2):
        for q_ in range(p_, 2):
            M = A[:, p_, None] * K * A[None, :, q_]
            C = np.cumsum(np.cumsum(M, axis=0), axis=1)
            prior[:, p_, q_] = np.diagonal(C) + ss * ss * cb[:, p_] * cb[:, q_]
            prior[:, q_, p_] = prior[:, p_, q_]
    # L_b P_z J^T: (nb, 2, 2)
    LPJ = np.cumsum(A[:, :, None] * KA[:, None, :], axis=0) + ss * ss * cb[:, :, None] * c[None, None, :]
    CiL = _solve(Ce, LPJ.reshape(-1, 2).T).T.reshape(LPJ.shape)   # Ce^-1 applied to each row of LPJ
    post = prior - np.einsum("bpr,bqr->bpq", LPJ, CiL) - ra * (CiL + np.swapaxes(CiL, 1, 2))
    return np.stack([np.maximum(post[:, 0, 0], 0.0), np.maximum(post[:, 1, 1], 0.0), post[:, 0, 1]], axis=1)


def adjust_to_fixes(table: dict, fixes: dict, *, gyro_bias_sigma_radps: float, gyro_bias_rw_radps_rts: float,
                    gyro_arw_radps_rthz: float, odo_scale_sigma: float, track_var=None,
                    gyro_scale_sigma: float = 0.0) -> dict:
    """Return a copy of the navcore ``solution`` ``table`` adjusted to ``fixes``.

    ``fixes``: time_s, lat_rad, lon_rad, height_m, sigma_h_m, sigma_v_m (the log's markers table);
    fixes outside the solution's time span are ignored. With fewer than one usable fix the table is
    returned unchanged. ``track_var``: (n, 2) E / N variances [m^2] in the table's sigmas that the
    heading and odometer-scale errors contribute (estimator.headingvar), which the adjustment
    replaces with its own posterior; the adjusted sigma_e_m / sigma_n_m are the table's remaining
    variance + the posterior variance of the corrected track laid out from the previous fix + that
    fix's survey variance.
    """
    t = np.asarray(table["time_s"], float)
    tf = np.asarray(fixes.get("time_s", []), float)
    ok = (tf >= t[0]) & (tf <= t[-1])
    if not ok.any():
        return dict(table)
    order = np.argsort(tf[ok])
    tf = tf[ok][order]
    flat, flon, fh = (np.asarray(fixes[k], float)[ok][order] for k in ("lat_rad", "lon_rad", "height_m"))
    fsh = np.asarray(fixes["sigma_h_m"], float)[ok][order]
    lat0, lon0, h0 = float(table["lat_rad"][0]), float(table["lon_rad"][0]), float(table["height_m"][0])
    p = np.asarray(geo.geodetic_to_enu(np.asarray(table["lat_rad"], float), np.asarray(table["lon_rad"], float),
                                       np.asarray(table["height_m"], float), lat0, lon0, h0)).reshape(-1, 3)
    m = np.asarray(geo.geodetic_to_enu(flat, flon, fh, lat0, lon0, h0)).reshape(-1, 3)
    n = len(t)
    idx = np.clip(np.searchsorted(t, tf), 0, n - 1)     # first solution epoch at/after each fix
    # estimated position at the fix times (interpolated)
    pf = np.stack([np.interp(tf, t, p[:, c]) for c in range(3)], axis=1)

    ang = np.zeros(n)       # rotation removed at each epoch (CCW, rad)
    out_p = p.copy()
    dr = np.diff(p[:, :2], axis=0)                       # increment i: epoch i -> i + 1
    tm = 0.5 * (t[1:] + t[:-1])
    sig_head = np.asarray(table.get("sigma_heading_rad", np.full(n, np.radians(5.0))), float)
    dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    # heading turned (unwrapped, clockwise from north) at the epochs and the increments' midpoints:
    # the gyro scale-factor term's regressor (its sign is immaterial: gamma's prior is symmetric)
    psi = np.unwrap(np.asarray(table["heading_rad"], float))
    psi_m = 0.5 * (psi[1:] + psi[:-1])

    # horizontal variances: what the table keeps (its heading/scale part removed) + the adjustment's
    has_sigma = "sigma_e_m" in table and "sigma_n_m" in table
    base = (np.stack([np.asarray(table["sigma_e_m"], float) ** 2, np.asarray(table["sigma_n_m"], float) ** 2], axis=1)
            if has_sigma else np.zeros((n, 2)))
    if track_var is not None:
        base = np.maximum(base - np.asarray(track_var, float)[:, :2], 0.0)
    adj = np.zeros((n, 2))
    # before the first fix: translate onto it
    out_p[:idx[0] + 1] = p[:idx[0] + 1] + (m[0] - pf[0])
    adj[:idx[0] + 1] = fsh[0] ** 2
    last_a, last_s = 0.0, 0.0
    first_x0 = None
    var_prev = 0.0
    for j in range(len(tf) - 1):
        ka, kb = idx[j], idx[j + 1]
        if kb <= ka:
            continue
        seg = slice(ka, kb)                               # increments ka .. kb-1 end at epoch kb
        pa = m[j] + (p[ka] - pf[j])                       # epoch ka laid out from the surveyed fix j
        target = m[j + 1, :2] - pa[:2] + (p[kb, :2] - pf[j + 1, :2])
        sig_e = max(float(np.hypot(fsh[j], fsh[j + 1])), 1e-3)
        # heading offset at the stretch's start: the previous stretch's end value and its posterior
        # sigma (the first stretch: the filter's heading sigma)
        s0 = max(float(sig_head[ka]), 1e-4) if first_x0 is None else max(math.sqrt(var_prev), 1e-5)
        prior = (s0, gyro_bias_sigma_radps, gyro_bias_rw_radps_rts, gyro_arw_radps_rthz, max(odo_scale_sigma, 1e-6),
                 gyro_scale_sigma)
        th_a = np.interp(tf[j], t, psi)
        a_i, sc, var_prev, tblk, pvar = _fit_stretch(dr[seg], tm[seg], tf[j], target, sig_e, prior,
                                                     mu0=0.0 if first_x0 is None else last_a,
                                                     turned=psi_m[seg] - th_a, sig_a=float(fsh[j]))
        te = t[ka:kb + 1] - tf[j]
        for c_ in range(2):
            adj[ka:kb + 1, c_] = fsh[j] ** 2 + np.interp(te, tblk, pvar[:, c_], left=0.0)
        out_p[ka, :2] = pa[:2]
        out_p[ka + 1:kb + 1, :2] = pa[:2] + np.cumsum(_apply_rotation(dr[seg], a_i, sc), axis=0)
        ang[ka:kb] = a_i
        # height: spread the misclosure linearly in distance
        dh_a, dh_b = m[j, 2] - pf[j, 2], m[j + 1, 2] - pf[j + 1, 2]
        fr = (dist[ka:kb + 1] - dist[ka]) / max(dist[kb] - dist[ka], 1e-9)
        out_p[ka:kb + 1, 2] = p[ka:kb + 1, 2] + dh_a + fr * (dh_b - dh_a)
        if first_x0 is None:
            first_x0 = float(a_i[0])
        last_a, last_s = float(a_i[-1]), sc
    # after the last fix: start from it and continue the last stretch's correction (rotation held
    # at its end value)
    kl = idx[-1]
    pl = m[-1] + (p[kl] - pf[-1])
    out_p[kl] = pl
    d_after = dist[kl:] - dist[kl]
    adj[kl:] = (fsh[-1] ** 2 + var_prev * d_after ** 2 + (odo_scale_sigma * d_after) ** 2)[:, None]
    if kl < n - 1:
        cor = _apply_rotation(dr[kl:], np.full(n - 1 - kl, last_a), last_s)
        out_p[kl + 1:, :2] = pl[:2] + np.cumsum(cor, axis=0)
        out_p[kl + 1:, 2] = p[kl + 1:, 2] + (pl[2] - p[kl, 2])
    ang[kl:] = last_a
    ang[:idx[0]] = 0.0 if first_x0 is None else first_x0

    lat, lon, h = geo.enu_offset_to_geodetic(lat0, lon0, h0, out_p)
    res = dict(table)
    res["lat_rad"], res["lon_rad"], res["height_m"] = (np.ascontiguousarray(a, dtype=np.float64) for a in (lat, lon, h))
    if has_sigma:
        res["sigma_e_m"] = np.ascontiguousarray(np.sqrt(base[:, 0] + adj[:, 0]))
        res["sigma_n_m"] = np.ascontiguousarray(np.sqrt(base[:, 1] + adj[:, 1]))
    # heading clockwise from north: an estimated track rotated CCW by ang reads ang too little
    res["heading_rad"] = np.mod(np.asarray(table["heading_rad"], float) + ang, 2 * np.pi)
    c, s = np.cos(ang), -np.sin(ang)
    ve, vn = np.asarray(table["vel_e_mps"], float), np.asarray(table["vel_n_mps"], float)
    res["vel_e_mps"] = c * ve - s * vn
    res["vel_n_mps"] = s * ve + c * vn
    if "q_w" in table:
        q = np.stack([table[f"q_{a}"] for a in "xyzw"], axis=1)
        qz = np.stack([np.zeros(n), np.zeros(n), np.sin(-ang / 2), np.cos(-ang / 2)], axis=1)   # R_up(-ang)
        qn = rot.quat_multiply(qz, q)
        for i, a in enumerate("xyzw"):
            res[f"q_{a}"] = np.ascontiguousarray(qn[:, i])
    return res
