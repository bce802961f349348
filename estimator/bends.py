"""Bend detection and the curvature profile along the estimated line.

The pig's body x axis is the pipe tangent, so the unit tangent along the line is
``t = [cos(pitch) sin(heading), cos(pitch) cos(heading), sin(pitch)]`` (ENU) from the solution's
attitude. It is resampled on a uniform arclength grid (static periods collapse to one station),
smoothed with a moving window of ``smooth_m`` and differentiated: ``kappa(s) = |dt/ds|``, with
its components along the roll-free pipe frame (left = horizontal normal ``z x t``, up = ``t x l``).

A bend is a run where kappa exceeds ``1 / max_radius_m``. Because a circular arc convolved with
the smoothing box gives a trapezoidal curvature profile whose half-height points are the arc's
ends, the bend's start and end are where kappa crosses half of the run's peak; its angle is the
angle between the tangents just outside the run, its radius length / angle, and its plane roll
``atan2(dt . u0, dt . l0)`` (0 left, pi/2 up, pi right, -pi/2 down; as in the pipeline spec) with
``dt = t_after - t_before`` and the frame (l0, u0) at the start.
"""
from __future__ import annotations

import math

import numpy as np

from navcore import geodesy as geo

__all__ = ["curvature_profile", "detect_bends", "tangent_from_attitude", "DIRECTIONS"]

MAX_STATIONS = 500_000
_trapz = getattr(np, "trapezoid", None) or np.trapz  # numpy >= 2 / 1.26

DIRECTIONS = {"left": 0.0, "up": 0.5 * math.pi, "right": math.pi, "down": -0.5 * math.pi}


def tangent_from_attitude(heading, pitch):
    heading = np.asarray(heading, float)
    pitch = np.asarray(pitch, float)
    cp = np.cos(pitch)
    return np.stack([cp * np.sin(heading), cp * np.cos(heading), np.sin(pitch)], axis=-1)


def _frame(t):
    """Roll-free pipe frame (left, up) for unit tangents t (..., 3)."""
    z = np.zeros_like(t)
    z[..., 2] = 1.0
    left = np.cross(z, t)
    nl = np.linalg.norm(left, axis=-1, keepdims=True)
    # vertical tangent: any horizontal left axis (east's left = north) keeps the frame defined
    fallback = np.zeros_like(t)
    fallback[..., 1] = 1.0
    left = np.where(nl > 1e-9, left / np.maximum(nl, 1e-300), fallback)
    up = np.cross(t, left)
    return left, up


def _enu_positions(table):
    lat, lon, h = (np.asarray(table[c], float) for c in ("lat_rad", "lon_rad", "height_m"))
    return np.asarray(geo.geodetic_to_enu(lat, lon, h, lat[0], lon[0], h[0]))


def _moving_average(x, n):
    if n <= 1:
        return x
    k = np.ones(n) / n
    pad = n // 2
    xp = np.concatenate([np.repeat(x[:1], pad, axis=0), x, np.repeat(x[-1:], n - 1 - pad, axis=0)], axis=0)
    out = np.empty_like(x)
    for j in range(x.shape[1]):
        out[:, j] = np.convolve(xp[:, j], k, mode="valid")
    return out


def curvature_profile(solution_table, ds_m: float = 0.05, smooth_m: float = 0.2) -> dict:
    """Curvature along the line on a uniform arclength grid.

    Returns dict: s_m, curvature_1pm (|dt/ds|), kappa_left_1pm, kappa_up_1pm (signed components in
    the roll-free pipe frame: left turn > 0, upward bend > 0), tangent (N, 3), e_m/n_m/u_m (ENU
    from the first solution point), time_s (at each station).
    """
    s = np.asarray(solution_table["arclength_m"], float)
    if len(s) < 2 or not np.all(np.isfinite(s)):
        raise ValueError("curvature_profile: need >= 2 finite arclengths")
    t_all = tangent_from_attitude(solution_table["heading_rad"], solution_table["pitch_rad"])
    pos = _enu_positions(solution_table)
    # keep samples where the arclength advances (static periods collapse to one station)
    sm = np.maximum.accumulate(s)
    keep = np.r_[True, np.diff(sm) > 1e-9]
    s_k, t_k, p_k = sm[keep], t_all[keep], pos[keep]
    time_k = np.asarray(solution_table["time_s"], float)[keep]
    # keep the grid below MAX_STATIONS (a 25 km line at the default 0.05 m): coarser for long lines
    ds_m = max(ds_m, (s_k[-1] - s_k[0]) / MAX_STATIONS)
    smooth_m = max(smooth_m, 4 * ds_m)
    if s_k[-1] - s_k[0] < 2 * ds_m:
        grid = s_k[[0, -1]] if len(s_k) > 1 else np.array([s_k[0], s_k[0] + ds_m])
    else:
        grid = np.arange(s_k[0], s_k[-1] + 1e-12, ds_m)
    tg = np.stack([np.interp(grid, s_k, t_k[:, j]) for j in range(3)], axis=1)
    pg = np.stack([np.interp(grid, s_k, p_k[:, j]) for j in range(3)], axis=1)
    tg /= np.linalg.norm(tg, axis=1, keepdims=True)
    n_win = 2 * int(round(0.5 * smooth_m / ds_m)) + 1  # odd: a centred window (no half-step shift)
    tsm = _moving_average(tg, n_win)
    tsm /= np.linalg.norm(tsm, axis=1, keepdims=True)
    if len(grid) >= 3:
        dt = np.gradient(tsm, grid, axis=0)
    else:
        dt = np.zeros_like(tsm)
    left, up = _frame(tsm)
    return {
        "s_m": grid,
        "curvature_1pm": np.linalg.norm(dt, axis=1),
        "kappa_left_1pm": np.sum(dt * left, axis=1),
        "kappa_up_1pm": np.sum(dt * up, axis=1),
        "tangent": tsm,
        "tangent_raw": tg,
        "e_m": pg[:, 0], "n_m": pg[:, 1], "u_m": pg[:, 2],
        "time_s": np.interp(grid, s_k, time_k),
        "smooth_m": float(n_win * (grid[1] - grid[0]) if len(grid) > 1 else smooth_m),
    }


def _direction_name(roll, roll_tol=math.radians(15.0)):
    """left/up/right/down for a plane within ``roll_tol`` of a cardinal one, else 'roll'."""
    r = math.remainder(roll, 2 * math.pi)
    if min(abs(math.remainder(r - c, 2 * math.pi)) for c in DIRECTIONS.values()) > roll_tol:
        return "roll"
    if -math.pi / 4 <= r < math.pi / 4:
        return "left"
    if math.pi / 4 <= r < 3 * math.pi / 4:
        return "up"
    if -3 * math.pi / 4 <= r < -math.pi / 4:
        return "down"
    return "right"


def _split_by_plane(phi, kap, lo, hi, max_dev):
    """Split samples lo..hi (inclusive) where the bend plane angle leaves its running circular mean."""
    cuts = [lo]
    cs = math.cos(phi[lo]) * kap[lo]
    sn = math.sin(phi[lo]) * kap[lo]
    for i in range(lo + 1, hi + 1):
        mean = math.atan2(sn, cs)
        if abs(math.remainder(phi[i] - mean, 2 * math.pi)) > max_dev:
            cuts.append(i)
            cs = sn = 0.0
        cs += math.cos(phi[i]) * kap[i]
        sn += math.sin(phi[i]) * kap[i]
    return cuts


def _curvature_runs(k, step, max_radius_m, merge_m):
    """[i0, i1] index runs where the curvature exceeds 1 / max_radius_m, gaps <= merge_m joined."""
    above = k > 1.0 / max_radius_m
    edge = np.diff(np.r_[0, above.astype(np.int8), 0])
    runs = [[int(a0), int(b0) - 1] for a0, b0 in zip(np.flatnonzero(edge == 1), np.flatnonzero(edge == -1))]
    merged = []
    gap = max(1, int(round(merge_m / step)))
    for r in runs:
        if merged and r[0] - merged[-1][1] <= gap:
            merged[-1][1] = r[1]
        else:
            merged.append(r)
    return merged


def _plane_vectors(cuts, i1, pad, kl, ku):
    """Sub-run ends and each sub-run's mean curvature vector (left, up), away from its junctions."""
    ends = cuts[1:] + [i1 + 1]
    out = []
    for j, c0 in enumerate(cuts):
        c1 = ends[j]
        lo_c, hi_c = c0 + pad, c1 - pad
        if hi_c <= lo_c:
            lo_c, hi_c = c0, c1
        out.append(np.array([np.mean(kl[lo_c:hi_c]), np.mean(ku[lo_c:hi_c])]))
    return ends, out


def _plane_cuts(prof, phi, i0, i1, pad, max_dev):
    """Where a curvature run splits into bends of different planes: (cuts, mean plane vectors)."""
    k, kl, ku = prof["curvature_1pm"], prof["kappa_left_1pm"], prof["kappa_up_1pm"]
    cuts = _split_by_plane(phi, k, i0, i1, max_dev)
    # drop sub-runs shorter than the smoothing window (plane transitions): join them to the next
    cuts = [c for j, c in enumerate(cuts) if j == 0 or c - cuts[j - 1] >= pad]
    vec = []
    # re-join neighbours whose mean planes agree (a noisy plane angle in a bend's tail can cut it)
    while len(cuts) > 1:
        ends, vec = _plane_vectors(cuts, i1, pad, kl, ku)
        dif = [abs(math.remainder(math.atan2(vec[j][1], vec[j][0]) - math.atan2(vec[j - 1][1], vec[j - 1][0]),
                                  2 * math.pi)) for j in range(1, len(cuts))]
        j = int(np.argmin(dif))
        if dif[j] >= max_dev:
            break
        cuts = cuts[:j + 1] + cuts[j + 2:]
    if len(cuts) > 1:
        # move each junction to the middle of the smoothed transition: where the curvature vector
        # is the even blend of its neighbours' (least-squares weight w of bend A crosses 1/2)
        ends, vec = _plane_vectors(cuts, i1, pad, kl, ku)
        new_cuts = [cuts[0]]
        for j in range(1, len(cuts)):
            va, vb = vec[j - 1], vec[j]
            dvec = va - vb
            den = float(dvec @ dvec)
            lo_w, hi_w = max(new_cuts[-1] + 1, cuts[j] - 2 * pad), min(ends[j] - 1, cuts[j] + 2 * pad)
            c_new = cuts[j]
            if den > 0 and hi_w > lo_w:
                w = ((kl[lo_w:hi_w] - vb[0]) * dvec[0] + (ku[lo_w:hi_w] - vb[1]) * dvec[1]) / den
                below = np.flatnonzero(w < 0.5)
                if len(below):
                    c_new = lo_w + int(below[0])
            new_cuts.append(c_new)
        cuts = new_cuts
    return cuts, vec


def _half_crossing(s, k, half, i_in, i_out):
    """Linear interpolation of a half-height crossing of the curvature."""
    if i_out < 0 or i_out >= len(s) or k[i_in] == k[i_out]:
        return float(s[i_in])
    f = (half - k[i_out]) / (k[i_in] - k[i_out])
    return float(s[i_out] + f * (s[i_in] - s[i_out]))


def _bend_angle_roll(prof, phi, bounds, j, single, a, b, step):
    """Bend angle and plane roll of sub-bend j between ``bounds``."""
    s, k, tang = prof["s_m"], prof["curvature_1pm"], prof["tangent"]
    lo_i, hi_i = bounds[j], bounds[j + 1] - 1
    seg_k = k[lo_i:hi_i + 1]
    if single:
        t0, t1 = tang[a], tang[b]
        ang = math.acos(max(-1.0, min(1.0, float(t0 @ t1))))
        left, up = _frame(t0[None, :])
        d = t1 - t0
        roll = math.atan2(float(d @ up[0]), float(d @ left[0]))
    else:
        ang = float(_trapz(seg_k, s[lo_i:hi_i + 1])) if hi_i > lo_i else 0.0
        if j > 0:
            ang += 0.5 * float(k[lo_i - 1] + k[lo_i]) * step  # the half interval at the junction
        roll = math.atan2(float(np.sum(seg_k * np.sin(phi[lo_i:hi_i + 1]))),
                          float(np.sum(seg_k * np.cos(phi[lo_i:hi_i + 1]))))
    if roll <= -math.pi + 1e-9:
        roll = math.pi
    return ang, roll


def _bend_extent(prof, bounds, j, half):
    """(s0, s1): outer ends at the half-peak crossings, junctions between sub-bends at the split."""
    s, k = prof["s_m"], prof["curvature_1pm"]
    lo_i, hi_i = bounds[j], bounds[j + 1] - 1
    idx = np.flatnonzero(k[lo_i:hi_i + 1] >= half) + lo_i
    if j == 0:
        # (no sample reaches half the plateau: a sub-bend whose mean curvature vector exceeds every
        # sample's magnitude, i.e. its plane turns inside it; then its own bound)
        s0 = _half_crossing(s, k, half, int(idx[0]), int(idx[0]) - 1) if len(idx) else float(s[lo_i])
    else:
        s0 = float(0.5 * (s[lo_i - 1] + s[lo_i]))
    if j == len(bounds) - 2:
        s1 = _half_crossing(s, k, half, int(idx[-1]), int(idx[-1]) + 1) if len(idx) else float(s[hi_i])
    else:
        s1 = float(0.5 * (s[hi_i] + s[hi_i + 1]))
    return s0, s1


def detect_bends(solution_table, *, max_radius_m: float = 100.0, min_angle_deg: float = 2.0,
                 ds_m: float = 0.05, smooth_m: float = 0.2, merge_m: float = 0.3, plane_split_deg: float = 35.0,
                 profile: dict | None = None) -> dict:
    """Bends found in a solution (navcore 'solution' table) as a navcore 'bends' table dict.

    Adjacent bends in different planes (e.g. a sag bend running straight into a horizontal bend)
    are separated where the bend plane, ``atan2(kappa_up, kappa_left)``, departs from the running
    mean of the current bend by more than ``plane_split_deg``.
    """
    prof = profile if profile is not None else curvature_profile(solution_table, ds_m=ds_m, smooth_m=smooth_m)
    s, k = prof["s_m"], prof["curvature_1pm"]
    phi = np.arctan2(prof["kappa_up_1pm"], prof["kappa_left_1pm"])
    n = len(s)
    step = float(s[1] - s[0]) if n > 1 else ds_m
    pad = max(1, int(round(prof.get("smooth_m", smooth_m) / step)))
    names = ("bend_id", "s_start_m", "s_end_m", "angle_rad", "radius_m", "direction", "plane_roll_rad",
             "start_e_m", "start_n_m", "start_u_m", "end_e_m", "end_n_m", "end_u_m")
    cols = {c: [] for c in names}
    max_dev = math.radians(plane_split_deg)
    for i0, i1 in _curvature_runs(k, step, max_radius_m, merge_m):
        a, b = max(0, i0 - pad), min(n - 1, i1 + pad)
        cuts, vec = _plane_cuts(prof, phi, i0, i1, pad, max_dev)
        bounds = [a] + cuts[1:] + [b + 1]
        single = len(bounds) == 2
        for j in range(len(bounds) - 1):
            ang, roll = _bend_angle_roll(prof, phi, bounds, j, single, a, b, step)
            if math.degrees(ang) < min_angle_deg:
                continue
            # half the plateau: the run's peak for a lone bend, the sub-bend's own mean curvature
            # (away from its junctions) when bends touch
            seg_k = k[bounds[j]:bounds[j + 1]]
            half = 0.5 * (float(seg_k.max()) if single else float(np.hypot(*vec[j])))
            s0, s1 = _bend_extent(prof, bounds, j, half)
            if cols["s_end_m"] and s0 <= cols["s_end_m"][-1]:
                s0 = cols["s_end_m"][-1] + 1e-6
            if s1 - s0 < 0.5 * step:   # swallowed by the previous bend's extent (touching runs)
                continue
            p0 = [np.interp(s0, s, prof[c]) for c in ("e_m", "n_m", "u_m")]
            p1 = [np.interp(s1, s, prof[c]) for c in ("e_m", "n_m", "u_m")]
            cols["bend_id"].append(len(cols["bend_id"]))
            cols["s_start_m"].append(s0)
            cols["s_end_m"].append(s1)
            cols["angle_rad"].append(ang)
            cols["radius_m"].append((s1 - s0) / ang)
            cols["direction"].append(_direction_name(roll))
            cols["plane_roll_rad"].append(roll)
            for c, v in zip(("start_e_m", "start_n_m", "start_u_m", "end_e_m", "end_n_m", "end_u_m"), p0 + p1):
                cols[c].append(float(v))
    out = {}
    for c, v in cols.items():
        if c == "bend_id":
            out[c] = np.asarray(v, dtype=np.int64)
        elif c == "direction":
            out[c] = np.asarray(v, dtype=object)
        else:
            out[c] = np.asarray(v, dtype=float)
    return out
