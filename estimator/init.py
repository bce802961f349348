"""Static initialization: static-segment detection, levelling, gyro bias, heading from metadata.

A MEMS gyro cannot find north (its bias is far above the Earth rate), so heading comes from the
log's metadata (the launcher azimuth) or from an ``--initial`` CSV; roll and pitch come from the
mean specific force over the static segment at the start of the log (levelling), and the gyro
bias is the mean gyro output there minus the Earth rate resolved in body axes. An accelerometer
bias cannot be separated from tilt while static; it is initialised to zero (the filter estimates it).
"""
from __future__ import annotations

import csv
import io as _io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from navcore import geodesy as geo
from navcore import rotations as rot
from navcore.errors import InputError

from .mechanization import NavState

__all__ = ["InitResult", "detect_static", "level", "initialize", "read_initial_csv", "INITIAL_CSV_FIELDS"]

INITIAL_CSV_FIELDS = ("time_s", "lat_deg", "lon_deg", "height_m", "vel_e", "vel_n", "vel_u",
                      "roll_deg", "pitch_deg", "heading_deg")
MIN_STATIC_S = 1.0
MAX_INITIAL_SPEED_MPS = 50.0      # --initial: faster than any pig (and than the 10 m/s the twin simulates)
LEVEL_MARGIN_S = 0.5


@dataclass(frozen=True)
class InitResult:
    state: NavState
    gyro_bias: np.ndarray          # rad/s, body
    accel_bias: np.ndarray         # m/s^2, body
    static_end_index: int          # samples [0, static_end_index) are static (0: none)
    notes: tuple[str, ...] = field(default=())
    start_index: int = 0           # IMU row of ``state.time_s``
    static_source: str = ""        # 'option' | 'metadata' | 'detected' | 'off'
    static_s: float = 0.0          # length of the static segment used [s] (0: none)
    detected_static_s: float | None = None   # what the detector finds (also when the length was given)


def _moving_average(x, n):
    """Centred moving average of (N, 3) over n samples, edges replicated (no zero padding)."""
    if n <= 1:
        return x
    pad = n // 2
    xp = np.concatenate([np.repeat(x[:1], pad, axis=0), x, np.repeat(x[-1:], n - 1 - pad, axis=0)], axis=0)
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), xp]), axis=0)
    return (c[n:] - c[:-n]) / n


def detect_static(time_s, gyro, accel, odo_time=None, odo_distance=None, *, ref_s: float = 1.0,
                  window_s: float = 0.1, accel_floor: float = 0.01, gyro_floor: float = 1e-3) -> int:
    """End index (exclusive) of the static segment at the start of the log; 0 if there is none.

    The first ``ref_s`` seconds give the reference mean and noise; the log is static while the
    ``window_s`` moving averages of accelerometer and gyro stay within 6 sigma of the reference
    mean (at least ``accel_floor`` m/s^2, ``gyro_floor`` rad/s), and, if an odometer is given, until
    it has moved 2 mm.

    The onset of motion is then located without averaging it in: from the first window that crosses
    the threshold, the search walks back while the window average still differs from the reference
    by more than 3 sigma of a window mean (for a noise-free log: by anything above round-off), which
    finds the first window that touches the motion; the onset is that window's last sample. On a
    noisy log the end is pulled back by one more window (a slow onset hides in the noise). A
    noise-free log that rests for exactly T s gives T s.
    """
    t = np.asarray(time_s, float)
    g = np.asarray(gyro, float)
    a = np.asarray(accel, float)
    n = len(t)
    if n < 4:
        return 0
    dt = float(np.median(np.diff(t)))
    win = max(1, int(round(window_s / dt)))
    n0 = min(n, max(win * 2, int(round(ref_s / dt))))
    ref_a, sd_a = a[:n0].mean(0), a[:n0].std(0)
    ref_g, sd_g = g[:n0].mean(0), g[:n0].std(0)
    # a "reference" that already moves is no static segment at all
    if np.max(sd_a) > 0.3 or np.max(sd_g) > 0.03:
        return 0
    thr_a = np.maximum(6.0 * sd_a / math.sqrt(win), accel_floor)
    thr_g = np.maximum(6.0 * sd_g / math.sqrt(win), gyro_floor)
    ma = _moving_average(a, win)
    mg = _moving_average(g, win)
    dev = np.maximum(np.max(np.abs(ma - ref_a) / thr_a, axis=1), np.max(np.abs(mg - ref_g) / thr_g, axis=1))
    moving = dev > 1.0
    moving[:min(n, win)] = False       # edge windows repeat the first sample (its noise x win/2)
    odo_k = n
    if odo_time is not None and odo_distance is not None and len(odo_time) > 1:
        od = np.asarray(odo_distance, float) - float(odo_distance[0])
        mv = np.flatnonzero(np.abs(od) > 0.002)
        if len(mv):
            m = int(mv[0])
            while m > 0 and abs(od[m - 1]) > 5e-4:        # back to the last reading before the wheel turned
                m -= 1
            # IMU samples before that reading (one odometer interval of margin for the odometer's delay)
            odo_k = int(np.searchsorted(t, float(odo_time[max(m - 1, 0)]), side="left"))
    if not moving.any():
        return odo_k
    c = int(np.argmax(moving))
    # noise of a window mean (round-off level for a noise-free log)
    eps_a = 1e-9 * (1.0 + np.abs(ref_a))
    eps_g = 1e-12 * (1.0 + np.abs(ref_g))
    noisy = bool(np.max(sd_a / eps_a) > 1e3 or np.max(sd_g / eps_g) > 1e3)
    zw = np.maximum(np.max(np.abs(ma - ref_a) / (3.0 * sd_a / math.sqrt(win) + eps_a), axis=1),
                    np.max(np.abs(mg - ref_g) / (3.0 * sd_g / math.sqrt(win) + eps_g), axis=1))
    k = c
    while k > win and zw[k - 1] > 1.0:
        k -= 1
    pad = win // 2
    onset = k + (win - 1 - pad)        # the first sample of motion in the first window touching it
    if noisy:
        # a slow onset stays below the noise for a while: extrapolate the deviation back to zero as if
        # it grew quadratically from the onset (earlier than the truth for a linear or faster rise)
        r = math.sqrt(max(float(zw[c]), 1.0))
        extra = (c - k) / (r - 1.0) if r > 1.2 else 5.0 * (c - k)
        onset -= win + int(min(extra, 2.0 / dt))
    if k <= win:                       # moving from the reference on: no static segment
        return 0
    return int(min(max(0, onset), c + win, odo_k))


def level(mean_specific_force) -> tuple[float, float]:
    """(roll, pitch) from the mean specific force at rest: f_b = g * C_nb[2, :]."""
    fx, fy, fz = (float(x) for x in mean_specific_force)
    return math.atan2(fy, fz), math.atan2(fx, math.hypot(fy, fz))


def read_initial_csv(path) -> dict:
    """The one-row ``--initial`` CSV (degrees at the boundary) -> dict of SI values."""
    p = Path(path)
    if not p.exists():
        raise InputError("initial-state file not found", path=p)
    if not p.is_file():
        raise InputError("initial-state file is not a regular file", path=p)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(1 << 20)
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("not a text CSV file", path=p) from None
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", path=p) from None
    if "\x00" in text:
        raise InputError("not a text CSV file (NUL byte)", path=p)
    try:
        rows = [r for r in csv.reader(_io.StringIO(text)) if r and any(c.strip() for c in r)]
    except csv.Error as e:
        raise InputError(f"not a valid CSV file ({e})", path=p) from None
    if not rows:
        raise InputError(f"empty; expected a header {', '.join(INITIAL_CSV_FIELDS)} and one row", path=p)
    header = [h.strip() for h in rows[0]]
    for f in INITIAL_CSV_FIELDS:
        if f not in header:
            raise InputError(f"missing column (expected header {', '.join(INITIAL_CSV_FIELDS)})", path=p, field=f)
    if len(rows) != 2:
        raise InputError(f"expected exactly one data row, found {len(rows) - 1}", path=p)
    vals = {}
    for f in INITIAL_CSV_FIELDS:
        j = header.index(f)
        try:
            v = float(rows[1][j])
        except (IndexError, ValueError):
            raise InputError("not a number", path=p, field=f, row=1) from None
        if not math.isfinite(v):
            raise InputError("not finite", path=p, field=f, row=1)
        vals[f] = v
    if not -90.0 <= vals["lat_deg"] <= 90.0:
        raise InputError(f"latitude {vals['lat_deg']} outside [-90, 90]", path=p, field="lat_deg", row=1)
    if not -90.0 <= vals["pitch_deg"] <= 90.0:
        raise InputError(f"pitch {vals['pitch_deg']} outside [-90, 90]", path=p, field="pitch_deg", row=1)
    speed = math.sqrt(vals["vel_e"] ** 2 + vals["vel_n"] ** 2 + vals["vel_u"] ** 2)
    if speed > MAX_INITIAL_SPEED_MPS:
        raise InputError(f"initial speed {speed:g} m/s above {MAX_INITIAL_SPEED_MPS:g} m/s (a pipeline pig; "
                         "velocities are in m/s)", path=p, field="vel_e" if abs(vals["vel_e"]) >= speed / 2 else
                         "vel_n" if abs(vals["vel_n"]) >= speed / 2 else "vel_u", row=1)
    if not -1.0e4 <= vals["height_m"] <= 1.0e5:
        raise InputError(f"height {vals['height_m']} m outside [-10 km, 100 km]", path=p, field="height_m", row=1)
    if not -360.0 <= vals["lon_deg"] <= 360.0:
        raise InputError(f"longitude {vals['lon_deg']} outside [-360, 360]", path=p, field="lon_deg", row=1)
    return {
        "time_s": vals["time_s"], "lat_rad": math.radians(vals["lat_deg"]), "lon_rad": math.radians(vals["lon_deg"]),
        "height_m": vals["height_m"], "vel_n": np.array([vals["vel_e"], vals["vel_n"], vals["vel_u"]]),
        "roll_rad": math.radians(vals["roll_deg"]), "pitch_rad": math.radians(vals["pitch_deg"]),
        "heading_rad": math.radians(vals["heading_deg"]) % (2 * math.pi),
    }


def _static_reference(meta: dict):
    """Gyro part (3,) of meta['imu']['static_reference'] (what the gyros sense while static), or None."""
    imu = meta.get("imu") if isinstance(meta, dict) else None
    ref = imu.get("static_reference") if isinstance(imu, dict) else None
    try:
        r = np.asarray(ref, dtype=float).reshape(-1)[:3] if ref is not None else None
    except (TypeError, ValueError):
        return None
    return r if r is not None and r.shape == (3,) and np.all(np.isfinite(r)) else None


def _rates(logs):
    imu = logs.imu
    g = np.stack([np.asarray(imu[f"gyro_{a}_radps"], float) for a in "xyz"], 1)
    a = np.stack([np.asarray(imu[f"accel_{a}_mps2"], float) for a in "xyz"], 1)
    return np.asarray(imu["time_s"], float), g, a


def initialize(logs, static_s=None, initial_csv=None) -> InitResult:
    """Initial navigation state and sensor biases for ``logs`` (an ``estimator.io.Logs``)."""
    from .io import launch_from_meta, meta_value

    t, gyro, accel = _rates(logs)
    notes: list[str] = []
    # ---- static segment: --static-s wins, then the metadata, else detected
    source = "option" if static_s is not None else ""
    if static_s is None:
        static_s = meta_value(logs.meta, "static", "s")
        source = "metadata" if static_s is not None else ""
    if static_s is None and isinstance(logs.meta.get("static_segment"), dict):
        seg = logs.meta["static_segment"]
        if seg.get("duration_s") is not None:
            static_s = float(seg["duration_s"])
        elif seg.get("samples") is not None:
            static_s = float(t[min(int(seg["samples"]), len(t) - 1)] - t[0])
        source = "metadata" if static_s is not None else ""
    odo = logs.odometer
    i_det = detect_static(t, gyro, accel, None if odo is None else odo["time_s"],
                          None if odo is None else odo["odo_distance_m"])
    det_s = float(t[i_det - 1] - t[0]) if i_det > 0 else 0.0
    span = float(t[-1] - t[0])
    if static_s is not None:
        static_s = float(static_s)
        if static_s > span + 1.0:          # (a log that is static throughout may say so)
            where = {"option": dict(field="--static-s"),
                     "metadata": dict(path=Path(str(logs.source)) / "meta.json", field="static_s")}[source]
            raise InputError(f"static segment of {static_s:g} s is longer than the IMU log ({span:.3f} s)", **where)
        i_end = int(np.searchsorted(t, t[0] + static_s, side="right"))
        notes.append(f"static segment {static_s:.2f} s given ({'--static-s' if source == 'option' else 'metadata'}); "
                     f"the detector finds {det_s:.2f} s")
        if static_s > det_s + 1.0 and static_s > 0:
            notes.append(f"WARNING: the IMU or odometer moves at t={t[min(i_det, len(t) - 1)] - t[0]:.2f} s, inside the "
                         f"given static segment of {static_s:.2f} s: levelling and gyro bias include motion")
    else:
        source = "detected"
        i_end = i_det
        notes.append(f"static segment detected: {det_s:.2f} s ({i_end} samples; onset of motion excluded)")
    if static_s is not None and static_s == 0:
        source = "off"
    have_static = i_end > 0 and (t[min(i_end, len(t)) - 1] - t[0]) >= MIN_STATIC_S
    # levelling and gyro bias use the static segment minus its last LEVEL_MARGIN_S (creep before the
    # launch would tilt the levelling: 1e-8 rad of tilt is already ~1 cm of Schuler error after 500 s)
    dt_med = float(np.median(np.diff(t)))
    i_lev = i_end
    if have_static and (i_end * dt_med) > MIN_STATIC_S + LEVEL_MARGIN_S:
        i_lev = i_end - int(round(LEVEL_MARGIN_S / dt_med))
    if not have_static:
        notes.append("no usable static segment (< %.1f s): no levelling, gyro bias 0" % MIN_STATIC_S)

    # ---- position, velocity, attitude
    if initial_csv is not None:
        ini = read_initial_csv(initial_csv)
        k = int(np.argmin(np.abs(t - ini["time_s"])))
        dt = float(np.median(np.diff(t)))
        if abs(t[k] - ini["time_s"]) > 0.5 * dt:
            raise InputError(f"time_s {ini['time_s']} is not within the IMU log ({t[0]:.3f} .. {t[-1]:.3f} s)",
                             path=initial_csv, field="time_s", row=1)
        state = NavState.from_euler(float(t[k]), ini["lat_rad"], ini["lon_rad"], ini["height_m"], ini["vel_n"],
                                    ini["roll_rad"], ini["pitch_rad"], ini["heading_rad"])
        notes.append(f"initial state from {initial_csv}: position, velocity and attitude (no levelling, "
                     "no launcher azimuth)")
        start = k
    else:
        lat, lon, h, az = launch_from_meta(logs.meta)
        src = logs.source if logs.format != "kfgins" else logs.source
        for name, v in (("launch_lat_rad", lat), ("launch_lon_rad", lon), ("launcher_azimuth_rad", az)):
            if v is None:
                raise InputError(f"no {name} (or _deg) in the log metadata; give --initial FILE", path=src,
                                 field=name)
        if h is None:
            h = 0.0
            notes.append("no launch_height_m in metadata: 0 m assumed")
        if have_static:
            roll, pitch = level(accel[:i_lev].mean(0))
            notes.append(f"levelled: roll {math.degrees(roll):.3f} deg, pitch {math.degrees(pitch):.3f} deg")
        else:
            roll = pitch = 0.0
        state = NavState.from_euler(float(t[0]), lat, lon, h, np.zeros(3), roll, pitch, az % (2 * math.pi))
        notes.append(f"heading {math.degrees(az % (2 * math.pi)):.3f} deg from the launcher azimuth")
        start = 0

    # ---- gyro bias: mean gyro over the static segment minus the Earth rate in body axes
    ref = _static_reference(logs.meta)
    if have_static and ref is not None:
        # the log was already zero-calibrated over its static segment with the static reference added
        # back (seed eq. 32 as the sensors package / logger does it): the residual bias is the static
        # mean minus that reference; the Earth-rate model would mistake any real creep for bias
        gyro_bias = gyro[:i_end].mean(0) - ref     # the calibration's own window: no margin
        notes.append("gyro bias relative to the log's static reference (eq. 32 calibrated log): "
                     + ", ".join(f"{math.degrees(b) * 3600:.1f}" for b in gyro_bias) + " deg/h")
    elif have_static:
        c_nb = rot.dcm_from_quat(state.q_nb)
        w_ie_b = c_nb.T @ geo.earth_rate_n(state.lat_rad)
        gyro_bias = gyro[:i_lev].mean(0) - w_ie_b
        notes.append("gyro bias from the static segment: " + ", ".join(f"{math.degrees(b) * 3600:.1f}"
                                                                      for b in gyro_bias) + " deg/h")
    else:
        gyro_bias = np.zeros(3)
    if initial_csv is not None:
        if have_static:
            notes.append(f"with --initial: gyro bias from the static segment 0 .. {t[i_end - 1] - t[0]:.2f} s "
                         f"({source}) applied; accelerometer bias 0 (estimated by the filter); "
                         "--static-s 0 applies no bias")
        else:
            notes.append("with --initial: no static segment, gyro and accelerometer biases 0")
    st_used = float(t[i_end - 1] - t[0]) if have_static else 0.0
    return InitResult(state, np.asarray(gyro_bias, float), np.zeros(3), int(i_end if have_static else 0),
                      tuple(notes), int(start), "off" if source == "off" else (source if have_static else "none"),
                      st_used, det_s)
