"""Odometer wheel: encoder ticks from the wheel's rolled distance, with slip / lift-off injection.

Per truth interval k the wheel rolls ``d_roll_k = factor_k * d_twin_k`` where ``d_twin_k`` is the
increment of the truth's ``wheel_rolled_m`` (the twin's own slip, lift-off and over-read already
in it: it is the physics wheel's angle x radius) and ``factor_k`` is ``1 - slip_ratio`` inside an
injected slip interval, 0 inside an injected lift-off and 1 elsewhere.

The true distance is the truth's ``wheel_distance_m``: the path length of the wheel's contact point
on the bore wall (twin/truth.py), not the centreline arclength. Injected intervals are placed along the
wheel's contact path by a Poisson process (``slip_rate_per_km``, ``liftoff_rate_per_km``) with
uniform lengths and ratios, from the run's ``odometer.slip`` stream.

The wheel angle is rolled / (nominal radius * (1 + radius error)); the cumulative count is
floor(angle / 2 pi * ticks_per_rev), and the logged distance is count * 2 pi r_nominal / ticks
(what the logger knows). With a non-negative radius error the measured distance therefore never
exceeds the rolled distance, which never exceeds the true contact-path distance during a slip.
An optional output delay holds the count of ``delay_s`` earlier.

Labels (``slips`` table, one row per interval (t_start, t_end]): the injected slips / lift-offs, the
twin's own labels (kinds ``slip``, ``liftoff`` and ``overread``: the twin's wheel rolled more than its
contact travelled, e.g. a sphere wheel tilted on a flat facet of the meshed bore; a twin slip or
lift-off in which the measured distance ran more than a tick ahead of the true one is relabelled
``overread``) and a tick-level cover: wherever the measured distance moved by more than one tick against the true distance since
the end of the previous label, a row (source ``twin``, kind by sign) covers the output samples in
question. Outside the labels, ``true - measured`` therefore stays within one tick of its value at
the end of the previous label.
"""
from __future__ import annotations

import numpy as np

from navcore.seeds import stream

from .models import OdometerModel


def _intervals(rng, length_m: float, rate_per_km: float, len_range, ratio_range=None):
    """Non-overlapping [s0, s1) intervals along [0, length_m] (Poisson starts), with ratios."""
    out = []
    if rate_per_km <= 0 or length_m <= 0:
        return out
    s = 0.0
    mean_gap = 1000.0 / rate_per_km
    while True:
        s += rng.exponential(mean_gap)
        if s >= length_m:
            break
        ln = rng.uniform(*len_range)
        ratio = 1.0 if ratio_range is None else rng.uniform(*ratio_range)
        out.append((s, min(s + ln, length_m), ratio))
        s += ln
    return out


def _label_runs(mask):
    """(start, end) index pairs (inclusive) of the True runs of ``mask``."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts, ends))


def _row(t, arc, dist, rolled, a, b, kind, source):
    a0 = max(a - 1, 0)
    true_d = dist[b] - dist[a0]
    roll_d = rolled[b] - rolled[a0]
    return (float(t[a0]), float(t[b]), float(arc[a0]), float(arc[b]), float(true_d - roll_d),
            float(1.0 - roll_d / true_d) if true_d > 0 else 0.0, kind, source)


def _rekind_overread(t, dist, idx, meas, rows, tick):
    """Twin rows of kind slip / liftoff in which the measured distance ran ahead of the true one by
    more than one tick (e.g. a wheel spun up by a weld bead it bounced off) become 'overread'."""
    to = t[idx]
    true = dist[idx] - dist[0]
    out = []
    for r in rows:
        if r[7] == "twin" and r[6] in ("slip", "liftoff"):
            i0 = max(int(np.searchsorted(to, r[0], side="right")) - 1, 0)
            i1 = int(np.searchsorted(to, r[1], side="right"))
            gain = (meas[i0:i1] - meas[i0]) - (true[i0:i1] - true[i0])
            if len(gain) and gain.max() > tick * (1 + 1e-9):
                r = r[:6] + ("overread",) + r[7:]
        out.append(r)
    return out


def _tick_cover(t, arc, dist, rolled, idx, meas, rows, tick):
    """Rows covering every output sample where ``true - measured`` moved by more than one tick since
    the end of the previous label (kind 'slip' when the measured distance fell behind, 'overread'
    when it ran ahead). ``idx``: truth indices of the output samples; ``meas``: measured distance."""
    to = t[idx]
    deficit = (dist[idx] - dist[0]) - meas
    cnt = np.zeros(len(to) + 1, np.int64)        # samples inside (t_start, t_end] of any row
    if rows:
        np.add.at(cnt, np.searchsorted(to, [r[0] for r in rows], side="right"), 1)
        np.add.at(cnt, np.searchsorted(to, [r[1] for r in rows], side="right"), -1)
    inside = np.cumsum(cnt[:-1]) > 0
    out = []
    lim = tick * (1.0 + 1e-9)
    block = 4096
    for a, b in _label_runs(~inside):
        anchor = deficit[a - 1] if a > 0 else 0.0
        j = a
        cur = None                                # [first, last] output index of the open row
        while j <= b:
            hit = []
            while j <= b:                         # next exceedance, scanned in blocks
                hit = np.flatnonzero(np.abs(deficit[j:min(j + block, b + 1)] - anchor) > lim)
                if len(hit):
                    break
                j += block
            if not len(hit):
                break
            j += int(hit[0])
            if cur is not None and j == cur[1] + 1:
                cur[1] = j
            else:
                if cur is not None:
                    out.append(cur)
                cur = [j, j]
            anchor = deficit[j]
            j += 1
        if cur is not None:
            out.append(cur)
    merged = []                                   # one row per episode: merge rows < 0.25 s apart
    for f, l in sorted(out):
        if merged and to[f] - to[merged[-1][1]] <= 0.25:
            merged[-1][1] = max(merged[-1][1], l)
        else:
            merged.append([f, l])
    res = []
    true = dist[idx] - dist[0]
    for f, l in merged:
        lo, hi = idx[f - 1] if f > 0 else 0, idx[l]
        d_true = dist[hi] - dist[lo]
        g0 = f - 1 if f > 0 else 0
        gain = (meas[f:l + 1] - meas[g0]) - (true[f:l + 1] - true[g0])
        # 'slip' only if the measured distance never ran more than a tick ahead of the true one in it
        kind = "overread" if gain.max() > tick * (1 + 1e-9) else "slip"
        res.append((float(t[lo]), float(t[hi]), float(arc[lo]), float(arc[hi]), float(d_true - (rolled[hi] - rolled[lo])),
                    float(1.0 - (rolled[hi] - rolled[lo]) / d_true) if d_true > 0 else 0.0, kind, "twin"))
    return res


def simulate_odometer(truth, model: OdometerModel, seed: int, stride: int = 1, twin_slips: dict | None = None):
    """Returns (odometer table, slips label table, info).

    ``stride`` keeps every stride-th truth sample (odometer rate = truth rate / stride). The label
    table (navcore 'slips') lists injected slips / lift-offs and the twin's own slip intervals:
    ``twin_slips`` (the twin's labels/slips table) when given, otherwise derived from the truth
    (runs where the rolled distance lags the contact-path distance, merged across gaps < 0.25 s,
    kept when they lose more than half a tick).
    """
    t = np.asarray(truth["time_s"], dtype=float)
    dist = np.asarray(truth["wheel_distance_m"], dtype=float)
    rolled_twin = np.asarray(truth["wheel_rolled_m"], dtype=float)
    contact = np.asarray(truth.get("wheel_contact", np.ones(len(t), bool)), dtype=bool)
    arc = np.asarray(truth.get("arclength_m", dist), dtype=float)
    rng = stream(seed, "odometer.slip")
    span = float(dist.max() - dist.min()) if len(dist) else 0.0
    slips = _intervals(rng, span, model.slip_rate_per_km, model.slip_length_m_range, model.slip_ratio_range)
    lifts = _intervals(rng, span, model.liftoff_rate_per_km, model.liftoff_length_m_range)
    d_twin = np.diff(rolled_twin, prepend=rolled_twin[0])
    d_true = np.diff(dist, prepend=dist[0])
    # the interval k (t_{k-1}, t_k] is inside an injected interval when its midpoint distance is
    mid = 0.5 * (dist + np.concatenate([[dist[0]], dist[:-1]])) - dist.min()
    factor = np.ones(len(t))                    # the twin's own lift-offs are in rolled_twin already
    kind = np.zeros(len(t), dtype=np.int8)       # 0 none, 1 injected slip, 2 injected lift-off
    ratio_at = np.zeros(len(t))
    for s0, s1, r in slips:
        m = (mid >= s0) & (mid < s1)
        factor[m] *= (1.0 - r)
        kind[m] = 1
        ratio_at[m] = r
    for s0, s1, _ in lifts:
        m = (mid >= s0) & (mid < s1)
        factor[m] = 0.0
        kind[m] = 2
        ratio_at[m] = 1.0
    d_roll = d_twin * factor
    d_roll[0] = 0.0
    rolled = rolled_twin[0] + np.cumsum(d_roll)
    r_true = model.wheel_radius_m * (1.0 + model.radius_error_ppm * 1e-6)
    count_f = (rolled - rolled_twin[0]) / (2 * np.pi * r_true) * model.ticks_per_rev
    count = np.floor(count_f + 1e-9).astype(np.int64)
    if model.delay_s > 0:
        src = np.searchsorted(t, t - model.delay_s + 1e-9, side="right") - 1
        count = np.where(src >= 0, count[np.clip(src, 0, None)], 0)
    tick_m = 2 * np.pi * model.wheel_radius_m / model.ticks_per_rev
    idx = np.arange(0, len(t), max(1, int(stride)))
    table = {"time_s": t[idx].copy(), "odo_count": count[idx],
             "odo_distance_m": count[idx].astype(np.float64) * tick_m}
    # labels: injected intervals and the twin's own slip
    tick_len = 2 * np.pi * model.wheel_radius_m / model.ticks_per_rev
    rows = []
    for code, name in ((1, "slip"), (2, "liftoff")):
        for a, b in _label_runs(kind == code):
            rows.append(_row(t, arc, dist, rolled, a, b, name, "injected"))
    if twin_slips is not None:
        for i in range(len(twin_slips["t_start_s"])):
            rows.append((float(twin_slips["t_start_s"][i]), float(twin_slips["t_end_s"][i]),
                         float(twin_slips["s_start_m"][i]), float(twin_slips["s_end_m"][i]),
                         float(twin_slips["slip_distance_m"][i]), float(twin_slips["slip_ratio"][i]),
                         str(twin_slips["kind"][i]), "twin"))
    else:
        lag = (~contact) | (d_twin < d_true - 1e-9 * np.maximum(1.0, np.abs(d_true)))
        runs = _label_runs(lag & (kind == 0))
        merged = []
        gap = max(1, int(round(0.25 / max(np.median(np.diff(t)), 1e-9))))
        for a, b in runs:
            if merged and a - merged[-1][1] <= gap:
                merged[-1][1] = b
            else:
                merged.append([a, b])
        for a, b in merged:
            a0 = max(a - 1, 0)
            lost = (dist[b] - dist[a0]) - (rolled_twin[b] - rolled_twin[a0])
            if lost > 0.5 * tick_len:
                rows.append(_row(t, arc, dist, rolled, a, b,
                                 "liftoff" if not contact[a:b + 1].any() else "slip", "twin"))
    rows = _rekind_overread(t, dist, idx, table["odo_distance_m"], rows, tick_len)
    rows += _tick_cover(t, arc, dist, rolled, idx, table["odo_distance_m"], rows, tick_len)
    rows.sort(key=lambda r: (r[0], -r[1]))
    rows = [r for i, r in enumerate(rows) if i == 0 or r[0] > rows[i - 1][0]]   # strictly increasing starts
    labels = {"slip_id": np.arange(len(rows), dtype=np.int64),
              "t_start_s": np.array([r[0] for r in rows], dtype=float),
              "t_end_s": np.array([r[1] for r in rows], dtype=float),
              "s_start_m": np.array([r[2] for r in rows], dtype=float),
              "s_end_m": np.array([r[3] for r in rows], dtype=float),
              "slip_distance_m": np.array([r[4] for r in rows], dtype=float),
              "slip_ratio": np.array([r[5] for r in rows], dtype=float),
              "kind": np.array([r[6] for r in rows], dtype=object),
              "source": np.array([r[7] for r in rows], dtype=object)}
    info = {"tick_m": tick_m, "true_radius_m": r_true, "n_injected_slips": len(slips),
            "n_injected_liftoffs": len(lifts), "stride": int(stride)}
    return table, labels, info
