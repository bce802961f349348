"""Reading logs for the estimator: the project's schema, the seed's raw ADC form, KF-GINS text.

``load_logs(path) -> Logs`` detects the format:

``schema``
    A log folder holding ``imu.parquet`` (+ optional ``odometer.parquet``, ``pendulum.parquet``,
    ``markers.parquet``) and ``meta.json`` (navcore.schema tables), or a run folder whose ``logs/``
    subfolder holds them.

``raw_adc``
    A log folder with ``raw_adc.parquet`` (navcore 'raw_adc': ``time_s``, ``ch0..ch9`` 12-bit
    counts) and an ADC calibration, either ``meta.json["adc_calibration"]`` or a separate
    ``calibration.json`` / ``adc_calibration.json`` beside it (or the path given as
    ``load_logs(path, calibration=FILE)``). The calibration is::

        {"bits": 12,
         "channels": {                       # quantity -> channel and scale (SI per count)
           "gyro_x":  {"channel": 0, "scale": 1.3e-3, "zero": "static"},   # rad/s per count
           "gyro_y":  {...}, "gyro_z": {...},
           "accel_x": {"channel": 3, "scale": 0.0122, "zero": 2048.0},     # m/s^2 per count
           "accel_y": {...}, "accel_z": {...},
           "b1": {"channel": 6, "scale": 0.00153, "zero": 2048.0},         # rad per count
           "b2": {...},                                                     # optional pendulums
           "odo": {"channel": 8, "scale": 0.0125}},                         # optional: cumulative
                                                                            #   ticks, m per tick
         "static_s": 10.0}                   # optional: length of the static segment

    Counts become SI by the seed's eq. 32, ``D_i = k (D_i - E(D_0))``, body axes (FLU; a negative
    scale flips an axis mounted the other way). ``"zero": "static"`` takes E(D_0) as the mean
    count over the static segment at the start of the log (allowed for gyros and pendulums; an
    accelerometer's zero cannot come from a static segment, which contains gravity); a number is
    a bench-calibrated zero count. Gyro/accel channels are treated as mean rates over the sample
    interval; increments are rate x interval.

``kfgins``
    The plain-text IMU increment format of KF-GINS and the awesome-gins-datasets collection:
    whitespace- or comma-separated rows of at least 7 numbers (only the first 7 are used): GNSS
    time [s], dtheta x y z [rad], dvel x y z [m/s], body front-right-down. Converted at the reader
    to FLU (y and z negated) and to ``time_s`` from the first sample (``meta["t0_source_s"]``
    keeps the file's first time). Lines starting with ``#`` or ``%`` are comments. An optional
    sidecar ``<file>.json`` (or ``meta.json`` in the same folder) supplies metadata.

meta.json keys used by the estimator (all optional; a missing one is an error only when needed):
``launch_lat_rad`` / ``launch_lon_rad`` / ``launch_height_m`` / ``launcher_azimuth_rad`` (or the
``_deg`` variants, or the same names without the ``launch_`` prefix inside a ``"launch"`` object),
``imu_rate_hz``, ``static_s`` (or ``static_segment.duration_s``), ``launch_chainage_m`` (pipeline chainage
of the IMU at launch: added to the bend and curvature arclengths), ``t0_utc``, ``adc_calibration`` / ``raw_adc``.

Gaps and NaN bursts: rows with a non-finite IMU value are dropped; a time step longer than 1.5
nominal intervals is a gap. A gap up to ``max_gap_s`` (default 0.25 s) is bridged: samples at the
nominal rate are inserted with rates interpolated linearly across the gap, and a warning is recorded
in ``Logs.warnings``; a longer gap raises ``InputError`` naming file, field and time.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from navcore import schema
from navcore.errors import InputError

__all__ = ["Logs", "load_logs", "imu_arrays", "meta_value", "launch_from_meta", "write_kfgins_text",
           "DEFAULT_MAX_GAP_S"]

DEFAULT_MAX_GAP_S = 0.25
_AX = ("x", "y", "z")
_IMU_COLS = ([f"gyro_{a}_radps" for a in _AX] + [f"accel_{a}_mps2" for a in _AX]
             + [f"dtheta_{a}_rad" for a in _AX] + [f"dvel_{a}_mps" for a in _AX])


@dataclass(frozen=True)
class Logs:
    """Logs in SI, body FLU, time_s from the start of the log (navcore.schema tables as dicts)."""

    imu: dict
    odometer: dict | None
    pendulum: dict | None
    markers: dict | None
    meta: dict
    source: Path
    format: str                       # 'schema' | 'raw_adc' | 'kfgins'
    warnings: tuple[str, ...] = field(default=())

    @property
    def n_imu(self) -> int:
        return int(len(self.imu["time_s"]))

    @property
    def imu_rate_hz(self) -> float:
        return nominal_rate(self.imu["time_s"])


# ----------------------------------------------------------------------------- helpers
def nominal_rate(t) -> float:
    t = np.asarray(t, float)
    if len(t) < 2:
        return float("nan")
    return float(1.0 / np.median(np.diff(t)))


def imu_arrays(logs: Logs):
    """(time_s (N,), dtheta (N, 3), dvel (N, 3)) as contiguous float64 arrays."""
    imu = logs.imu
    t = np.ascontiguousarray(imu["time_s"], dtype=np.float64)
    th = np.ascontiguousarray(np.stack([imu[f"dtheta_{a}_rad"] for a in _AX], axis=1), dtype=np.float64)
    dv = np.ascontiguousarray(np.stack([imu[f"dvel_{a}_mps"] for a in _AX], axis=1), dtype=np.float64)
    return t, th, dv


def meta_value(meta: dict, name: str, unit: str = "rad", default=None):
    """Look up ``name`` in meta as ``name_rad`` / ``name_deg`` (angles) or ``name_<unit>``.

    Also looks inside a ``"launch"`` object with the ``launch_`` prefix removed. Returns SI.
    """
    candidates = [meta]
    if isinstance(meta.get("launch"), dict):
        candidates.append(meta["launch"])
    names = [name]
    if name.startswith("launch_"):
        names.append(name[len("launch_"):])
    if name == "launcher_azimuth":
        names += ["launch_azimuth", "azimuth", "launch_heading", "heading"]
    where = meta.get("meta_source") if isinstance(meta.get("meta_source"), str) else "meta.json"

    def num(d, key, prefix):
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise InputError(f"expected a finite number, got {json.dumps(v)[:40]}", path=where,
                             field=f"{prefix}{key}")
        return float(v)

    for d in candidates:
        prefix = "" if d is meta else "launch."
        for nm in names:
            if unit == "rad":
                if f"{nm}_rad" in d:
                    return num(d, f"{nm}_rad", prefix)
                if f"{nm}_deg" in d:
                    return math.radians(num(d, f"{nm}_deg", prefix))
            else:
                if f"{nm}_{unit}" in d:
                    return num(d, f"{nm}_{unit}", prefix)
                if nm in d and not isinstance(d[nm], (dict, list)):
                    return num(d, nm, prefix)
    return default


def check_meta(meta: dict) -> None:
    """Every metadata value the estimator reads is a finite number (InputError naming the key):
    checked when the logs are loaded, before any work."""
    launch_from_meta(meta)
    meta_value(meta, "static", "s")
    meta_value(meta, "launch_chainage", "m")
    where = meta.get("meta_source") if isinstance(meta.get("meta_source"), str) else "meta.json"
    seg = meta.get("static_segment")
    if seg is not None:
        if not isinstance(seg, dict):
            raise InputError("expected an object", path=where, field="static_segment")
        for k in ("duration_s", "samples"):
            v = seg.get(k)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0):
                raise InputError(f"expected a non-negative number, got {json.dumps(v)[:40]}", path=where,
                                 field=f"static_segment.{k}")
    la = meta.get("odometer_lever_arm_m")
    if la is not None and not (isinstance(la, list) and len(la) == 3 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in la)):
        raise InputError("expected three finite numbers [x, y, z]", path=where, field="odometer_lever_arm_m")


def launch_from_meta(meta: dict):
    """(lat, lon, h, azimuth) in rad/m from meta, each None when absent."""
    return (meta_value(meta, "launch_lat"), meta_value(meta, "launch_lon"),
            meta_value(meta, "launch_height", "m"), meta_value(meta, "launcher_azimuth"))


def _read_json(path: Path) -> dict:
    try:
        obj = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise InputError(f"not valid JSON (line {e.lineno}: {e.msg})", path=path) from None
    except UnicodeDecodeError:
        raise InputError("not valid JSON (binary content)", path=path) from None
    if not isinstance(obj, dict):
        raise InputError("expected a JSON object at the top level", path=path)
    return obj


# ----------------------------------------------------------------------------- gaps, NaN
def _clean_imu(imu: dict, path, max_gap_s: float, warnings: list) -> dict:
    """Drop non-finite rows, bridge short gaps, refuse long ones. Works on the 'imu' table dict."""
    t = np.asarray(imu["time_s"], dtype=float)
    n = len(t)
    if n < 3:
        raise InputError(f"only {n} IMU samples (need at least 3)", path=path, field="time_s")
    finite = np.isfinite(t)
    for c in _IMU_COLS:
        finite &= np.isfinite(np.asarray(imu[c], dtype=float))
    if not finite.all():
        bad = np.flatnonzero(~finite)
        # group into bursts for the message
        starts = bad[np.r_[True, np.diff(bad) > 1]]
        warnings.append(f"{path}: {len(bad)} IMU rows with NaN/inf in {len(starts)} burst(s) "
                        f"(first at row {int(bad[0])}) dropped")
        imu = {k: np.asarray(v)[finite] for k, v in imu.items()}
        t = imu["time_s"].astype(float)
        if len(t) < 3:
            raise InputError("fewer than 3 finite IMU rows", path=path, field="dtheta_x_rad")
    d = np.diff(t)
    if not (d > 0).all():
        i = int(np.argmax(~(d > 0))) + 1
        what = "duplicated" if d[i - 1] == 0 else "non-monotonic (decreasing)"
        raise InputError(f"{what} time_s: {t[i]!r} after {t[i - 1]!r}", path=path, field="time_s", row=i)
    dt = float(np.median(d))
    gaps = np.flatnonzero(d > 1.5 * dt)
    if len(gaps) == 0:
        return {k: np.asarray(v) for k, v in imu.items()}
    for g in gaps:
        if d[g] - dt > max_gap_s + 1e-12:
            raise InputError(f"gap of {d[g]:.3f} s in the IMU after t={t[g]:.3f} s (nominal interval {dt:.4f} s) is "
                             f"longer than the {max_gap_s:.3f} s that can be bridged", path=path, field="time_s",
                             row=int(g) + 1)
    # bridge: insert samples at the nominal rate, linear rates between the gap's edges
    pieces = {k: [] for k in imu}
    last = 0
    rate_cols = [c for c in _IMU_COLS if c.startswith(("gyro", "accel"))]
    for g in gaps:
        for k in imu:
            pieces[k].append(np.asarray(imu[k])[last:g + 1])
        m = int(round(d[g] / dt)) - 1
        tt = t[g] + (np.arange(1, m + 1) / (m + 1)) * d[g]
        frac = (tt - t[g]) / d[g]
        step = d[g] / (m + 1)
        ins = {"time_s": tt}
        for c in rate_cols:
            a = float(np.asarray(imu[c])[g])
            b = float(np.asarray(imu[c])[g + 1])
            ins[c] = a + (b - a) * frac
        for a in _AX:
            ins[f"dtheta_{a}_rad"] = ins[f"gyro_{a}_radps"] * step
            ins[f"dvel_{a}_mps"] = ins[f"accel_{a}_mps2"] * step
        for k in imu:
            if k in ins:
                pieces[k].append(ins[k])
            else:  # extra columns: hold the previous value
                pieces[k].append(np.repeat(np.asarray(imu[k])[g:g + 1], m))
        last = g + 1
        warnings.append(f"{path}: IMU gap of {d[g]:.3f} s after t={t[g]:.3f} s bridged with {m} interpolated samples")
    for k in imu:
        pieces[k].append(np.asarray(imu[k])[last:])
    out = {k: np.concatenate(v) for k, v in pieces.items()}
    # the sample after each gap now covers one nominal interval: increments = rate x interval
    tt = out["time_s"]
    dd = np.diff(tt, prepend=tt[0] - dt)
    idx = np.searchsorted(tt, t[gaps + 1])
    for a in _AX:
        out[f"dtheta_{a}_rad"][idx] = out[f"gyro_{a}_radps"][idx] * dd[idx]
        out[f"dvel_{a}_mps"][idx] = out[f"accel_{a}_mps2"][idx] * dd[idx]
    return out


def _read_optional(folder: Path, table: str):
    p = folder / f"{table}.parquet"
    if not p.exists():
        return None
    return schema.read_table(p, table)


# ----------------------------------------------------------------------------- schema folders
def _load_schema(folder: Path, max_gap_s: float) -> Logs:
    warnings: list[str] = []
    meta_path = folder / "meta.json"
    meta = _read_json(meta_path) if meta_path.exists() else {}
    if not meta_path.exists():
        warnings.append(f"{folder}: no meta.json (launch position/azimuth must come from --initial)")
    p = folder / "imu.parquet"
    raw = schema.read_table(p, "imu", validate=False)
    for c in ["time_s"] + _IMU_COLS:
        if c not in raw:
            raise InputError("missing column of table 'imu'", path=p, field=c)
        if np.asarray(raw[c]).dtype.kind != "f":
            raise InputError(f"wrong dtype {np.asarray(raw[c]).dtype}, expected float64", path=p, field=c)
    imu = _clean_imu(raw, p, max_gap_s, warnings)
    odo = _read_optional(folder, "odometer")
    pend = _read_optional(folder, "pendulum")
    markers = _read_optional(folder, "markers")
    return Logs(imu, odo, pend, markers, meta, folder, "schema", tuple(warnings))


# ----------------------------------------------------------------------------- raw ADC
_RAW_REQUIRED = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")


def _load_calibration(folder: Path, meta: dict, calibration) -> tuple[dict, Path]:
    if calibration is not None:
        p = Path(calibration)
        if not p.exists():
            raise InputError("calibration file not found", path=p)
        cal = _read_json(p)
        return cal.get("adc_calibration", cal), p
    if isinstance(meta.get("adc_calibration"), dict):
        return meta["adc_calibration"], folder / "meta.json"
    if isinstance(meta.get("raw_adc"), dict) and "channels" in meta["raw_adc"]:
        return meta["raw_adc"], folder / "meta.json"
    for name in ("calibration.json", "adc_calibration.json"):
        p = folder / name
        if p.exists():
            cal = _read_json(p)
            return cal.get("adc_calibration", cal), p
    raise InputError("raw ADC log without calibration: expected meta.json['adc_calibration'] or calibration.json",
                     path=folder / "raw_adc.parquet")


_SENSORS_SIGNALS = {"gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z", "b1", "b2"}


def _normalize_calibration(cal: dict, cal_path) -> dict:
    """Accept the sensors package's form too (meta.json 'raw_adc': a list of channels with
    ch / signal / units_per_volt / zero ('static_segment_mean' | 'nominal') / zero_count /
    static_reference, and global v_per_count, static_samples) and return the dict form."""
    chans = cal.get("channels")
    if not isinstance(chans, list):
        return cal
    try:
        vpc = float(cal["v_per_count"])
        out = {}
        for c in chans:
            sig = c["signal"]
            if sig not in _SENSORS_SIGNALS:
                continue
            static = c.get("zero") == "static_segment_mean"
            out[sig] = {"channel": int(c["ch"]), "scale": vpc * float(c["units_per_volt"]),
                        "zero": "static" if static else float(c.get("zero_count", cal.get("zero_count", 0))),
                        "static_reference": c.get("static_reference") if static else None}
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"unreadable ADC channel list ({type(e).__name__}: {e})", path=cal_path,
                         field="raw_adc.channels") from None
    res = {k: v for k, v in cal.items() if k != "channels"}
    res["channels"] = out
    return res


def _load_raw(folder: Path, max_gap_s: float, calibration=None, static_s=None) -> Logs:
    from .init import detect_static  # local: init imports this module's Logs

    warnings: list[str] = []
    meta_path = folder / "meta.json"
    meta = _read_json(meta_path) if meta_path.exists() else {}
    p = folder / "raw_adc.parquet"
    raw = schema.read_table(p, "raw_adc")
    cal, cal_path = _load_calibration(folder, meta, calibration)
    cal = _normalize_calibration(cal, cal_path)
    chans = cal.get("channels")
    if not isinstance(chans, dict):
        raise InputError("expected an object 'channels' mapping quantity -> {channel, scale, zero}",
                         path=cal_path, field="channels")
    bits = cal.get("bits", 12)
    if isinstance(bits, bool) or not isinstance(bits, int) or not 1 <= bits <= 32:
        raise InputError(f"expected an integer number of bits 1..32, got {json.dumps(bits)[:40]}", path=cal_path,
                         field="bits")
    full = 2 ** bits
    t = np.asarray(raw["time_s"], float)
    conv: dict[str, np.ndarray] = {}
    spec: dict[str, tuple[int, float, object]] = {}
    for q in list(_RAW_REQUIRED) + ["b1", "b2", "odo"]:
        c = chans.get(q)
        if c is None:
            if q in _RAW_REQUIRED:
                raise InputError(f"no calibration for '{q}'", path=cal_path, field=f"channels.{q}")
            continue
        try:
            ch = int(c["channel"])
            scale = float(c["scale"])
        except (KeyError, TypeError, ValueError):
            raise InputError("expected {\"channel\": int, \"scale\": float[, \"zero\": count|\"static\"]}",
                             path=cal_path, field=f"channels.{q}") from None
        if not (0 <= ch <= 9) or not math.isfinite(scale) or scale == 0:
            raise InputError(f"channel must be 0..9 and scale finite non-zero (got {ch}, {scale})",
                             path=cal_path, field=f"channels.{q}")
        zero = c.get("zero", "static" if q.startswith(("gyro", "b")) else 0.0 if q == "odo" else None)
        ref = c.get("static_reference")
        if q.startswith("accel") and (zero is None or (zero == "static" and ref is None)):
            raise InputError("an accelerometer zero must be a bench-calibrated count, or \"static\" with the "
                             "static_reference (gravity in body axes) to add back", path=cal_path,
                             field=f"channels.{q}.zero")
        try:
            ref = 0.0 if ref is None else float(ref)
        except (TypeError, ValueError):
            raise InputError("static_reference must be a number", path=cal_path, field=f"channels.{q}") from None
        spec[q] = (ch, scale, zero, ref)
        counts = np.asarray(raw[f"ch{ch}"])
        if q != "odo" and ((counts < 0).any() or (counts >= full).any()):
            i = int(np.argmax((counts < 0) | (counts >= full)))
            raise InputError(f"count {int(counts[i])} outside the {bits}-bit range 0..{full - 1}", path=p,
                             field=f"ch{ch}", row=i)
    # the static segment for E(D_0): from the calibration/meta, else detected on the counts
    st = static_s if static_s is not None else cal.get("static_s", meta.get("static_s"))
    src_st = cal_path if static_s is None and "static_s" in cal else meta_path
    if st is not None and (isinstance(st, bool) or not isinstance(st, (int, float)) or not math.isfinite(st) or st < 0):
        raise InputError(f"expected a non-negative number of seconds, got {json.dumps(st)[:40]}", path=src_st,
                         field="static_s")
    ss = cal.get("static_samples")
    if st is None and ss is not None and (isinstance(ss, bool) or not isinstance(ss, int) or ss < 0):
        raise InputError(f"expected a non-negative integer, got {json.dumps(ss)[:40]}", path=cal_path,
                         field="static_samples")
    if st is not None:
        i_end = int(np.searchsorted(t, t[0] + float(st)))
    elif ss is not None:
        i_end = int(ss)
    else:
        g0 = np.stack([np.asarray(raw[f"ch{spec[f'gyro_{a}'][0]}"], float) * spec[f"gyro_{a}"][1] for a in _AX], 1)
        a0 = np.stack([np.asarray(raw[f"ch{spec[f'accel_{a}'][0]}"], float) * spec[f"accel_{a}"][1] for a in _AX], 1)
        i_end = detect_static(t, g0, a0)
    if i_end < 10:
        raise InputError(f"static segment at the start too short ({i_end} samples) for the zero offsets (eq. 32)",
                         path=p, field="time_s")
    for q, (ch, scale, zero, ref) in spec.items():
        counts = np.asarray(raw[f"ch{ch}"], float)
        if zero == "static":
            z = float(np.mean(counts[:i_end]))
        else:
            try:
                z = float(zero)
            except (TypeError, ValueError):
                raise InputError(f"zero must be a count or \"static\", got {zero!r}", path=cal_path,
                                 field=f"channels.{q}.zero") from None
        conv[q] = scale * (counts - z) + ref
    dt = np.diff(t, prepend=t[0] - (t[1] - t[0]))
    imu = {"time_s": t}
    for a in _AX:
        imu[f"gyro_{a}_radps"] = conv[f"gyro_{a}"]
        imu[f"accel_{a}_mps2"] = conv[f"accel_{a}"]
        imu[f"dtheta_{a}_rad"] = conv[f"gyro_{a}"] * dt
        imu[f"dvel_{a}_mps"] = conv[f"accel_{a}"] * dt
    imu = _clean_imu(imu, p, max_gap_s, warnings)
    pend = None
    if "b1" in conv and "b2" in conv:
        pend = {"time_s": t, "b1_rad": conv["b1"], "b2_rad": conv["b2"]}
    elif (folder / "pendulum.parquet").exists():
        pend = _read_optional(folder, "pendulum")
    odo = None
    if "odo" in conv:
        ticks = np.asarray(raw[f"ch{spec['odo'][0]}"], np.int64)
        odo = {"time_s": t, "odo_count": ticks - ticks[0], "odo_distance_m": conv["odo"] - conv["odo"][0]}
    elif (folder / "odometer.parquet").exists():
        odo = _read_optional(folder, "odometer")
    markers = _read_optional(folder, "markers")
    meta = dict(meta)
    meta["adc_zero_static_end_index"] = i_end
    meta["adc_calibration_source"] = str(cal_path)
    return Logs(imu, odo, pend, markers, meta, folder, "raw_adc", tuple(warnings))


# ----------------------------------------------------------------------------- KF-GINS text
_NUM = re.compile(r"[,\s]+")


def _load_kfgins(path: Path, max_gap_s: float) -> Logs:
    try:
        text = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", path=path) from None
    if b"\x00" in text[:4096]:
        raise InputError("binary content: not a KF-GINS text IMU file (expected 7 numeric columns per line)",
                         path=path)
    try:
        decoded = text.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("not UTF-8 text: not a KF-GINS text IMU file", path=path) from None
    a = None
    try:  # fast path (C parser); any irregularity falls through to the line-by-line check below
        import io as _io
        import warnings as _w

        with _w.catch_warnings():
            _w.simplefilter("ignore")
            a = np.loadtxt(_io.StringIO(decoded.replace(",", " ")), comments=("#", "%"), usecols=range(7),
                           ndmin=2, dtype=float)
        if a.shape[0] == 0:
            a = None
    except Exception:
        a = None
    if a is None:
        a = _parse_kfgins_lines(decoded, path)
    return _kfgins_to_logs(a, path, max_gap_s)


def _parse_kfgins_lines(decoded: str, path: Path) -> np.ndarray:
    rows = []
    lines = decoded.splitlines()
    for i, line in enumerate(lines, start=1):
        s = line.strip()
        if not s or s[0] in "#%":
            continue
        parts = [x for x in _NUM.split(s) if x]
        if len(parts) < 7:
            raise InputError(f"{len(parts)} columns, expected at least 7 (time, dtheta xyz [rad], dvel xyz [m/s])"
                             f"{' - truncated file?' if i == len(lines) else ''}", path=path, field=f"line {i}")
        try:
            rows.append([float(x) for x in parts[:7]])
        except ValueError:
            raise InputError(f"non-numeric value in the first 7 columns: {s[:60]!r}", path=path,
                             field=f"line {i}") from None
    if not rows:
        raise InputError("no data lines (expected 7 numeric columns per line)", path=path)
    return np.asarray(rows, dtype=float)


def _kfgins_to_logs(a: np.ndarray, path: Path, max_gap_s: float) -> Logs:
    warnings: list[str] = []
    t_src = a[:, 0]
    t0 = float(t_src[np.isfinite(t_src)][0]) if np.isfinite(t_src).any() else 0.0
    t = t_src - t0
    # FRD -> FLU: x unchanged, y and z negated
    sign = np.array([1.0, -1.0, -1.0])
    th = a[:, 1:4] * sign
    dv = a[:, 4:7] * sign
    d = np.diff(t)
    dtn = float(np.median(d[np.isfinite(d) & (d > 0)])) if np.any(np.isfinite(d) & (d > 0)) else float("nan")
    if not math.isfinite(dtn) or dtn <= 0:
        raise InputError("cannot determine the sampling interval from the time column", path=path, field="time")
    dt = np.diff(t, prepend=t[0] - dtn)
    dt = np.where(np.isfinite(dt) & (dt > 0), dt, dtn)
    imu = {"time_s": t}
    for j, ax in enumerate(_AX):
        imu[f"dtheta_{ax}_rad"] = th[:, j]
        imu[f"dvel_{ax}_mps"] = dv[:, j]
        imu[f"gyro_{ax}_radps"] = th[:, j] / dt
        imu[f"accel_{ax}_mps2"] = dv[:, j] / dt
    imu = _clean_imu(imu, path, max_gap_s, warnings)
    meta: dict = {"t0_source_s": t0, "source_format": "KF-GINS text (FRD increments)"}
    for side in (path.with_suffix(path.suffix + ".json"), path.with_suffix(".json"), path.parent / "meta.json"):
        if side.exists() and side != path:
            meta.update(_read_json(side))
            meta["meta_source"] = str(side)
            break
    return Logs(imu, None, None, None, meta, path, "kfgins", tuple(warnings))


def write_kfgins_text(path, time_s, dtheta_flu, dvel_flu) -> Path:
    """Write increments (body FLU) as a KF-GINS text IMU file (FRD), atomically."""
    import io as _io

    sign = np.array([1.0, -1.0, -1.0])
    a = np.column_stack([np.asarray(time_s, float), np.asarray(dtheta_flu) * sign, np.asarray(dvel_flu) * sign])
    buf = _io.StringIO()
    np.savetxt(buf, a, fmt="%.17g")
    return schema.write_text_atomic(path, buf.getvalue())


# ----------------------------------------------------------------------------- entry point
def load_logs(path, *, calibration=None, max_gap_s: float = DEFAULT_MAX_GAP_S, static_s=None) -> Logs:
    """Load logs from ``path`` (log folder, run folder, raw ADC folder or KF-GINS text file)."""
    import dataclasses

    logs = _load_any(path, calibration=calibration, max_gap_s=max_gap_s, static_s=static_s)
    src = Path(str(logs.source))
    folder = src if src.is_dir() else src.parent
    meta_path = logs.meta.get("meta_source") if isinstance(logs.meta.get("meta_source"), str) else folder / "meta.json"
    try:
        check_meta(logs.meta)
    except InputError as e:
        if e.path == "meta.json":
            raise InputError(e.message, path=meta_path, field=e.field) from None
        raise
    w = _check_aiding_times(logs, folder)
    if w:
        logs = dataclasses.replace(logs, warnings=tuple(logs.warnings) + tuple(w))
    return logs


def _check_aiding_times(logs, folder) -> list:
    """An aiding log (odometer, pendulum, markers) must overlap the IMU log in time: one that lies
    entirely outside it (a wrong clock or time base) is an error, a partial overlap a warning."""
    t = np.asarray(logs.imu["time_s"], float)
    t0, t1 = float(t[0]), float(t[-1])
    warnings = []
    for name, tab in (("odometer", logs.odometer), ("pendulum", logs.pendulum), ("markers", logs.markers)):
        if tab is None or len(tab["time_s"]) == 0:
            continue
        ta = np.asarray(tab["time_s"], float)
        a0, a1 = float(np.min(ta)), float(np.max(ta))
        span = max(t1 - t0, 1e-9)
        inside = np.count_nonzero((ta >= t0) & (ta <= t1))
        if inside == 0:
            raise InputError(f"no sample inside the IMU log's time span ({name} {a0:.3f} .. {a1:.3f} s, IMU "
                             f"{t0:.3f} .. {t1:.3f} s): a different clock or time base?",
                             path=folder / f"{name}.parquet", field="time_s")
        if name != "markers" and (a0 - t0 > 0.1 * span or t1 - a1 > 0.1 * span):
            warnings.append(f"{name} covers only {a0:.1f} .. {a1:.1f} s of the IMU log's {t0:.1f} .. {t1:.1f} s")
    return warnings


def _load_any(path, *, calibration=None, max_gap_s: float = DEFAULT_MAX_GAP_S, static_s=None) -> Logs:
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", path=p)
    if p.is_dir():
        for folder in (p, p / "logs"):
            if (folder / "imu.parquet").exists():
                return _load_schema(folder, max_gap_s)
            if (folder / "raw_adc.parquet").exists():
                return _load_raw(folder, max_gap_s, calibration, static_s)
        raise InputError("unknown log folder: expected imu.parquet (+ meta.json) or raw_adc.parquet, "
                         "in the folder or its logs/ subfolder", path=p)
    if p.suffix.lower() == ".parquet":
        if p.name == "raw_adc.parquet":
            return _load_raw(p.parent, max_gap_s, calibration, static_s)
        if p.name == "imu.parquet":
            return _load_schema(p.parent, max_gap_s)
        raise InputError("a single Parquet file must be imu.parquet or raw_adc.parquet of a log folder", path=p)
    head = p.read_bytes()[:4096]
    if head.startswith(b"PAR1"):
        raise InputError("a Parquet file: pass its log folder (imu.parquet + meta.json)", path=p)
    return _load_kfgins(p, max_gap_s)
