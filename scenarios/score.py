"""Scoring a navigation solution against the twin's truth.

All metrics are computed on a common time base: the truth is interpolated at the solution's
times (positions through the local ENU frame at the launch point, attitude by nearest-sample
slerp-free DCM comparison at matching times). Distances are *true* distance travelled
(truth ``arclength_m``), so "error vs distance" means error against true chainage.

Definitions (score.json keys, one block per solution kind: ``filter``, ``smoother``, ``unaided``):

- ``horizontal_error_{rms,max,p95}_m`` / ``vertical_error_*``: horizontal (E,N) and vertical
  position error over the whole run.
- ``deviation_per_12m_{max,rms}_m``: the seed's figure. The run is cut into consecutive 12 m
  stretches of true distance; for each, the horizontal distance between the estimated and the true
  displacement vectors over that stretch.
- ``endpoint_error_pct_of_distance``: horizontal end-point error / total true distance x 100.
- ``along_track_error_{rms,max}_m`` / ``cross_track_error_*``: the horizontal error resolved along
  and across the true direction of travel.
- ``attitude_error_{rms,max}_deg`` (total rotation angle), ``tilt_error_{rms,max}_deg`` (roll and
  pitch only: angle between the estimated and true vertical), ``heading_error_rms_deg``,
  ``velocity_error_{rms,max}_mps`` (3D).
- ``marker_error_*``: error at marker passes, and the maximum error between consecutive markers
  as a fraction of marker spacing (when the truth has markers).
- ``consistency_*``: RMS of error / predicted sigma per axis group (1 = consistent).
"""
from __future__ import annotations

import math

import numpy as np

from navcore import geodesy as gd
from navcore import rotations as rot


def _interp(t_src, y, t):
    y = np.asarray(y, float)
    if y.ndim == 1:
        return np.interp(t, t_src, y)
    return np.stack([np.interp(t, t_src, y[:, i]) for i in range(y.shape[1])], axis=1)


def _enu(lat, lon, h, origin):
    return gd.geodetic_to_enu(lat, lon, h, *origin)


def origin_of(truth: dict):
    """The launch point (first truth sample) as (lat, lon, h): the origin of every ENU comparison."""
    return truth["lat_rad"][0], truth["lon_rad"][0], truth["height_m"][0]


def enu_of(tab: dict, origin):
    """ENU positions (N, 3) of a table with lat_rad/lon_rad/height_m, in the frame at ``origin``."""
    return _enu(np.asarray(tab["lat_rad"]), np.asarray(tab["lon_rad"]), np.asarray(tab["height_m"]), origin)


def path_length_m(tab: dict, origin) -> np.ndarray:
    """Cumulative 3D path length along a table's positions (0 at the first row)."""
    p = enu_of(tab, origin)
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]


def attitude_error_n(c_est, c_true):
    """Small-angle attitude error in nav axes (N, 3) from C_est C_true^T."""
    d = np.einsum("nij,nkj->nik", c_est, c_true)
    return np.stack([d[:, 2, 1] - d[:, 1, 2], d[:, 0, 2] - d[:, 2, 0], d[:, 1, 0] - d[:, 0, 1]], axis=1) / 2


def _stats(x, prefix, unit):
    x = np.abs(np.asarray(x, float))
    if x.size == 0:
        return {}
    return {f"{prefix}_rms_{unit}": float(np.sqrt(np.mean(x**2))), f"{prefix}_max_{unit}": float(np.max(x)),
            f"{prefix}_p95_{unit}": float(np.percentile(x, 95))}


def align(truth: dict, sol: dict):
    """Truth interpolated at the solution times inside the truth span. Returns (mask, truth_at_sol)."""
    ts, tt = np.asarray(sol["time_s"], float), np.asarray(truth["time_s"], float)
    m = (ts >= tt[0]) & (ts <= tt[-1])
    t = ts[m]
    out = {"time_s": t}
    for k in ("lat_rad", "lon_rad", "height_m", "vel_e_mps", "vel_n_mps", "vel_u_mps", "arclength_m",
              "roll_rad", "pitch_rad"):
        out[k] = np.interp(t, tt, truth[k])
    # heading via unwrapped interpolation
    out["heading_rad"] = np.mod(np.interp(t, tt, np.unwrap(truth["heading_rad"])), 2 * np.pi)
    # distance travelled: cumulative path length of truth positions
    if "distance_m" in truth:
        out["distance_m"] = np.interp(t, tt, truth["distance_m"])
    else:
        out["distance_m"] = np.interp(t, tt, path_length_m(truth, origin_of(truth)))
    return m, out


def score_solution(truth: dict, sol: dict, *, markers: dict | None = None, stretch_m: float = 12.0) -> dict:
    m, tr = align(truth, sol)
    if m.sum() < 2:
        raise ValueError("solution and truth do not overlap in time")
    s = {k: np.asarray(v)[m] for k, v in sol.items() if np.ndim(v) == 1 and len(v) == len(m)}
    origin = origin_of(truth)
    pe = _enu(s["lat_rad"], s["lon_rad"], s["height_m"], origin)
    pt = _enu(tr["lat_rad"], tr["lon_rad"], tr["height_m"], origin)
    err = pe - pt
    herr = np.hypot(err[:, 0], err[:, 1])
    verr = err[:, 2]
    out = {}
    out.update(_stats(herr, "horizontal_error", "m"))
    out.update(_stats(verr, "vertical_error", "m"))

    dist = tr["distance_m"]
    total = float(dist[-1] - dist[0])
    out["distance_travelled_m"] = total
    out["endpoint_error_m"] = float(herr[-1])
    out["endpoint_error_pct_of_distance"] = float(100.0 * herr[-1] / total) if total > 0 else float("nan")

    # seed's per-12 m deviation: displacement over each consecutive stretch of true distance
    edges = np.arange(dist[0], dist[-1] + 1e-9, stretch_m)
    if len(edges) >= 2:
        du, iu = np.unique(dist, return_index=True)   # stationary spans collapse to one sample
        de = np.diff(_interp(du, pe[iu, :2], edges), axis=0)
        dt_ = np.diff(_interp(du, pt[iu, :2], edges), axis=0)
        dev = np.linalg.norm(de - dt_, axis=1)
        out["deviation_per_12m_max_m"] = float(dev.max())
        out["deviation_per_12m_rms_m"] = float(np.sqrt(np.mean(dev**2)))
        out["deviation_per_12m_count"] = int(dev.size)
    else:
        out["deviation_per_12m_max_m"] = out["deviation_per_12m_rms_m"] = float("nan")
        out["deviation_per_12m_count"] = 0

    # along / cross track, resolved along the true horizontal direction of travel
    vt = np.stack([tr["vel_e_mps"], tr["vel_n_mps"]], axis=1)
    sp = np.linalg.norm(vt, axis=1)
    moving = sp > 0.05
    if moving.any():
        u = vt[moving] / sp[moving, None]
        e2 = err[moving, :2]
        along = np.sum(e2 * u, axis=1)
        cross = u[:, 0] * e2[:, 1] - u[:, 1] * e2[:, 0]
        out.update({k: v for k, v in _stats(along, "along_track_error", "m").items() if "p95" not in k})
        out.update({k: v for k, v in _stats(cross, "cross_track_error", "m").items() if "p95" not in k})

    # attitude / velocity
    ce = rot.dcm_from_euler(s["roll_rad"], s["pitch_rad"], s["heading_rad"])
    ct = rot.dcm_from_euler(tr["roll_rad"], tr["pitch_rad"], tr["heading_rad"])
    att = np.rad2deg(rot.angle_between_dcm(ce, ct))
    out["attitude_error_rms_deg"] = float(np.sqrt(np.mean(att**2)))
    out["attitude_error_max_deg"] = float(att.max())
    # tilt: angle between the estimated and the true local vertical seen in body axes (roll/pitch only)
    ze, zt = ce[:, 2, :], ct[:, 2, :]
    tilt = np.rad2deg(np.arccos(np.clip(np.sum(ze * zt, axis=1), -1.0, 1.0)))
    out["tilt_error_rms_deg"] = float(np.sqrt(np.mean(tilt**2)))
    out["tilt_error_max_deg"] = float(tilt.max())
    hd = np.rad2deg(rot.wrap_pi(s["heading_rad"] - tr["heading_rad"]))
    out["heading_error_rms_deg"] = float(np.sqrt(np.mean(hd**2)))
    ve = np.stack([s["vel_e_mps"] - tr["vel_e_mps"], s["vel_n_mps"] - tr["vel_n_mps"],
                   s["vel_u_mps"] - tr["vel_u_mps"]], axis=1)
    vn = np.linalg.norm(ve, axis=1)
    out["velocity_error_rms_mps"] = float(np.sqrt(np.mean(vn**2)))
    out["velocity_error_max_mps"] = float(vn.max())

    # consistency: error / predicted sigma
    if "sigma_e_m" in s and np.any(np.asarray(s["sigma_e_m"]) > 0):
        def nrm(e, sg):
            sg = np.maximum(np.asarray(sg, float), 1e-12)
            return float(np.sqrt(np.mean((e / sg) ** 2)))
        out["consistency_position"] = nrm(np.concatenate([err[:, 0], err[:, 1], err[:, 2]]),
                                          np.concatenate([s["sigma_e_m"], s["sigma_n_m"], s["sigma_u_m"]]))
        out["consistency_velocity"] = nrm(ve.T.ravel(), np.concatenate(
            [s["sigma_vel_e_mps"], s["sigma_vel_n_mps"], s["sigma_vel_u_mps"]]))
        phi = attitude_error_n(ce, ct)
        out["consistency_attitude"] = nrm(phi.T.ravel(), np.concatenate(
            [s["sigma_roll_rad"], s["sigma_pitch_rad"], s["sigma_heading_rad"]]))
        # fraction of horizontal errors within the filter's 3-sigma horizontal band
        sh = np.hypot(s["sigma_e_m"], s["sigma_n_m"])
        out["horizontal_within_3sigma_fraction"] = float(np.mean(herr <= 3 * np.maximum(sh, 1e-12)))

    # markers
    if markers is not None and len(markers.get("time_s", [])) >= 1:
        tm = np.asarray(markers["time_s"], float)
        ok = (tm >= s["time_s"][0]) & (tm <= s["time_s"][-1])
        if ok.any():
            hm = np.interp(tm[ok], s["time_s"], herr)
            out["marker_error_max_m"] = float(hm.max())
            out["marker_error_rms_m"] = float(np.sqrt(np.mean(hm**2)))
            dm = np.interp(tm[ok], s["time_s"], dist)
            if dm.size >= 2:
                spacing = np.diff(dm)
                fr = []
                for a, b, sp_ in zip(tm[ok][:-1], tm[ok][1:], spacing):
                    sel = (s["time_s"] >= a) & (s["time_s"] <= b)
                    if sel.any() and sp_ > 0:
                        fr.append(herr[sel].max() / sp_)
                        out.setdefault("_between", []).extend((herr[sel] / sp_).tolist())
                if fr:
                    btw = np.asarray(out.pop("_between"))
                    out["between_marker_error_max_fraction_of_spacing"] = float(max(fr))
                    out["between_marker_error_p95_fraction_of_spacing"] = float(np.percentile(btw, 95))
                    out["marker_spacing_mean_m"] = float(np.mean(spacing))
    return out


def error_vs_distance(truth: dict, sol: dict) -> dict:
    """Arrays for plots: true distance, horizontal and vertical error, horizontal 1-sigma."""
    m, tr = align(truth, sol)
    origin = origin_of(truth)
    pe = _enu(np.asarray(sol["lat_rad"])[m], np.asarray(sol["lon_rad"])[m], np.asarray(sol["height_m"])[m], origin)
    pt = _enu(tr["lat_rad"], tr["lon_rad"], tr["height_m"], origin)
    err = pe - pt
    out = {"distance_m": tr["distance_m"], "time_s": tr["time_s"], "horizontal_m": np.hypot(err[:, 0], err[:, 1]),
           "vertical_m": err[:, 2], "est_enu": pe, "true_enu": pt}
    if "sigma_e_m" in sol:
        out["sigma_h_m"] = np.hypot(np.asarray(sol["sigma_e_m"])[m], np.asarray(sol["sigma_n_m"])[m])
    return out


# Bends scored (issue 16): a labelled bend of at least BEND_MIN_ANGLE_DEG must be found (recall); a
# detected bend must match a labelled bend (precision), but one matched to a labelled bend below it (the
# family's 1-3 deg field bends, under the 3 deg floor) counts neither way. Match: midpoints within
# half the labelled bend's length + 2 m, nearest first. Angle error: |found| - |true| angle; location
# error: the distance between the midpoints in chainage. With ``s_passed`` (the truth's arclength span) a
# labelled bend the pig did not pass whole (the seed track's last bend runs to the line's end, 1.2 m past
# where the pig stopped) counts neither way either.
BEND_MIN_ANGLE_DEG = 3.0


def score_bends(true_bends: dict, found: dict, *, tol_m: float | None = None,
                min_angle_deg: float = BEND_MIN_ANGLE_DEG, s_passed: tuple | None = None) -> dict:
    """Match detected bends to labelled bends by their midpoints (see BEND_MIN_ANGLE_DEG above)."""
    n_all = len(true_bends.get("bend_id", []))
    n_found_all = len(found.get("bend_id", [])) if found else 0
    if n_all == 0 and n_found_all == 0:
        return {"bend_precision": float("nan"), "bend_recall": float("nan"), "bends_true": 0, "bends_found": 0}
    tc = 0.5 * (np.asarray(true_bends["s_start_m"], float) + np.asarray(true_bends["s_end_m"], float))
    tl = np.asarray(true_bends["s_end_m"], float) - np.asarray(true_bends["s_start_m"], float)
    scored = np.degrees(np.abs(np.asarray(true_bends["angle_rad"], float))) >= min_angle_deg - 1e-9
    if s_passed is not None:
        scored &= (tc - 0.5 * tl >= s_passed[0]) & (tc + 0.5 * tl <= s_passed[1])
    used = np.zeros(n_all, bool)
    matches = []
    n_dont_care = 0
    if n_found_all:
        fc = 0.5 * (np.asarray(found["s_start_m"], float) + np.asarray(found["s_end_m"], float))
        for j in np.argsort(fc):
            d = np.abs(tc - fc[j])
            lim = (0.5 * tl + 2.0) if tol_m is None else np.full(n_all, tol_m)
            cand = np.where((d <= lim) & ~used)[0]
            if cand.size:
                i = cand[np.argmin(d[cand])]
                used[i] = True
                if scored[i]:
                    matches.append((i, j, d[i]))
                else:
                    n_dont_care += 1
    n_true, n_found, tp = int(scored.sum()), n_found_all - n_dont_care, len(matches)
    out = {"bends_true": n_true, "bends_found": n_found, "bends_matched": tp, "bends_detected": int(n_found_all),
           "bends_not_scored": int(n_all - n_true), "bend_min_angle_deg": float(min_angle_deg),
           "bend_precision": float(tp / n_found) if n_found else float("nan"),
           "bend_recall": float(tp / n_true) if n_true else float("nan")}
    if matches:
        ae = [abs(float(found["angle_rad"][j])) - abs(float(true_bends["angle_rad"][i])) for i, j, _ in matches]
        out["bend_angle_error_rms_deg"] = float(np.rad2deg(np.sqrt(np.mean(np.square(ae)))))
        out["bend_location_error_rms_m"] = float(np.sqrt(np.mean([d**2 for _, _, d in matches])))
        out["angle_errors_deg"] = [math.degrees(float(a)) for a in ae]
        out["location_errors_m"] = [float(d) for _, _, d in matches]
    return out


def score_slips(true_slips: dict | None, flagged_times: np.ndarray | None, t_span) -> dict:
    """Compare filter-flagged odometer rejections (times) with labelled slip intervals."""
    if true_slips is None or flagged_times is None:
        return {}
    t0s = np.asarray(true_slips.get("t_start_s", []), float)
    t1s = np.asarray(true_slips.get("t_end_s", []), float)
    ft = np.asarray(flagged_times, float)
    in_slip = np.zeros(ft.shape, bool)
    for a, b in zip(t0s, t1s):
        in_slip |= (ft >= a) & (ft <= b)
    detected = [bool(np.any((ft >= a) & (ft <= b))) for a, b in zip(t0s, t1s)]
    return {"slips_true": int(len(t0s)), "slips_detected": int(sum(detected)),
            "slip_recall": float(np.mean(detected)) if len(t0s) else float("nan"),
            "slip_flag_precision": float(np.mean(in_slip)) if ft.size else float("nan"),
            "slip_flags": int(ft.size)}


def score_welds(welds: dict, truth: dict, sol: dict) -> dict:
    """Where a dig crew would look for each girth weld: the solution's position at the time the pig passed
    the weld (truth arclength = the weld's chainage) against the true position there. Welds the pig did not
    reach are left out. Returns the count, the horizontal error RMS / max and the 3D error RMS at the welds."""
    s_w = np.asarray(welds.get("s_m", []), float)
    ts, s_t = np.asarray(truth["time_s"], float), np.asarray(truth["arclength_m"], float)
    s_mono = np.maximum.accumulate(s_t)
    tsol = np.asarray(sol["time_s"], float)
    keep = (s_w >= s_mono[0]) & (s_w <= s_mono[-1])
    s_w = s_w[keep]
    if s_w.size == 0 or tsol.size < 2:
        return {"welds_passed": 0}
    i = np.clip(np.searchsorted(s_mono, s_w), 0, len(ts) - 1)
    t_w = ts[i]
    t_w = t_w[(t_w >= tsol[0]) & (t_w <= tsol[-1])]
    if t_w.size == 0:
        return {"welds_passed": 0}
    org = origin_of(truth)
    pt = _enu(*(np.interp(t_w, ts, np.asarray(truth[k], float)) for k in ("lat_rad", "lon_rad", "height_m")), org)
    pe = _enu(*(np.interp(t_w, tsol, np.asarray(sol[k], float)) for k in ("lat_rad", "lon_rad", "height_m")), org)
    e = pe - pt
    h = np.hypot(e[:, 0], e[:, 1])
    return {"welds_passed": int(t_w.size), "weld_horizontal_error_rms_m": float(np.sqrt(np.mean(h ** 2))),
            "weld_horizontal_error_max_m": float(np.max(h)),
            "weld_error_3d_rms_m": float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))}


# ----------------------------------------------------------------------------- weld tally and joint slips (issue 16)
WELD_MATCH_TOL_M = 1.0      # a detected weld matches a labelled one within 1 m of true chainage (joints >= 6 m)
SLIP_MIN_M = 0.2            # the "slips longer than 0.2 m"


def score_weld_detection(true_welds: dict, found: dict, truth: dict, *, tol_m: float = WELD_MATCH_TOL_M) -> dict:
    """The weld tally (``welds.parquet`` of ``estimator.welds.detect_welds``) against the labelled welds.

    Only labelled welds the pig centre passed (truth arclength from its start to its end) count. A detected
    weld is placed on the line by the truth: its true chainage is the truth arclength at its ``time_s`` (so the
    location error is the detector's, not the odometer's). Detected and labelled welds are matched one to one,
    nearest first, within ``tol_m``. weld_recall = matched / labelled passed, weld_precision = matched /
    detected, weld_location_error_{rms,max}_m over the matches (true chainage at the detection time minus the
    weld's chainage), weld_distance_error_rms_m: the tally's odometer distance (+ launch chainage) minus the
    weld's chainage, odometer scale and slips included."""
    s_w = np.asarray(true_welds.get("s_m", []), float)
    ts, s_t = np.asarray(truth["time_s"], float), np.asarray(truth["arclength_m"], float)
    s_w = s_w[(s_w >= s_t.min()) & (s_w <= s_t.max())]
    t_f = np.asarray(found.get("time_s", []), float)
    s_f = np.interp(t_f, ts, s_t)
    n_true, n_found = int(s_w.size), int(t_f.size)
    out = {"welds_true": n_true, "welds_found": n_found}
    if n_true == 0 or n_found == 0:
        return {**out, "welds_matched": 0, "weld_recall": float("nan") if n_true == 0 else 0.0,
                "weld_precision": float("nan") if n_found == 0 else 0.0}
    pairs = sorted((abs(s_f[j] - s_w[i]), i, j) for j in range(n_found)
                   for i in np.flatnonzero(np.abs(s_w - s_f[j]) <= tol_m))
    used_t, used_f, m = set(), set(), []
    for e, i, j in pairs:
        if i not in used_t and j not in used_f:
            used_t.add(i)
            used_f.add(j)
            m.append((i, j))
    out.update({"welds_matched": len(m), "weld_recall": len(m) / n_true, "weld_precision": len(m) / n_found})
    if m:
        i, j = np.array(m).T
        e = s_f[j] - s_w[i]
        out["weld_location_error_rms_m"] = float(np.sqrt(np.mean(e ** 2)))
        out["weld_location_error_max_m"] = float(np.max(np.abs(e)))
        if "distance_m" in found:
            s0 = float(s_t[0])
            ed = np.asarray(found["distance_m"], float)[j] + s0 - s_w[i]
            out["weld_distance_error_rms_m"] = float(np.sqrt(np.mean(ed ** 2)))
    return out


def score_joint_slips(true_slips: dict | None, found: dict | None, *, min_m: float = SLIP_MIN_M) -> dict:
    """Slips found from the joint lengths (``slips.parquet``: t_start_s, t_end_s, distance_lost_m) against the
    odometer's slip labels (labels/odometer_slips.parquet: injected and the twin's own, wheel distance lost
    ``slip_distance_m``; a label nested in another's interval, the twin's lift-off inside its slip, is
    dropped: the same distance). Truth: labelled slips losing more than ``min_m``. Reported: slips losing more than
    ``min_m``. slip_joint_recall = labelled slips whose interval overlaps a reported one / labelled;
    slip_joint_precision = reported slips whose interval overlaps labelled slips losing together more than
    min_m / 2 / reported; slip_lost_error_rms_m: reported minus labelled distance lost over the overlapping
    matches (labelled distances summed over the reported interval)."""
    if true_slips is None or found is None:
        return {}
    a = np.asarray(true_slips.get("t_start_s", []), float)
    b = np.asarray(true_slips.get("t_end_s", []), float)
    lost = np.asarray(true_slips.get("slip_distance_m", []), float)
    # a label inside another label's interval (the twin's lift-off within its slip) is the same lost distance
    inner = ((a[:, None] >= a[None, :]) & (b[:, None] <= b[None, :]) & ~np.eye(a.size, dtype=bool)
             & ((a[:, None] > a[None, :]) | (b[:, None] < b[None, :]) | (np.arange(a.size)[:, None] > np.arange(a.size)[None, :])))
    a, b, lost = a[~inner.any(axis=1)], b[~inner.any(axis=1)], lost[~inner.any(axis=1)]
    fa, fb = np.asarray(found.get("t_start_s", []), float), np.asarray(found.get("t_end_s", []), float)
    fl = np.asarray(found.get("distance_lost_m", []), float)
    keep = fl > min_m
    fa, fb, fl = fa[keep], fb[keep], fl[keep]
    big = lost > min_m
    ov = (a[:, None] <= fb[None, :]) & (b[:, None] >= fa[None, :])          # (labels, found) overlap
    rec = ov[big].any(axis=1) if fa.size else np.zeros(int(big.sum()), bool)
    lab_in = (ov * lost[:, None]).sum(axis=0) if fa.size else np.zeros(0)
    tp = lab_in > 0.5 * min_m
    out = {"slips_true_over_min": int(big.sum()), "slips_reported": int(fa.size), "slip_min_m": min_m,
           "slip_joint_recall": float(rec.mean()) if big.any() else float("nan"),
           "slip_joint_precision": float(tp.mean()) if fa.size else float("nan")}
    if tp.any():
        out["slip_lost_error_rms_m"] = float(np.sqrt(np.mean((fl[tp] - lab_in[tp]) ** 2)))
    return out
