"""Joint lengths (issue 16): the odometer distance between consecutive detected girth welds against a
reference length, giving the odometer scale and the slips (distance the wheel lost inside a joint).

Reference (``joint_references``):
  * a pipe tally (``read_pipe_tally``: CSV of joint lengths in line order, docs/estimator-io.md), aligned
    to the detected joints by the shift of the tally that best matches the measured lengths, or
  * the nominal joint length: given (``nominal_m``, from the pipeline spec) or learned from the run, the
    most populated +- ``MODE_REL_HALF`` window of the measured lengths (the run's typical joint; it then
    carries the odometer scale with it, which is not observable without a given length).
Spread (no score involved):
  * nominal: ``JOINT_SIGMA_M``, the construction tolerance of a joint cut to the specified length;
  * tally: ``TALLY_SIGMA_M`` (a tape measurement) unless the tally's ``sigma_m`` column gives it;
  * plus the weld location's own scatter, twice (a joint has two welds): half the robust spread
    (1.4826 MAD) of the cup-pair spacings (each weld is the mean of two shocks: sigma_pair = sqrt(2)
    sigma_shock, sigma_weld = sigma_shock / sqrt(2) = sigma_pair / 2).
Joints: between consecutive tally welds (``estimator.welds``, ``in_tally``). A measured length over
``MISSED_FRAC`` references is that many joints (a weld not detected); a joint shorter than
``EXTRA_FRAC`` of the reference *and* of the typical joint time is merged with the next one (a false
weld; a slip shortens the distance, not the time).
Odometer scale: median over the joints within ``SCALE_PRIOR`` of their reference of measured /
reference - 1 (0 by construction with a learned nominal). Slips: a joint whose deficit reference x (1 + scale) - measured exceeds ``SLIP_SIGMA`` of
its sigma (over-reads the other way: negative distance lost), unless the next joint is off by the
opposite amount (their sum within SLIP_SIGMA: the weld between them is misplaced). Confidence 1 - exp(-(deficit/sigma)^2/2).
Per joint, ``odometer_factor`` is the joint's mean correction, reference x (1 + scale) / measured for a
slip joint, 1 / (1 + scale) otherwise; ``corrected_speed`` (what the joint_length observation uses,
estimator/observations/joint_length.py) puts a slip joint's deficit where the wheel read slower than
the joint's mean speed (reference / joint time), in proportion to how much slower: a wheel stalled
over part of a joint gets its lost distance back there, a joint slipping throughout is rescaled.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from navcore.errors import InputError

__all__ = ["JOINT_SIGMA_M", "TALLY_SIGMA_M", "SLIP_SIGMA", "read_pipe_tally", "joint_table", "slips_table",
           "corrected_speed", "rejection_slips", "merge_slips", "SLIP_COLUMNS", "JOINT_COLUMNS"]

JOINT_SIGMA_M = 0.0125      # nominal joint length: +- 25 mm construction tolerance taken as 2 sigma (pipe
                            # cut to the specified length: end bevel re-cut and the 1.6 +- 0.8 mm root
                            # opening of API 1104 at each girth weld)
TALLY_SIGMA_M = 0.005       # a tally entry: a tape measurement of the joint, +- 10 mm as 2 sigma
SLIP_SIGMA = 4.0            # a joint's deficit over 4 sigma is a slip (Gaussian false alarm 3e-5 per joint)
SCALE_PRIOR = 0.03          # odometer scale errors beyond 3 % are not believed (3 x the filter's 1 % prior
                            # odo_scale_sigma: a wheel radius worn or mis-set by 1.5 mm of 50 mm)
MODE_REL_HALF = 0.01        # learned nominal: the most populated +- 1 % window of the measured lengths
MISSED_FRAC = 1.5           # a measured joint over 1.5 references spans round(measured / reference) joints
EXTRA_FRAC = 0.5            # shorter than half a reference in distance and in time: a false weld, merged
MIN_JOINTS = 3              # fewer joints: no learned nominal, no slips

JOINT_COLUMNS = ("joint_id", "t_start_s", "t_end_s", "distance_start_m", "distance_end_m", "measured_m",
                 "n_joints", "reference_m", "sigma_m", "deficit_m", "odometer_factor", "slip")
SLIP_COLUMNS = ("slip_id", "t_start_s", "t_end_s", "distance_start_m", "distance_end_m", "distance_lost_m",
                "confidence", "sigma_m")


def read_pipe_tally(path) -> dict:
    """A pipe tally CSV: a header row with ``length_m`` (required, joint lengths in line order from the
    launcher), optionally ``joint_id`` and ``sigma_m``; '#' lines are comments. Returns length_m, sigma_m."""
    p = Path(path)
    try:
        lines = [ln for ln in p.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError as e:
        raise InputError(f"cannot read the pipe tally ({e.strerror})", path=p) from None
    rows = list(csv.DictReader(lines))
    if not rows or "length_m" not in rows[0]:
        raise InputError("expected a CSV with a header row naming a length_m column", path=p, field="length_m")
    out = {"length_m": [], "sigma_m": []}
    for i, r in enumerate(rows):
        for k in ("length_m", "sigma_m"):
            v = r.get(k)
            if k == "sigma_m" and (v is None or v.strip() == ""):
                out[k].append(TALLY_SIGMA_M)
                continue
            try:
                x = float(v)
            except (TypeError, ValueError):
                raise InputError(f"row {i + 1}: expected a number, got {v!r}", path=p, field=k) from None
            if not (math.isfinite(x) and x > 0):
                raise InputError(f"row {i + 1}: expected a positive length, got {v}", path=p, field=k)
            out[k].append(x)
    return {k: np.asarray(v, float) for k, v in out.items()}


def _learned_nominal(lm: np.ndarray) -> float:
    s = np.sort(lm[lm > 0])
    if s.size < MIN_JOINTS:
        return float("nan")
    hi = np.searchsorted(s, s * (1 + 2 * MODE_REL_HALF), side="right")
    i = int(np.argmax(hi - np.arange(s.size)))
    return float(np.median(s[i:hi[i]]))


def _weld_sigma(welds: dict) -> float:
    sp = np.asarray(welds.get("pair_spacing_m", []), float)
    sp = sp[np.isfinite(sp)]
    if sp.size:         # pairs the odometer timed (not stalled in a slip): within 20 % of their median
        sp = sp[np.abs(sp - np.median(sp)) <= 0.2 * np.median(sp)]
    if sp.size < MIN_JOINTS:
        return 0.01           # no pairs to learn from: 1 cm (the tally's measured weld location scatter)
    return max(0.5 * 1.4826 * float(np.median(np.abs(sp - np.median(sp)))), 1e-3)


def _segments(t: np.ndarray, d: np.ndarray, ref_len: float) -> list:
    """Joints as (first weld, last weld) index pairs: false welds (short in distance and time) merged."""
    if len(t) < 2:
        return []
    dt = np.diff(t)
    t_typ = float(np.median(dt))
    out, i = [], 0
    while i < len(t) - 1:
        j = i + 1
        while (j < len(t) - 1 and math.isfinite(ref_len) and d[j] - d[i] < EXTRA_FRAC * ref_len
               and t[j] - t[i] < EXTRA_FRAC * t_typ):
            j += 1
        out.append((i, j))
        i = j
    return out


def _tally_reference(lm: np.ndarray, tally: dict) -> tuple:
    """(reference length, sigma) per measured joint: the tally shifted to best match (median relative
    difference over the overlap) and walked in order (a joint of two tally joints when closer to their sum)."""
    L, S = tally["length_m"], tally["sigma_m"]
    best = None
    for shift in range(len(L)):
        n = min(len(lm), len(L) - shift)
        if n < 1:
            break
        e = float(np.median(np.abs(lm[:n] / L[shift:shift + n] - np.median(lm[:n] / L[shift:shift + n]))))
        if best is None or e < best[0] - 1e-12:
            best = (e, shift)
    k = best[1] if best else 0
    ref, sig, n_j = np.full(len(lm), np.nan), np.full(len(lm), np.nan), np.ones(len(lm), np.int64)
    for j, m in enumerate(lm):
        if k >= len(L):
            break
        one, two = L[k], (L[k] + L[k + 1] if k + 1 < len(L) else np.inf)
        if abs(m - two) < abs(m - one):
            ref[j], sig[j], n_j[j] = two, math.hypot(S[k], S[k + 1]), 2
            k += 2
        else:
            ref[j], sig[j] = one, S[k]
            k += 1
    return ref, sig, n_j


def joint_table(welds: dict, *, tally: dict | None = None, nominal_m: float | None = None) -> dict:
    """Joints between consecutive tally welds with their reference, deficit and odometer factor
    (``JOINT_COLUMNS``), plus ``info`` (reference source, nominal, odometer scale, weld sigma)."""
    keep = np.asarray(welds.get("in_tally", np.ones(len(welds.get("time_s", [])), bool)), bool)
    t = np.asarray(welds.get("time_s", []), float)[keep]
    d = np.asarray(welds.get("distance_m", []), float)[keep]
    sw = _weld_sigma({k: np.asarray(v)[keep] for k, v in welds.items() if k == "pair_spacing_m"})
    lm_all = np.diff(d) if len(d) > 1 else np.zeros(0)
    src = "tally" if tally is not None else ("nominal (given)" if nominal_m else "nominal (learned)")
    nominal = float(nominal_m) if nominal_m else (float(np.median(tally["length_m"])) if tally is not None
                                                   else _learned_nominal(lm_all))
    info = {"reference": src, "nominal_m": nominal, "weld_sigma_m": sw, "odometer_scale_error": 0.0}
    seg = (_segments(t, d, nominal) if math.isfinite(nominal) and (len(lm_all) >= MIN_JOINTS or nominal_m or tally is not None)
           else [])
    if not seg:
        return {**{k: np.zeros(0) for k in JOINT_COLUMNS}, "info": {**info, "n_joints": 0}}
    i0, i1 = np.array(seg).T
    lm = d[i1] - d[i0]
    if tally is not None:
        ref, sig, n_j = _tally_reference(lm, tally)
    else:
        n_j = np.where(lm > MISSED_FRAC * nominal, np.maximum(1, np.round(lm / nominal)), 1).astype(np.int64)
        ref, sig = n_j * nominal, np.sqrt(n_j) * JOINT_SIGMA_M
    sig = np.sqrt(sig ** 2 + 2.0 * sw ** 2)
    ok = np.isfinite(ref)
    scale = 0.0
    if tally is not None or nominal_m:
        # the scale: median of measured / reference over the joints within SCALE_PRIOR of the reference
        # (a slipping joint is not a scale: in a short run most joints may slip); 0 if none
        r = lm[ok] / ref[ok]
        quiet = np.abs(r - 1.0) <= SCALE_PRIOR
        scale = float(np.median(r[quiet])) - 1.0 if quiet.any() else 0.0
    deficit = ref * (1 + scale) - lm
    slip = ok & (np.abs(deficit) > SLIP_SIGMA * sig)
    # two neighbouring joints off by opposite amounts that cancel: their common weld is misplaced, not a slip
    for k in range(len(slip) - 1):
        if (slip[k] and slip[k + 1] and deficit[k] * deficit[k + 1] < 0
                and abs(deficit[k] + deficit[k + 1]) <= SLIP_SIGMA * math.hypot(sig[k], sig[k + 1])):
            slip[k] = slip[k + 1] = False
    factor = np.where(slip, ref * (1 + scale) / np.maximum(lm, 1e-3), 1.0) / (1 + scale)
    info.update(odometer_scale_error=scale, n_joints=int(len(seg)), n_slip_joints=int(slip.sum()))
    return {"joint_id": np.arange(len(seg), dtype=np.int64), "t_start_s": t[i0], "t_end_s": t[i1],
            "distance_start_m": d[i0], "distance_end_m": d[i1], "measured_m": lm, "n_joints": n_j,
            "reference_m": ref, "sigma_m": sig, "deficit_m": deficit, "odometer_factor": factor,
            "slip": slip, "info": info}


def corrected_speed(jt: dict, t_ep: np.ndarray, v: np.ndarray) -> tuple:
    """(odometer speed over the interval ending at each epoch with each slip joint's deficit put back,
    inside a joint) -- see the module docstring; v: the odometer speed per epoch (interval ending there)."""
    t_ep, v = np.asarray(t_ep, float), np.asarray(v, float)
    scale = float(jt.get("info", {}).get("odometer_scale_error", 0.0))
    out = v / (1.0 + scale)
    inside = np.zeros(len(t_ep), bool)
    dt = np.r_[0.0, np.diff(t_ep)]
    a_all, b_all = np.asarray(jt["t_start_s"], float), np.asarray(jt["t_end_s"], float)
    lo, hi = np.searchsorted(t_ep, a_all, side="right"), np.searchsorted(t_ep, b_all, side="right")
    for j in range(len(a_all)):
        sl = slice(lo[j], hi[j])                 # epochs whose interval ends in (t_start, t_end]
        inside[sl] = True
        if not jt["slip"][j] or hi[j] <= lo[j]:
            continue
        target = jt["reference_m"][j] * (1.0 + scale)          # in odometer units
        D = target - float(np.sum(v[sl] * dt[sl]))
        u = target / max(b_all[j] - a_all[j], 1e-9)
        w = np.maximum(0.0, np.sign(D) * (u - v[sl]))
        wsum = float(np.sum(w * dt[sl]))
        if wsum <= 0:
            w, wsum = np.ones(hi[j] - lo[j]), float(np.sum(dt[sl]))
        out[sl] = (v[sl] + D * w / wsum) / (1.0 + scale)
    return out, inside


def slips_table(joints: dict) -> dict:
    """The slips (``slips.parquet``): joints whose odometer distance fell short of (or over-read) the
    reference, adjacent slip joints merged (a slip across a weld loses distance in both)."""
    s = np.asarray(joints.get("slip", []), bool)
    rows = []
    k = 0
    while k < len(s):
        if not s[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(s) and s[j + 1] and np.sign(joints["deficit_m"][j + 1]) == np.sign(joints["deficit_m"][k]):
            j += 1
        lost = float(np.sum(joints["deficit_m"][k:j + 1]))
        sig = float(np.sqrt(np.sum(joints["sigma_m"][k:j + 1] ** 2)))
        rows.append((float(joints["t_start_s"][k]), float(joints["t_end_s"][j]), float(joints["distance_start_m"][k]),
                     float(joints["distance_end_m"][j]), lost, 1.0 - math.exp(-0.5 * (lost / sig) ** 2), sig))
        k = j + 1
    a = np.array(rows, float).reshape(-1, len(SLIP_COLUMNS) - 1)
    out = {"slip_id": np.arange(len(rows), dtype=np.int64)}
    for i, c in enumerate(SLIP_COLUMNS[1:]):
        out[c] = a[:, i]
    return out


REJECT_GAP_S = 0.5          # odometer rejections closer than this are one stretch (the gate flickers in a slip)


def rejection_slips(t_ep, speed_mps, sigma_speed_mps, t_odo, d_odo, rejected, joints: dict, *, min_m: float = 0.0) -> dict:
    """Slips from the aided filter's odometer rejections (the estimator's own slip detection: the
    gate's slip side) where the joint lengths do not tell: stretches of rejected epochs (gaps below
    REJECT_GAP_S merged), except those inside one joint without a slip (contradicted by its length)
    and those overlapping a slip joint (reported from the joint); distance lost = the filter's distance (integral of its speed) minus the odometer's over the
    stretch, sigma = the filter's mean speed sigma x the stretch's duration. Rows as ``slips_table``
    (those losing more than ``min_m``)."""
    t_ep, rej = np.asarray(t_ep, float), np.asarray(rejected, bool)
    a_j, b_j = np.asarray(joints.get("t_start_s", []), float), np.asarray(joints.get("t_end_s", []), float)
    slip_j = np.asarray(joints.get("slip", np.zeros(a_j.size, bool)), bool)
    idx = np.flatnonzero(rej)
    rows = []
    if idx.size:
        dt = float(np.median(np.diff(t_ep))) if len(t_ep) > 1 else 0.01
        gap = max(1, int(round(REJECT_GAP_S / dt)))
        for r in np.split(idx, np.flatnonzero(np.diff(idx) > gap) + 1):
            k0, k1 = max(int(r[0]) - 1, 0), int(r[-1])
            ta, tb = float(t_ep[k0]), float(t_ep[k1])
            sl = slice(k0, k1 + 1)
            ins = float(np.trapezoid(speed_mps[sl], t_ep[sl])) if k1 > k0 else 0.0
            da, db = np.interp([ta, tb], t_odo, d_odo)
            lost = ins - float(db - da)
            sig = max(float(np.mean(sigma_speed_mps[sl])) * (tb - ta), 1e-3)
            # a joint length is the stronger evidence: a stretch inside one joint that is not a slip joint
            # is contradicted, one overlapping a slip joint is that joint's slip (reported from the joint)
            inside_quiet = np.any((a_j <= ta) & (b_j >= tb) & ~slip_j)
            on_slip_joint = np.any((a_j <= tb) & (b_j >= ta) & slip_j)
            if lost > min_m and not inside_quiet and not on_slip_joint:
                rows.append((ta, tb, float(da), float(db), lost, 1.0 - math.exp(-0.5 * (lost / sig) ** 2), sig))
    a = np.array(rows, float).reshape(-1, len(SLIP_COLUMNS) - 1)
    out = {"slip_id": np.arange(len(rows), dtype=np.int64)}
    for i, c in enumerate(SLIP_COLUMNS[1:]):
        out[c] = a[:, i]
    return out


def merge_slips(*tables) -> dict:
    """Slip tables concatenated in start-time order (slip_id renumbered)."""
    cols = SLIP_COLUMNS[1:]
    cat = {c: np.concatenate([np.asarray(t[c], float) for t in tables]) for c in cols}
    order = np.argsort(cat["t_start_s"], kind="stable")
    return {"slip_id": np.arange(order.size, dtype=np.int64), **{c: cat[c][order] for c in cols}}
