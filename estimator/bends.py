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

Noisy attitude (issue 16). On a filter's attitude the curvature at the 0.2 m scale is noisy (the
seed's forward UKF on yang2012-track-v1: 0.007 1/m mean on the straights, a 36.5 m bend's 0.0274 1/m
reading 0.003-0.048), so a long bend dipped under the threshold and came out as 4 pieces whose
angles were integrals of pieces (bends_found 7 for 2 true bends, angle error RMS 88 deg). Rules now:

- threshold: ``1 / max_radius_m`` (100 m: a bend of larger radius is no bend a pig reports; the
  specs' largest is the seed track's 36.5 m loop) or, when the gyro's angle random walk N is given,
  5 sigma of what N alone puts on the curvature read over the smoothing window w at the line's
  median speed v, ``5 N / sqrt(w v)``, whichever is larger (yang2012-mems, N = 3 deg/sqrt(h),
  w = 0.2 m: 0.0097 1/m at 1 m/s, 0.0137 1/m at 0.5 m/s);
- a gap between two runs that bend in the same plane (within ``plane_split_deg``) is bridged when
  it is shorter than ``bridge_m`` (1 m, about 3 D: the shortest straight the specs put between two
  bends is 2 m, between the family's vertical pairs, which bend in opposite planes; two bends of
  one plane with no straight between them are one bend) or when it is not straight: the tangent
  turns across it by at least half of what the runs' mean curvature would turn it (a straight
  between two bends turns by the dogleg and the noise only). The seed's UKF holds its heading
  still for 0.35-0.85 m inside the loop bends (0.15-0.19 deg of turn where 0.3-0.75 deg were due),
  so the length rule is the one that joins them there;
- a lone bend's angle is the angle between the mean tangents of the straights on either side
  (up to ``straight_m`` each, never into the next bend's window), its plane roll the direction of
  its mean curvature vector (left, up) (a 180 degree bend has ``t_after - t_before`` along the
  tangent, whose roll is undefined: the seed track's second loop bend came out 'right');
- a run split into bends of different planes stays one bend unless every piece is at least
  ``min_split_m`` (1 m) long: the pig (pipelines/pigs/default.yaml: a 0.6 m rigid body, cups 0.5 m
  apart, 3 mm radial play) averages the bore over its length, so a bend shorter than that in another
  plane cannot be resolved; what came out were the elbows' exit transients (bends-v1-1mps-v2, EKF
  smoother: 3-11 deg 'roll' pieces 0.2-0.5 m long after every 90 deg elbow). No pipeline spec here
  has touching bends of different planes shorter than that (the sensors example line's are >= 8 m);
- half-height of a bend longer than 4 smoothing windows is half the median curvature of its
  interior (the maximum of a noisy plateau overstates it and shrinks the bend).
"""
from __future__ import annotations

import math

import numpy as np

from navcore import geodesy as geo

__all__ = ["curvature_profile", "detect_bends", "detection_threshold", "tangent_from_attitude", "DIRECTIONS",
           "ELBOW_ANGLES_DEG"]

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


def detection_threshold(profile: dict, max_radius_m: float = 100.0, gyro_arw_radps_rthz: float | None = None,
                        n_sigma: float = 5.0) -> float:
    """Curvature threshold [1/m]: ``max(1 / max_radius_m, n_sigma N / sqrt(w v))`` (module docstring).

    ``w`` is the profile's smoothing window, ``v`` the median speed over the stations (arclength step
    over time step; 0.05 m/s when the line is too slow to tell). Without N the geometric bound alone.
    """
    th = 1.0 / max_radius_m
    if gyro_arw_radps_rthz is None or not gyro_arw_radps_rthz > 0:
        return th
    s, t = np.asarray(profile["s_m"], float), np.asarray(profile["time_s"], float)
    ds, dt = np.diff(s), np.diff(t)
    ok = dt > 0
    v = float(np.median(ds[ok] / dt[ok])) if ok.any() else 0.0
    w = float(profile.get("smooth_m", 0.2))
    return max(th, n_sigma * gyro_arw_radps_rthz / math.sqrt(w * max(v, 0.05)))


def _unit(v):
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _mean_tangent(tang, lo, hi):
    """Unit mean of the tangents lo..hi (inclusive, clipped to the profile)."""
    lo, hi = max(0, lo), min(len(tang) - 1, hi)
    return _unit(np.mean(tang[lo:hi + 1], axis=0)) if hi >= lo else _unit(tang[max(0, min(lo, len(tang) - 1))])


def _run_vector(prof, lo, hi):
    return np.array([np.mean(prof["kappa_left_1pm"][lo:hi + 1]), np.mean(prof["kappa_up_1pm"][lo:hi + 1])])


def _bridge_bent_gaps(runs, prof, step, max_dev, bridge_m=1.0, near_m=2.0):
    """Join consecutive runs whose gap keeps turning like the runs on either side (module docstring)."""
    if len(runs) < 2:
        return runs
    s, tang = prof["s_m"], prof["tangent"]
    near = max(1, int(round(near_m / step)))
    out = [list(runs[0])]
    for r in runs[1:]:
        a0, a1 = out[-1]
        b0, b1 = r
        va, vb = _run_vector(prof, max(a0, a1 - near), a1), _run_vector(prof, b0, min(b1, b0 + near))
        dphi = abs(math.remainder(math.atan2(va[1], va[0]) - math.atan2(vb[1], vb[0]), 2 * math.pi))
        turn = math.acos(max(-1.0, min(1.0, float(tang[a1] @ tang[b0]))))
        expect = 0.5 * (np.hypot(*va) + np.hypot(*vb)) * float(s[b0] - s[a1])
        if dphi < max_dev and (float(s[b0] - s[a1]) <= bridge_m or turn >= 0.5 * expect):
            out[-1][1] = b1
        else:
            out.append(list(r))
    return out


def _lone_bend(prof, i0, i1, a, b, lim, n_avg):
    """Angle (mean tangents of the straights either side) and plane roll (mean curvature vector)."""
    tang = prof["tangent"]
    t0 = _mean_tangent(tang, max(lim[0], a - n_avg), a)
    t1 = _mean_tangent(tang, b, min(lim[1], b + n_avg))
    ang = math.acos(max(-1.0, min(1.0, float(t0 @ t1))))
    vec = _run_vector(prof, i0, i1)
    roll = math.atan2(float(vec[1]), float(vec[0]))
    if roll <= -math.pi + 1e-9:
        roll = math.pi
    return ang, roll


def detect_bends(solution_table, *, max_radius_m: float = 100.0, min_angle_deg: float = 2.0,
                 ds_m: float = 0.05, smooth_m: float = 0.2, merge_m: float = 0.3, plane_split_deg: float = 35.0,
                 profile: dict | None = None, gyro_arw_radps_rthz: float | None = None,
                 straight_m: float = 1.0, bridge_m: float = 1.0, min_split_m: float = 1.0) -> dict:
    """Bends found in a solution (navcore 'solution' table) as a navcore 'bends' table dict.

    Adjacent bends in different planes (e.g. a sag bend running straight into a horizontal bend)
    are separated where the bend plane, ``atan2(kappa_up, kappa_left)``, departs from the running
    mean of the current bend by more than ``plane_split_deg``. ``gyro_arw_radps_rthz`` (the IMU
    datasheet's angle random walk) raises the threshold to 5 sigma of its curvature noise;
    ``straight_m`` is how much of each neighbouring straight gives a lone bend's end tangents.
    A plane split is kept only when every piece is at least ``min_split_m`` long (module docstring).
    """
    prof = profile if profile is not None else curvature_profile(solution_table, ds_m=ds_m, smooth_m=smooth_m)
    s, k = prof["s_m"], prof["curvature_1pm"]
    phi = np.arctan2(prof["kappa_up_1pm"], prof["kappa_left_1pm"])
    n = len(s)
    step = float(s[1] - s[0]) if n > 1 else ds_m
    pad = max(1, int(round(prof.get("smooth_m", smooth_m) / step)))
    n_avg = max(1, int(round(straight_m / step)))
    names = ("bend_id", "s_start_m", "s_end_m", "angle_rad", "radius_m", "direction", "plane_roll_rad",
             "start_e_m", "start_n_m", "start_u_m", "end_e_m", "end_n_m", "end_u_m")
    cols = {c: [] for c in names}
    max_dev = math.radians(plane_split_deg)
    thr = detection_threshold(prof, max_radius_m, gyro_arw_radps_rthz)
    runs = _bridge_bent_gaps(_curvature_runs(k, step, 1.0 / thr, merge_m), prof, step, max_dev, bridge_m)
    for r_i, (i0, i1) in enumerate(runs):
        a, b = max(0, i0 - pad), min(n - 1, i1 + pad)
        # the straights either side end where the neighbouring bends' windows begin
        lim = (runs[r_i - 1][1] + pad if r_i > 0 else 0, runs[r_i + 1][0] - pad if r_i + 1 < len(runs) else n - 1)
        cuts, vec = _plane_cuts(prof, phi, i0, i1, pad, max_dev)
        if len(cuts) > 1 and min(np.diff(np.r_[cuts, i1 + 1])) * step < min_split_m:
            cuts = [i0]
        bounds = [a] + cuts[1:] + [b + 1]
        single = len(bounds) == 2
        for j in range(len(bounds) - 1):
            if single:
                ang, roll = _lone_bend(prof, i0, i1, a, b, lim, n_avg)
            else:
                ang, roll = _bend_angle_roll(prof, phi, bounds, j, single, a, b, step)
            if math.degrees(ang) < min_angle_deg:
                continue
            # half the plateau: the run's peak (the median of its interior when it is long) for a lone
            # bend, the sub-bend's own mean curvature (away from its junctions) when bends touch
            seg_k = k[bounds[j]:bounds[j + 1]]
            if single:
                inner = k[i0 + 2 * pad:i1 - 2 * pad + 1] if i1 - i0 > 8 * pad else seg_k
                half = 0.5 * (float(np.median(inner)) if i1 - i0 > 8 * pad else float(seg_k.max()))
            else:
                half = 0.5 * float(np.hypot(*vec[j]))
            s0, s1 = _bend_extent(prof, bounds, j, half)
            if cols["s_end_m"] and s0 <= cols["s_end_m"][-1]:
                s0 = cols["s_end_m"][-1] + 1e-6
            if s1 - s0 < 0.5 * step:   # swallowed by the previous bend's extent (touching runs)
                continue
            if ang < thr * (s1 - s0):
                # its mean curvature is under the detection threshold: noise peaks the bridging joined
                # (a gyro drifting on a 45 deg grade, bends-v1-1mps-v2 s 196-203: 3.5 deg over 6.3 m, 0.98 x
                # the threshold); every true bend reads >= 2.7 x it (the seed's loops, 0.027 1/m)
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


def _running_max(x, n):
    """Max of x over a centred window of 2 n + 1 samples."""
    if n < 1 or len(x) == 0:
        return x.copy()
    from numpy.lib.stride_tricks import sliding_window_view
    xp = np.concatenate([np.full(n, x[0]), x, np.full(n, x[-1])])
    return sliding_window_view(xp, 2 * n + 1).max(axis=1)


def _running_median(x, n):
    if n < 1 or len(x) == 0:
        return x.copy()
    from numpy.lib.stride_tricks import sliding_window_view
    xp = np.concatenate([np.full(n, x[0]), x, np.full(n, x[-1])])
    return np.median(sliding_window_view(xp, 2 * n + 1), axis=1)


def line_distance(solution_table, odo_time_s, odo_distance_m, *, bin_s: float = 1.0, ref_s: float = 10.0,
                  slip_frac: float = 0.8, turn=None, elbow_radius_m: float = 3.0, flow_s: float = 30.0,
                  accel=None, quiet_accel_mps2: float = 0.05):
    """Distance travelled along the line at the solution's times [m], from the launch.

    The odometer's, except where its wheel slips: a 1 s bin (``bin_s``; weld shocks and wheel bounce
    average out) whose odometer speed is below ``slip_frac`` of the pig's reference speed, the largest
    5-bin median speed within ``ref_s`` either side (a pig is driven by the flow and keeps its speed
    over seconds; a wheel slipping in a low-friction zone or skidding in an elbow reads 20-100 %
    less). There the speed is the solution's velocity along its own tangent, held between the
    odometer's speed (a wheel does not roll faster than its contact point: sensors/odometer.py) and
    the reference speed (a filter whose velocity runs away at an unobservable stretch cannot take the
    chainage with it). With ``turn`` = (time_s, |omega| across the tangent [rad/s]) from the gyros, a bin
    in which the pig turns faster than v_ref / ``elbow_radius_m`` (it is in an elbow) is treated the
    same way: the twin's wheel skids in elbows (bends-v1-1mps-v2 truth: rolled 2.29 m against a 2.44 m
    contact path through the 1.5D elbow, 4.21 / 4.46 m through a 5D one, 23.4 / 26.0 m through the
    vertical elbows) without reading 20 % slow over a whole second, while in a field bend it rolls
    (``bends_from_logs``: 10 D_o, between the 5D elbows and the 20-40D field bends of the specs).

    A wheel that slips for longer than the filter can tell (bend-slip-family-v2 run-00000: 0.02 m/s read
    for 12 s at 0.48 m/s in a 6 m friction zone, the smoother's speed following the wheel) leaves the
    chainage 3 m short; there (a bin read slow between rolling ones) the speed is at least the flow
    speed, the median of the rolling bins' speeds within ``flow_s`` either side: the pumps set the flow
    over minutes, and +-30 s of rolling bins outnumbers the slip of the specs' longest friction zone
    (7 m at 0.5 m/s, 14 s). (The family's 20 runs: location RMS 0.570 -> 0.513 m, recall 0.944 -> 0.958;
    +-10 s was worse there, 0.494 m but recall 0.901: it chose 30 s; bends-v1-1mps-v2 0.349 -> 0.334 m.)
    With ``accel`` = (time_s, specific force (N, 3)) a bin whose accelerometers are quiet (``_quiet_bins``
    under ``quiet_accel_mps2``, the ZUPT's stillness threshold: the yang2012-mems static segment reads
    0.017 m/s^2, a pig moving over a slipping wheel >= 0.068) is a stuck pig and keeps the wheel's speed."""
    t = np.asarray(solution_table["time_s"], float)
    to, do = np.asarray(odo_time_s, float), np.asarray(odo_distance_m, float)
    od = np.interp(t, to, do)
    if len(t) < 3 or t[-1] - t[0] < 2 * bin_s:
        return od - od[0]
    edges = np.arange(t[0], t[-1] + bin_s, bin_s)
    v_bin = np.diff(np.interp(edges, to, do)) / bin_s
    v_ref = _running_max(_running_median(v_bin, 2), max(1, int(round(ref_s / bin_s))))
    slip = v_bin < slip_frac * v_ref
    if turn is not None:
        tt, w = np.asarray(turn[0], float), np.asarray(turn[1], float)
        k = np.clip(np.searchsorted(edges, tt, side="right") - 1, 0, len(v_bin) - 1)
        w_max = np.zeros(len(v_bin))
        np.maximum.at(w_max, k, w)
        slip |= w_max > np.maximum(v_ref, 0.05) / elbow_radius_m
    i_bin = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(v_bin) - 1)
    tang = tangent_from_attitude(solution_table["heading_rad"], solution_table["pitch_rad"])
    vel = np.stack([np.asarray(solution_table[c], float) for c in ("vel_e_mps", "vel_n_mps", "vel_u_mps")], axis=1)
    v_odo = np.r_[np.diff(od) / np.maximum(np.diff(t), 1e-12), 0.0]
    v_sol = np.clip(np.sum(vel * tang, axis=1), v_odo, np.maximum(v_ref[i_bin], v_odo))
    v = np.where(slip[i_bin], v_sol, v_odo)
    # a bin whose wheel reads slow between two rolling ones: the pig is driven by the flow, so it moves at
    # least at the flow speed the wheel read where it rolled around it (``_flow_speed``); the filter's
    # speed can only raise that (a surge), never lower it (it believes a slowly slipping wheel)
    wheel = v_bin < slip_frac * v_ref
    rolling = np.flatnonzero(~wheel)
    if rolling.size and flow_s > 0:
        idx = np.arange(len(v_bin))
        inner = wheel & (idx > rolling[0]) & (idx < rolling[-1])
        if accel is not None:
            inner &= ~_quiet_bins(edges, accel, quiet_accel_mps2)
        v = np.where(inner[i_bin], np.maximum(_flow_speed(v_bin, ~wheel, max(1, int(round(flow_s / bin_s))))[i_bin], v), v)
    return np.r_[0.0, np.cumsum(v[:-1] * np.diff(t))]


def _quiet_bins(edges, accel, threshold):
    """Bins whose specific force (accel = (time_s, f (N, 3))) varies by less than ``threshold`` (the norm of
    the per-axis standard deviations): a pig standing still (stuck), not one whose wheel slips under it
    while the cups rub the wall."""
    ta, f = np.asarray(accel[0], float), np.asarray(accel[1], float)
    k = np.searchsorted(edges, ta, side="right") - 1
    ok = (k >= 0) & (k < len(edges) - 1)
    k, f = k[ok], f[ok]
    n = np.maximum(np.bincount(k, minlength=len(edges) - 1), 1)[:, None]
    m1 = np.stack([np.bincount(k, f[:, j], len(edges) - 1) for j in range(3)], 1) / n
    m2 = np.stack([np.bincount(k, f[:, j] ** 2, len(edges) - 1) for j in range(3)], 1) / n
    return np.sqrt(np.maximum(m2 - m1 ** 2, 0.0).sum(axis=1)) < threshold


def _flow_speed(v_bin, rolling, n):
    """Median of the rolling bins' speeds within n bins either side (the bin's own reference where none)."""
    from numpy.lib.stride_tricks import sliding_window_view
    x = np.where(rolling, v_bin, np.nan)
    xp = np.concatenate([np.full(n, np.nan), x, np.full(n, np.nan)])
    win = sliding_window_view(xp, 2 * n + 1)
    out = np.zeros(len(v_bin))
    ok = np.isfinite(win).any(axis=1)
    out[ok] = np.nanmedian(win[ok], axis=1)
    return out


def _body_x_track(imu_t, dtheta, k0, k1, sol):
    """Body x at IMU samples k0..k1 in the body frame at k0 (gyro increments, Earth rate and the
    solution's gyro bias removed): the pig's own rotation, without the filter's corrections."""
    from navcore.rotations import dcm_from_quat

    ts = np.asarray(sol["time_s"], float)
    tk = imu_t[k0:k1 + 1]
    dth = np.array(dtheta[k0 + 1:k1 + 1], float)
    dt = np.diff(tk)[:, None]
    if "gyro_bias_x_radps" in sol:
        dth -= np.stack([np.interp(tk[1:], ts, np.asarray(sol[f"gyro_bias_{a}_radps"], float)) for a in "xyz"], 1) * dt
    q = np.stack([np.interp(tk[1:], ts, np.asarray(sol[c], float)) for c in ("q_x", "q_y", "q_z", "q_w")], 1)
    c_nb = dcm_from_quat(q / np.linalg.norm(q, axis=1, keepdims=True))
    lat = np.interp(tk[1:], ts, np.asarray(sol["lat_rad"], float))
    dth -= np.einsum("kji,kj->ki", c_nb, geo.earth_rate_n(lat)) * dt
    inc = _rodrigues(dth)
    r = np.eye(3)
    out = np.empty((len(tk), 3))
    out[0] = (1.0, 0.0, 0.0)
    for i in range(len(inc)):
        r = r @ inc[i]
        out[i + 1] = r[:, 0]
    return out


def _quiet_bounds(prof, s0, s1, k_floor):
    """(lo, hi) arclengths: s0 / s1 moved outward until the curvature is below k_floor, then one
    smoothing window further (the straight's tangent, clear of the bend's smoothed flanks)."""
    s, k = prof["s_m"], prof["curvature_1pm"]
    w = float(prof.get("smooth_m", 0.2))
    i = int(np.clip(np.searchsorted(s, s0), 0, len(s) - 1))
    while i > 0 and k[i] > k_floor:
        i -= 1
    j = int(np.clip(np.searchsorted(s, s1), 0, len(s) - 1))
    while j < len(s) - 1 and k[j] > k_floor:
        j += 1
    return min(s0, float(s[i]) - w), max(s1, float(s[j]) + w)


def _angle_windows(prof, s0s, s1s, i, k_floor, straight_m):
    """(lo, a, b, hi) arclengths: the straight before bend i is [lo, a], the one after [b, hi]."""
    s = prof["s_m"]
    n = len(s0s)
    a, b = _quiet_bounds(prof, s0s[i], s1s[i], k_floor) if k_floor > 0 else (s0s[i], s1s[i])
    lo = max(s[0], a - straight_m, (s1s[i - 1] if i > 0 else -np.inf))
    hi = min(s[-1], b + straight_m, (s0s[i + 1] if i + 1 < n else np.inf))
    return lo, max(a, lo), min(b, hi), hi


def _accel_pitch(imu_t, dvel, ka, kb, prof, ta, tb, sf_sigma: float = 0.005, acc_sigma_mps2: float = 0.5):
    """Pitch on a straight from the accelerometers over IMU samples ka..kb (no centripetal part there):
    the mean specific force across body x is ``g cos(pitch)`` and along it ``a + g sin(pitch)``, a the
    along-track acceleration from the line distance. Both readings, weighted by their errors: the
    cross-axis one by the accelerometers' scale factor / misalignment (``sf_sigma``, the yang2012-mems
    datasheet's 5000 ppm and 5 mrad) over ``|sin(pitch)|``, the along-axis one by the acceleration of a
    wheel that may be slipping there (``acc_sigma_mps2``, 0.05 g) over ``g cos(pitch)``."""
    f = np.asarray(dvel[ka + 1:kb + 1], float).sum(axis=0) / max(imu_t[kb] - imu_t[ka], 1e-9)
    tt, ss = prof["time_s"], prof["s_m"]

    def speed(t):
        h = 0.1
        return (np.interp(t + h, tt, ss) - np.interp(t - h, tt, ss)) / (2 * h)

    g = 9.80665    # standard gravity: the local value differs by < 0.3 %, under sf_sigma
    acc = (speed(tb) - speed(ta)) / max(tb - ta, 1e-9)
    p_x = math.asin(max(-1.0, min(1.0, (f[0] - acc) / g)))
    p_c = math.copysign(math.acos(max(-1.0, min(1.0, math.hypot(f[1], f[2]) / g))), p_x)
    s_c = sf_sigma / max(abs(math.sin(p_c)), 1e-3)
    s_x = acc_sigma_mps2 / (g * max(math.cos(p_x), 1e-3))
    w_c, w_x = 1.0 / s_c ** 2, 1.0 / s_x ** 2
    return (w_c * p_c + w_x * p_x) / (w_c + w_x)


def clipped_bend_pitch(bends: dict, prof: dict, sol, imu_t, dtheta, dvel, clip_t, *, straight_m: float = 1.0,
                       k_floor: float = 0.0) -> dict:
    """Bends the gyro clipped in (``clip_t``: times of a gyro axis at its datasheet range) get the pitch
    of their end tangents from the accelerometers on the straights either side (``_accel_pitch``)
    instead of the clipped gyro's; the heading change stays the gyros' (a vertical elbow clips body y,
    which only carries pitch). The filter, fed the same clipped gyro, is no better there."""
    n = len(bends["bend_id"])
    clip_t = np.sort(np.asarray(clip_t, float))
    if n == 0 or clip_t.size == 0:
        return bends
    imu_t = np.asarray(imu_t, float)
    out = {k: np.array(v, copy=True) for k, v in bends.items()}
    s0s, s1s = np.asarray(bends["s_start_m"], float), np.asarray(bends["s_end_m"], float)
    for i, (t_lo, t_hi), (k_lo, k0, k1, k_hi), x, c_nb in _bend_tracks(bends, prof, sol, imu_t, dtheta, straight_m,
                                                                         k_floor):
        if not np.any((clip_t >= t_lo) & (clip_t <= t_hi)):
            continue
        ta = c_nb @ _unit(x[:k0 - k_lo + 1].mean(axis=0))
        tb = c_nb @ _unit(x[k1 - k_lo:].mean(axis=0))
        pa = _accel_pitch(imu_t, dvel, k_lo, k0, prof, imu_t[k_lo], imu_t[k0])
        pb = _accel_pitch(imu_t, dvel, k1, k_hi, prof, imu_t[k1], imu_t[k_hi])
        ha, hb = math.atan2(ta[0], ta[1]), math.atan2(tb[0], tb[1])
        ta2, tb2 = tangent_from_attitude(ha, pa), tangent_from_attitude(hb, pb)
        out["angle_rad"][i] = math.acos(max(-1.0, min(1.0, float(ta2 @ tb2))))
        if out["angle_rad"][i] > 0:
            out["radius_m"][i] = (s1s[i] - s0s[i]) / out["angle_rad"][i]
    return out


def _bend_tracks(bends, prof, sol, imu_t, dtheta, straight_m, k_floor):
    """Per bend i with full windows: (i, (t_lo, t_hi), IMU indices (k_lo, k0, k1, k_hi) of the straight before
    / the bend / the straight after, the body-x track over [k_lo, k_hi] (``_body_x_track``), C_nb at k_lo
    from the solution)."""
    from navcore.rotations import dcm_from_quat

    s, tp = prof["s_m"], prof["time_s"]
    ts = np.asarray(sol["time_s"], float)
    s0s, s1s = np.asarray(bends["s_start_m"], float), np.asarray(bends["s_end_m"], float)
    for i in range(len(bends["bend_id"])):
        t_lo, t0, t1, t_hi = np.interp(_angle_windows(prof, s0s, s1s, i, k_floor, straight_m), s, tp)
        k_lo, k0, k1, k_hi = np.searchsorted(imu_t, [t_lo, t0, t1, t_hi])
        k_hi = min(k_hi, len(imu_t) - 1)
        if not (k_lo < k0 <= k1 < k_hi):
            continue
        x = _body_x_track(imu_t, dtheta, k_lo, k_hi, sol)
        q = np.array([np.interp(imu_t[k_lo], ts, np.asarray(sol[c], float)) for c in ("q_x", "q_y", "q_z", "q_w")])
        yield i, (t_lo, t_hi), (k_lo, k0, k1, k_hi), x, dcm_from_quat(q / np.linalg.norm(q))


def gyro_bend_angles(bends: dict, prof: dict, sol, imu_t, dtheta, *, straight_m: float = 1.0,
                     k_floor: float = 0.0) -> dict:
    """Each bend's angle (and plane roll) from the gyros across it: the angle between the pig's mean
    body x over ``straight_m`` before the bend and over ``straight_m`` after it (never into the
    neighbouring bends), both carried into one frame by integrating the gyro increments (bias and Earth
    rate removed); the plane from that change with the solution's attitude at the window start. A
    filter's attitude through an elbow carries its corrections (pendulum and NHC rows that do not hold
    in a tight vertical bend) into the angle; the gyros over a few seconds do not (module docstring)."""
    n = len(bends["bend_id"])
    if n == 0:
        return bends
    imu_t = np.asarray(imu_t, float)
    out = {k: np.array(v, copy=True) for k, v in bends.items()}
    s0s, s1s = np.asarray(bends["s_start_m"], float), np.asarray(bends["s_end_m"], float)
    for i, _span, (k_lo, k0, k1, k_hi), x, c_nb in _bend_tracks(bends, prof, sol, imu_t, dtheta, straight_m,
                                                                  k_floor):
        xa, xb = _unit(x[:k0 - k_lo + 1].mean(axis=0)), _unit(x[k1 - k_lo:].mean(axis=0))
        out["angle_rad"][i] = math.acos(max(-1.0, min(1.0, float(xa @ xb))))
        ta, d = c_nb @ xa, c_nb @ (xb - xa)
        left, up = _frame(ta[None, :])
        roll = math.atan2(float(d @ up[0]), float(d @ left[0]))
        if out["angle_rad"][i] < math.radians(170.0):   # a U-turn's t_after - t_before has no plane
            out["plane_roll_rad"][i] = math.pi if roll <= -math.pi + 1e-9 else roll
            out["direction"][i] = _direction_name(out["plane_roll_rad"][i])
        if out["angle_rad"][i] > 0:
            out["radius_m"][i] = (s1s[i] - s0s[i]) / out["angle_rad"][i]
    return out


def joint_corrected_distance(odo: dict, joints: dict | None) -> np.ndarray:
    """The odometer's distance with each slip joint's deficit put back and the odometer scale removed
    (estimator.joints.corrected_speed on the odometer's own samples, integrated), or the odometer's
    distance as it is without a joint table."""
    to, do = np.asarray(odo["time_s"], float), np.asarray(odo["odo_distance_m"], float)
    if joints is None or len(joints.get("t_start_s", ())) == 0 or len(to) < 2:
        return do
    from .joints import corrected_speed

    dt = np.r_[0.0, np.diff(to)]
    v = np.r_[0.0, np.diff(do) / np.maximum(np.diff(to), 1e-12)]
    vc, _inside = corrected_speed(joints, to, v)
    return do[0] + np.cumsum(vc * dt)


# Standard fitting angles (ASME B16.9 elbows 45 / 90 / 180 deg, plus the 22.5 deg elbow of the pipeline
# specs here). A bend the gyro clipped in is an elbow: the gyros' range (150 deg/s for yang2012-mems)
# is reached at v / R >= 2.6 rad/s, i.e. R <= 2.3 m at the specs' fastest 6 m/s, under any field bend's
# 20-40 D (>= 6 m for D = 0.3 m); so its angle is one of these. A clipped gyro reads the rate low (the
# part over its range is cut off), so the gyros' own angle across the bend (``gyro_bend_angles``) is a
# lower bound: the angle is the smallest fitting angle at or above that reading less its datasheet error,
# 3 sigma of the scale factor (on the reading) and the misalignment (the unclipped elbows' gyro angle
# errors: 0.2-1.1 deg on the family dataset).
ELBOW_ANGLES_DEG = (22.5, 45.0, 90.0, 180.0)


def _clipped_fittings(bends, gyro_angle_rad, prof, clip_t, gyro, elbow_angles_deg, notes):
    """Bends the gyro clipped in (within 1 s of their ends): the angle is the smallest fitting angle of
    ``elbow_angles_deg`` not under the gyros' lower bound ``gyro_angle_rad`` (comment above; None: kept as
    measured) and a note says so with its uncertainty (up to the next fitting angle)."""
    rng = math.radians(float(gyro["range_deg_s"]))
    t0s = np.interp(bends["s_start_m"], prof["s_m"], prof["time_s"])
    t1s = np.interp(bends["s_end_m"], prof["s_m"], prof["time_s"])
    out = {k: np.array(v, copy=True) for k, v in bends.items()}
    cat = np.sort(np.asarray(elbow_angles_deg if elbow_angles_deg else (), float))
    sf, mis = 1e-6 * float(gyro.get("scale_factor_ppm", 0.0)), 1e-3 * float(gyro.get("misalignment_mrad", 0.0))
    for i, (a0, a1) in enumerate(zip(t0s, t1s)):
        if not np.any((clip_t >= a0 - 1.0) & (clip_t <= a1 + 1.0)):
            continue
        msg = f"bend {i}: the gyro clipped at its {math.degrees(rng):.0f} deg/s range in it; "
        g = float(gyro_angle_rad[i])
        low = math.degrees(g - 3.0 * math.hypot(sf * g, mis))
        up = np.flatnonzero(cat >= low)
        if up.size:
            k = int(up[0])
            out["angle_rad"][i] = math.radians(float(cat[k]))
            out["radius_m"][i] = (out["s_end_m"][i] - out["s_start_m"][i]) / out["angle_rad"][i]
            nxt = f"{cat[k + 1]:g}" if k + 1 < cat.size else "more"
            msg += (f"angle {cat[k]:g} deg: the smallest fitting angle over the clipped gyros' {math.degrees(g):.1f} deg "
                    f"(clipped: {cat[k]:g} deg, or {nxt})")
        else:
            msg += "its angle is low"
        if notes is not None:
            notes.append(msg)
    return out


def bends_from_logs(solution_table, logs, *, gyro_arw_radps_rthz: float | None = None, gyro_angles: bool = True,
                    smooth_m: float = 0.2, notes: list | None = None,
                    outer_diameter_m: float = 0.3239, clipped_pitch: bool = True,
                    joints: dict | None = None,
                    elbow_angles_deg: tuple | None = ELBOW_ANGLES_DEG) -> tuple[dict, dict]:
    """(bends table, curvature profile) of a solution with its logs (estimator.io.Logs), arclength from launch.

    The line distance is ``line_distance`` (odometer, the solution's speed where the wheel slips) when the
    logs have an odometer; with ``gyro_angles`` the tangent is the gyros' own (``gyro_attitude_table``)
    and each bend's angle and plane come from the gyros across it (``gyro_bend_angles``); the detection
    threshold uses the gyro's angle random walk (``gyro_arw_radps_rthz``, else the log's IMU datasheet in
    meta.json, else the geometric bound alone). ``notes`` gets a line per bend the gyro clipped in.
    ``outer_diameter_m`` (estimator.strain's) sets the elbow radius of ``line_distance``, 10 D_o.
    ``joints`` (estimator.joints' joint table from the weld tally): the odometer distance is first corrected
    joint by joint (``joint_corrected_distance``: slips put back, scale removed)."""
    from .datasheet import datasheet_from_meta
    from .io import imu_arrays

    sol = solution_table
    odo = getattr(logs, "odometer", None)
    if odo is not None and len(odo.get("time_s", [])) > 1:
        t, dth, dv = imu_arrays(logs)
        dt = np.maximum(np.diff(t), 1e-12)
        turn = (t[1:], np.hypot(dth[1:, 1], dth[1:, 2]) / dt) if gyro_angles else None
        accel = (t[1:], dv[1:] / dt[:, None])
        sol = dict(sol, arclength_m=line_distance(sol, odo["time_s"], joint_corrected_distance(odo, joints), turn=turn,
                                                  elbow_radius_m=10.0 * outer_diameter_m, accel=accel))
    ds = datasheet_from_meta(getattr(logs, "meta", None) or {})
    if gyro_arw_radps_rthz is None and ds is not None and ds.gyro.get("arw_deg_rth"):
        gyro_arw_radps_rthz = math.radians(float(ds.gyro["arw_deg_rth"])) / 60.0
    use_gyro = gyro_angles and "q_w" in sol
    if use_gyro:
        t, dth, dv = imu_arrays(logs)
        att = gyro_attitude_table(sol, t, dth)
    prof = curvature_profile(att if use_gyro else sol, smooth_m=smooth_m)
    bends = detect_bends(sol, profile=prof, gyro_arw_radps_rthz=gyro_arw_radps_rthz)
    if use_gyro and len(bends["bend_id"]):
        # the straights' windows start where the curvature falls under half the detection threshold
        k_floor = 0.5 * detection_threshold(prof, 100.0, gyro_arw_radps_rthz)
        bends = gyro_bend_angles(bends, prof, sol, t, dth, k_floor=k_floor)
        gyro_angle = np.array(bends["angle_rad"], float)
        rng = math.radians(float(ds.gyro.get("range_deg_s", math.inf))) if ds is not None else math.inf
        if math.isfinite(rng):
            rate = np.abs(dth[1:]) / np.maximum(np.diff(t), 1e-12)[:, None]
            clip_t = t[1:][(rate >= 0.98 * rng).any(axis=1)]
            if clipped_pitch:
                bends = clipped_bend_pitch(bends, prof, sol, t, dth, dv, clip_t, k_floor=k_floor)
        if math.isfinite(rng):
            bends = _clipped_fittings(bends, gyro_angle, prof, clip_t, ds.gyro, elbow_angles_deg, notes)
    return bends, prof


_BLOCK = 65536


def _rodrigues(rv):
    """Rotation matrices (N, 3, 3) of rotation vectors rv (N, 3)."""
    ang = np.linalg.norm(rv, axis=1)
    ax = rv / np.maximum(ang, 1e-300)[:, None]
    s_, c_ = np.sin(ang)[:, None, None], (1 - np.cos(ang))[:, None, None]
    kx = np.zeros((len(ang), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -ax[:, 2], ax[:, 1], -ax[:, 0]
    kx[:, 1, 0], kx[:, 2, 0], kx[:, 2, 1] = ax[:, 2], -ax[:, 1], ax[:, 0]
    return np.eye(3) + s_ * kx + c_ * (kx @ kx)


def gyro_attitude_table(solution_table, imu_t, dtheta) -> dict:
    """The solution table with heading and pitch replaced by the gyros' own: the IMU increments summed
    between the solution's epochs (the run's median filter gyro bias and the Earth rate removed) and
    chained from the solution's first attitude. Its drift (the bias error, ~0.02 deg/s after a 10 s
    static segment of a 3 deg/sqrt(h) gyro) bends the tangent by ~3e-4 rad/m at 1 m/s, 30 times under the
    detection threshold; what it is free of are the filter's corrections at a stretch where the filter
    goes wrong (the NHC, pendulum and odometer rows do not hold in tight vertical elbows)."""
    from navcore.rotations import dcm_from_quat, euler_from_dcm

    sol = solution_table
    ts = np.asarray(sol["time_s"], float)
    imu_t = np.asarray(imu_t, float)
    cum = np.vstack([np.zeros(3), np.cumsum(np.asarray(dtheta, float), axis=0)])
    ce = np.stack([np.interp(ts, np.r_[imu_t[0] - 1e-9, imu_t], cum[:, j]) for j in range(3)], 1)
    dth = np.diff(ce, axis=0)
    dt = np.diff(ts)[:, None]
    if "gyro_bias_x_radps" in sol:
        dth -= np.array([np.median(np.asarray(sol[f"gyro_bias_{a}_radps"], float)) for a in "xyz"]) * dt
    q = np.stack([np.asarray(sol[c], float) for c in ("q_x", "q_y", "q_z", "q_w")], 1)
    c_nb = dcm_from_quat(q / np.linalg.norm(q, axis=1, keepdims=True))
    dth -= np.einsum("kji,kj->ki", c_nb[:-1], geo.earth_rate_n(np.asarray(sol["lat_rad"], float)[:-1])) * dt
    roll, pitch, heading = (np.empty(len(ts)) for _ in range(3))
    r = c_nb[0]
    roll[0], pitch[0], heading[0] = euler_from_dcm(r)
    for b0 in range(0, len(dth), _BLOCK):          # blocks: a 10 km line's 1e6 epochs in bounded memory
        inc = _rodrigues(dth[b0:b0 + _BLOCK])
        out_c = np.empty((len(inc), 3, 3))
        for i in range(len(inc)):
            r = r @ inc[i]
            out_c[i] = r
        roll[b0 + 1:b0 + 1 + len(inc)], pitch[b0 + 1:b0 + 1 + len(inc)], heading[b0 + 1:b0 + 1 + len(inc)] = \
            euler_from_dcm(out_c)
    return dict(sol, roll_rad=roll, pitch_rad=pitch, heading_rad=heading)
