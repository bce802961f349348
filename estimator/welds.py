"""Girth-weld detection from the logs (issue 16): the weld tally, before any filter runs.

Signature (twin/weldshock.py is the model, nothing here reads it): a girth-weld bead kicks each cup
as the cup runs over it, so the body heaves / pitches (and sways / yaws); the front cup crosses the
weld first, the rear cup one cup spacing later, so a weld is a *pair* of lateral kicks one cup
spacing apart in distance. The statistic is the lateral specific force (body y and z; the pig may
roll, so the plane of the kick is not known) in ``HIGH_BAND_HZ``, r = |f_yz| there: the kick is an
impulse (the bead's few-mm width crossed in milliseconds), broadband, while the pig's own motion
(attitude, bends, speed changes) and the cup-wall vibration that the wall roughness excites sit at
and below the body's heave / pitch resonance on its cups (sqrt(k / m) / 2 pi ~ 9 Hz for a 30 kg pig
on 1e5 N/m cups). The band starts at twice that and ends at 0.3 x the sample rate (below the IMU's
anti-alias roll-off). (Measured: the kick over the background is 15 times the background sigma at
3 m/s in this band against 2 in the 1-10 Hz band the velocity transient of ``estimator.shocks``
sees; bends-v1-3mps-v2 tally recall 0.67 -> 0.96, location error RMS 15 -> 1.8 cm.)

Threshold (no score involved): ``shocks.DETECT_SIGMA`` (5) times the larger of
  * the accelerometer's datasheet noise in the band (``_band_noise``: VRW and the LSB from
    ``meta.json``'s IMU datasheet), and
  * the local background: cup-wall vibration is a real motion but not a weld; per axis it is taken
    as zero-mean Gaussian, so r is Rayleigh with median sigma sqrt(2 ln 2); sigma_bg = running median
    of r over +- ``BACKGROUND_S`` / sqrt(2 ln 2) (a constant-false-alarm-rate detector).
Samples above the threshold separated by less than ``MERGE_S`` form one shock; its time is that of
the largest r, its distance the odometer distance then.

Pairing (the pig's geometry is not in a field log): the cup spacing is the mode of the odometer
distance between consecutive shocks in ``SPACING_RANGE_M`` (the distance autocorrelation of the
shock train at lags shorter than any joint), unless ``cup_spacing_m`` is given. Consecutive shocks
form one weld when their distance difference is within ``pair_tolerance`` of it, or when they
are closer than spacing + that in distance *and* less than ``PAIR_TIME_FACTOR`` x the run's
median pair time apart (a slipping wheel: the distance stalls but the time lag stays short).
A weld's position is the mean of its shocks' (front cup at +a, rear at -a from the pig centre: the
mean is where the pig centre was on the weld); a single shock is a weld seen by one cup only. It
enters the tally (``in_tally``) above ``SINGLE_SNR`` x its threshold and only where the path curvature
does not step there (``curvature_step``: a cup meeting an elbow's curvature kicks the body too; at
bends-v1's 1.5 D vertical elbows these were the tally's only false welds).

Confidence: 1 - exp(-(r_peak / threshold)^2 / 2) per shock (how far it stands above the Rayleigh
background at the threshold level), combined as 1 - prod(1 - c_i) over the weld's shocks, and
halved for a single shock (an unpaired shock may be a dent, a valve or a tee).

``detect_welds(logs)`` returns a dict of equal-length arrays (the ``welds.parquet`` columns, see
docs/estimator-io.md); ``shock_train(logs)`` the shocks themselves.
"""
from __future__ import annotations

import math

import numpy as np

from . import shocks
from .observations._util import get

__all__ = ["HIGH_BAND_HZ", "high_band", "BACKGROUND_S", "MERGE_S", "SPACING_RANGE_M", "PAIR_TOL", "pair_tolerance", "SINGLE_SNR", "BEND_STEP_1PM", "shock_train",
           "cup_spacing", "curvature_step", "detect_welds", "WELD_COLUMNS"]

HIGH_BAND_HZ = (20.0, 60.0)  # the statistic's band (module docstring): 2 x the ~9 Hz cup-suspension
                            # resonance .. 0.3 x the 200 Hz sample rate (capped at 0.3 fs for slower logs)
BACKGROUND_S = 2.0          # half window of the running background median: several shocks' lengths,
                            # shorter than the speed / vibration changes along a line
SPEED_WINDOW_S = 5.0        # half window of the pig's running-median speed (longer than the short slips)
MERGE_S = 0.05              # samples above threshold closer than this are one shock (half the 0.1 s
                            # response; the rear cup follows >= 0.1 s later below 5 m/s at 0.5 m)
SPACING_RANGE_M = (0.1, 3.0)  # cup spacings of pigs for 0.1-1.5 m pipe; shorter than any joint
PAIR_TOL = 0.06             # tolerance of a pair's distance difference, fraction of the cup spacing (the
                            # learned spacing's refinement; the floor of pair_tolerance)
SINGLE_SNR = 2.0            # an unpaired shock enters the tally above 2 x the threshold (10 sigma: a
                            # Rayleigh background exceedance has probability exp(-50) per sample)
BEND_STEP_1PM = 0.1         # ... and only off a step of the path curvature larger than this (a cup meeting
                            # an elbow's curvature kicks the body too: elbows of <= 5 D in >= 0.1 m pipe
                            # step the curvature by >= 1 / (2.5 D) >= 0.4 1/m; a 3-sigma weld dogleg of
                            # 0.5 deg sigma turns the body by <= 2.1 deg over a 0.5 m cup spacing: 0.07 1/m)
STEP_WINDOW_S = (0.05, 0.3)  # the curvature step: mean turn rate over [t + 0.05, t + 0.3] s minus that over
                            # [t - 0.3, t - 0.05] s (outside the 0.1 s kick), over the odometer speed
_RAYLEIGH_MEDIAN = math.sqrt(2.0 * math.log(2.0))

WELD_COLUMNS = ("weld_id", "time_s", "distance_m", "confidence", "n_shocks", "t_first_s", "t_last_s",
                "pair_spacing_m", "peak_highband_mps2", "snr", "n_extra", "curvature_step_1pm", "in_tally")


def _running_median(x: np.ndarray, half: int) -> np.ndarray:
    """Running median of x over +- half samples, computed on blocks of half/8 samples (block medians,
    then the median of the blocks in the window), interpolated back to every sample."""
    from scipy.ndimage import median_filter

    n = len(x)
    b = max(1, half // 8)
    nb = (n + b - 1) // b
    pad = np.full(nb * b, np.nan)
    pad[:n] = x
    med = np.nanmedian(pad.reshape(nb, b), axis=1)
    med = median_filter(med, size=2 * (half // b) + 1, mode="nearest")
    centres = np.arange(nb) * b + 0.5 * (b - 1)
    return np.interp(np.arange(n), centres, med)


def high_band(dv: np.ndarray, dt: float) -> np.ndarray:
    """The lateral specific force (body y, z) in ``HIGH_BAND_HZ`` (4th-order Butterworth, zero phase)."""
    from scipy.signal import butter, sosfiltfilt

    lo, hi = HIGH_BAND_HZ[0], min(HIGH_BAND_HZ[1], 0.3 / dt)
    sos = butter(4, [lo, hi], btype="band", fs=1.0 / dt, output="sos")
    return sosfiltfilt(sos, dv / dt, axis=0)


def _band_noise(logs, dt: float) -> float:
    """Datasheet white noise of one axis of ``high_band``: VRW^2 x bandwidth (+ the LSB's uniform
    quantisation, spread over the Nyquist band); the filter's default NoiseModel VRW without a datasheet."""
    from types import SimpleNamespace

    from .config import NoiseModel

    vrw, lsb, _name = shocks._datasheet_noise(logs, SimpleNamespace(noise=NoiseModel()))
    lo, hi = HIGH_BAND_HZ[0], min(HIGH_BAND_HZ[1], 0.3 / dt)
    q = (lsb or 0.0) ** 2 / 12.0 * (hi - lo) * 2.0 * dt        # quantisation noise, white over 0 .. 1/(2 dt)
    return math.sqrt(vrw ** 2 * (hi - lo) + q)


def shock_train(logs) -> dict:
    """Lateral shocks in the IMU log: time_s, r_mps2 (peak high-band lateral specific force), threshold_mps2, snr,
    distance_m (odometer distance at the shock, NaN without an odometer), speed_mps (``_local_speed``)
    and the sigmas used."""
    imu = get(logs, "imu")
    t = np.asarray(imu["time_s"], float)
    empty = {"time_s": np.zeros(0), "r_mps2": np.zeros(0), "threshold_mps2": np.zeros(0), "snr": np.zeros(0),
             "distance_m": np.zeros(0), "noise_sigma_mps2": float("nan")}
    if len(t) < 10:
        return empty
    dt = float(np.median(np.diff(t)))
    dv = np.stack([np.asarray(imu["dvel_y_mps"], float), np.asarray(imu["dvel_z_mps"], float)], -1)
    f = high_band(dv, dt)
    r = np.hypot(f[:, 0], f[:, 1])
    sig_ds = _band_noise(logs, dt)
    sig_bg = _running_median(r, max(1, int(round(BACKGROUND_S / dt)))) / _RAYLEIGH_MEDIAN
    thr = shocks.DETECT_SIGMA * np.maximum(sig_ds, sig_bg)
    above = np.flatnonzero(r > thr)
    if above.size == 0:
        return {**empty, "noise_sigma_mps2": sig_ds}
    gap = max(1, int(round(MERGE_S / dt)))
    cuts = np.flatnonzero(np.diff(above) > gap) + 1
    peaks = np.array([g[np.argmax(r[g])] for g in np.split(above, cuts)], dtype=np.int64)
    odo = get(logs, "odometer")
    if odo is not None and len(odo["time_s"]) >= 2:
        to, do = np.asarray(odo["time_s"], float), np.asarray(odo["odo_distance_m"], float)
        d = np.interp(t[peaks], to, do)
        v = _local_speed(to, do, t[peaks])
    else:
        d = np.full(len(peaks), np.nan)
        v = np.full(len(peaks), np.nan)
    return {"time_s": t[peaks], "r_mps2": r[peaks], "threshold_mps2": thr[peaks], "snr": r[peaks] / thr[peaks],
            "distance_m": d, "speed_mps": v, "noise_sigma_mps2": sig_ds}


def _local_speed(to: np.ndarray, do: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The pig's speed at ``times``: running median of the odometer speed (10 Hz) over +- SPEED_WINDOW_S
    (a slip shorter than the window, the wheel reading slow, does not pull it down)."""
    from scipy.ndimage import median_filter

    tg = np.arange(to[0], to[-1] + 0.1, 0.1)
    dg = np.interp(tg, to, do)
    vg = np.r_[0.0, np.diff(dg) / 0.1] if len(tg) > 1 else np.zeros(1)
    vm = median_filter(vg, size=2 * int(round(SPEED_WINDOW_S / 0.1)) + 1, mode="nearest")
    return np.interp(times, tg, vm)


def _path_diff(tr: dict, i, j):
    """Distance the pig travelled between shocks i and j: the odometer's, or, where the wheel fell behind
    (a slip), time x the local speed (``_local_speed``)."""
    dd = tr["distance_m"][j] - tr["distance_m"][i]
    v = tr.get("speed_mps")
    if v is None:
        return dd
    return np.fmax(dd, (tr["time_s"][j] - tr["time_s"][i]) * v[i])


def curvature_step(logs, times_s: np.ndarray) -> np.ndarray:
    """|change of the body's lateral turn rate (gyro y, z)| across each time (``STEP_WINDOW_S``) divided by
    the odometer speed there: the step of the path curvature [1/m] (NaN without an odometer)."""
    imu = get(logs, "imu")
    t = np.asarray(imu["time_s"], float)
    times_s = np.asarray(times_s, float)
    if times_s.size == 0 or len(t) < 10:
        return np.full(times_s.shape, np.nan)
    dt = float(np.median(np.diff(t)))
    cw = [np.concatenate([[0.0], np.cumsum(np.asarray(imu[f"dtheta_{a}_rad"], float))]) for a in "yz"]
    a, b = STEP_WINDOW_S

    def mean_rate(c, t0, t1):        # mean rate over [t0, t1] from the cumulative angle
        k0 = np.clip(np.searchsorted(t, t0), 0, len(t))
        k1 = np.clip(np.searchsorted(t, t1), 0, len(t))
        return (c[k1] - c[k0]) / np.maximum((k1 - k0) * dt, dt)

    step = np.hypot(*(mean_rate(c, times_s + a, times_s + b) - mean_rate(c, times_s - b, times_s - a) for c in cw))
    odo = get(logs, "odometer")
    if odo is None or len(odo["time_s"]) < 2:
        return np.full(times_s.shape, np.nan)
    to, do = np.asarray(odo["time_s"], float), np.asarray(odo["odo_distance_m"], float)
    v = (np.interp(times_s + b, to, do) - np.interp(times_s - b, to, do)) / (2 * b)
    return step / np.maximum(np.abs(v), 0.05)      # 5 cm/s floor: a stalled wheel is not an infinite curvature


def cup_spacing(distance_m: np.ndarray, dd=None) -> float:
    """Mode of the distance between consecutive shocks inside SPACING_RANGE_M (histogram of 1 cm bins,
    the mode refined by the median of the differences within PAIR_TOL of it); NaN if none. ``dd``: the
    consecutive differences to use instead of those of distance_m (``_path_diff``)."""
    dd = np.diff(np.asarray(distance_m, float)) if dd is None else np.asarray(dd, float)
    dd = dd[(dd > SPACING_RANGE_M[0]) & (dd < SPACING_RANGE_M[1])]
    if dd.size < 2:
        return float("nan")
    edges = np.arange(SPACING_RANGE_M[0], SPACING_RANGE_M[1] + 0.01, 0.01)
    cnt, _ = np.histogram(dd, edges)
    cnt = np.convolve(cnt, np.ones(3), mode="same")         # 3 cm smoothing: the pair's timing jitter
    mode = 0.5 * (edges[np.argmax(cnt)] + edges[np.argmax(cnt) + 1])
    near = dd[np.abs(dd - mode) <= PAIR_TOL * mode]
    return float(np.median(near)) if near.size else float(mode)


def pair_tolerance(tr: dict, spacing: float) -> np.ndarray:
    """Per shock: the tolerance of a pair's distance difference [m]: the larger of PAIR_TOL x spacing and
    the distance the pig covers in one period of the band's centre frequency sqrt(lo hi) (a kick's
    high-band peak may sit one cycle of its ringing early or late: 29 ms, 9 cm at 3 m/s)."""
    v = np.asarray(tr.get("speed_mps", np.zeros(len(tr["time_s"]))), float)
    fc = math.sqrt(HIGH_BAND_HZ[0] * HIGH_BAND_HZ[1])
    return np.fmax(PAIR_TOL * spacing, np.nan_to_num(np.abs(v)) / fc)


def _pair_time(tr: dict, spacing: float) -> float:
    """Median time between consecutive shocks whose distance difference is the cup spacing."""
    n = len(tr["time_s"])
    dd, dtt = _path_diff(tr, np.arange(n - 1), np.arange(1, n)), np.diff(tr["time_s"])
    ok = np.abs(dd - spacing) <= pair_tolerance(tr, spacing)[:-1]
    return float(np.median(dtt[ok])) if ok.any() else float("nan")


def _group(tr: dict, spacing: float, tp: float) -> list:
    """Lists of shock indices, one per weld (module docstring: pairing). Candidate partners of shock i:
    later shocks within spacing + tol in distance (``pair_tolerance``) and 2 pair times in time; a
    partner is a pair at the cup spacing (distance within tol) or, where the odometer stalls (distance
    difference below spacing - tol), at a time lag of 0.5 .. 2 pair times. Pairs are taken
    in order of their summed SNR; shocks left over inside a pair's extent (ringing) join it."""
    t, d, snr = tr["time_s"], tr["distance_m"], tr["snr"]
    n = len(t)
    tol = pair_tolerance(tr, spacing) if math.isfinite(spacing) else np.zeros(n)
    cand = []
    if math.isfinite(tp):
        for i in range(n):
            j = i + 1
            while j < n and t[j] - t[i] <= 2.0 * tp and _path_diff(tr, i, j) <= spacing + tol[i]:
                dd, dtt = _path_diff(tr, i, j), t[j] - t[i]
                at_spacing = abs(dd - spacing) <= tol[i]
                stalled = dd < spacing - tol[i] and 0.5 * tp <= dtt
                if at_spacing or stalled:
                    cand.append((-(snr[i] + snr[j]), i, j))
                j += 1
    owner = -np.ones(n, np.int64)
    groups = []
    for _s, i, j in sorted(cand):
        if owner[i] < 0 and owner[j] < 0:
            owner[i] = owner[j] = len(groups)
            groups.append([i, j])
    for k in range(n):          # ringing inside a pair's span joins the pair
        if owner[k] < 0 and groups:
            g = np.flatnonzero(owner >= 0)
            near = g[(np.abs(t[g] - t[k]) <= 0.5 * tp) & (np.abs(d[g] - d[k]) <= tol[k])]
            if near.size:
                owner[k] = owner[near[0]]
                groups[owner[k]].append(k)
    for k in range(n):
        if owner[k] < 0:
            owner[k] = len(groups)
            groups.append([k])
    return sorted(groups, key=lambda g: t[g[0]])          # g[:2] the pair (g[:1] a single), then extras


def detect_welds(logs, *, cup_spacing_m: float | None = None) -> dict:
    """The weld tally from the logs (IMU + odometer), usable before the filter runs.

    Returns a dict of numpy arrays (``WELD_COLUMNS``): weld_id, time_s (mean of its shocks' times:
    the pig centre on the weld), distance_m (odometer distance there), confidence (0..1), n_shocks
    (2: both cups seen, 1: one), t_first_s / t_last_s, pair_spacing_m (distance between the two
    shocks, NaN for one), peak_highband_mps2 (largest r), snr (largest r / its threshold). Plus the
    scalar entries ``cup_spacing_m`` (learned or given) and ``noise_sigma_mps2`` (datasheet noise of u)
    under the key ``info``. ``cup_spacing_m``: the pig's cup spacing if known (else learned)."""
    tr = shock_train(logs)
    n = len(tr["time_s"])
    spacing = (float(cup_spacing_m) if cup_spacing_m
               else cup_spacing(tr["distance_m"], _path_diff(tr, np.arange(n - 1), np.arange(1, n))))
    tp = _pair_time(tr, spacing) if math.isfinite(spacing) else float("nan")
    info = {"cup_spacing_m": spacing, "cup_spacing_source": "option" if cup_spacing_m else "learned",
            "noise_sigma_mps2": tr["noise_sigma_mps2"], "n_shocks": int(len(tr["time_s"]))}
    if len(tr["time_s"]) == 0:
        out = {k: np.zeros(0) for k in WELD_COLUMNS}
        out["weld_id"] = np.zeros(0, np.int64)
        out["n_shocks"] = np.zeros(0, np.int64)
        out["n_extra"] = np.zeros(0, np.int64)
        out["in_tally"] = np.zeros(0, bool)
        return {**out, "info": info}
    groups = _group(tr, spacing, tp)
    c_shock = 1.0 - np.exp(-0.5 * tr["snr"] ** 2)
    rows = []
    for g in groups:
        core = g[:2]
        tt, dd = tr["time_s"][core], tr["distance_m"][core]
        conf = 1.0 - float(np.prod(1.0 - c_shock[core]))
        if len(core) == 1:
            conf *= 0.5
        snr = float(tr["snr"][g].max())
        rows.append((float(tt.mean()), float(dd.mean()), conf, len(core), float(tt.min()), float(tt.max()),
                     float(dd[-1] - dd[0]) if len(core) == 2 else float("nan"),
                     float(tr["r_mps2"][g].max()), snr, len(g) - len(core),
                     float(len(core) == 2 or snr >= SINGLE_SNR)))
    a = np.array(rows, float)
    kstep = curvature_step(logs, a[:, 0])
    single = a[:, 3] == 1
    a = np.column_stack([a[:, :-1], kstep, np.where(single, (a[:, 8] >= SINGLE_SNR) & ~(kstep > BEND_STEP_1PM), 1.0)])
    out = {"weld_id": np.arange(len(rows), dtype=np.int64)}
    for j, k in enumerate(WELD_COLUMNS[1:]):
        out[k] = a[:, j]
    out["n_shocks"] = out["n_shocks"].astype(np.int64)
    out["n_extra"] = out["n_extra"].astype(np.int64)
    out["in_tally"] = out["in_tally"].astype(bool)
    info["n_welds"] = len(rows)
    info["n_paired"] = int(np.sum(out["n_shocks"] == 2))
    return {**out, "info": info}
