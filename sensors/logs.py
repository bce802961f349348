"""Sensor logs of a run: ``write_logs(truth, cfg, seed, out_dir, meta)``.

Writes (atomically, via navcore.schema):

    out_dir/logs/imu.parquet        calibrated IMU (navcore 'imu')
    out_dir/logs/odometer.parquet   encoder counts and distance (navcore 'odometer')
    out_dir/logs/pendulum.parquet   B1 / B2 angles (navcore 'pendulum')
    out_dir/logs/markers.parquet    above-ground markers (navcore 'markers', empty without markers)
    out_dir/logs/raw_adc.parquet    the seed logger's 10 x 12-bit channels (navcore 'raw_adc'), if enabled
    out_dir/logs/meta.json          rates, units, launch point and azimuth, static segment, the full
                                    true sensor model and its per-run draws, ADC calibration
    out_dir/labels/odometer_slips.parquet  slip / lift-off labels: injected ones and the twin's own
                                    (from out_dir/labels/slips.parquet when the twin wrote it)

The scenario's ``sensors:`` section (``cfg``, all keys optional):

    imu:        preset name, or {preset: NAME, overrides: {gyro: {...}, accel: {...}, ...}}
                (fields of sensors.models.GyroErrors / AccelErrors / ImuErrorModel, datasheet units).
                Default yang2012-mems. The IMU runs at the truth's rate.
    odometer:   fields of sensors.models.OdometerModel (ticks_per_rev, wheel_radius_m, radius_error_ppm,
                delay_s, rate_hz, slip_rate_per_km, slip_ratio_range, slip_length_m_range,
                liftoff_rate_per_km, liftoff_length_m_range)
    pendulum:   fields of sensors.models.PendulumModel (offset_deg, scale_factor_ppm, noise_deg, lsb_deg,
                natural_freq_hz, damping_ratio, rate_hz, use_model)
    markers:    null / absent (no markers) or fields of sensors.models.MarkerModel
                (arclengths_m, spacing_m, survey_sigma_h_m, survey_sigma_v_m, detection_jitter_s)
    raw_adc:    "auto" (default: on for presets with an analog front end when the truth starts with a
                static segment), true (required: error without a static segment), false
    static_s:   length of the static segment at the start [s]; default: detected from the truth

With the raw ADC on, the calibrated IMU log is the seed's eq. 32 output: each inertial channel's
zero offset is taken from the static segment (which removes the turn-on bias) and the static
reference (Earth rate and gravity in body axes at the launch attitude) is added back; converting the
raw counts the same way reproduces it to within one LSB. Otherwise the calibrated IMU log is the
sensor's digital output (turn-on bias included).

Each sensor draws from its own named seed stream (navcore.seeds.stream): changing one sensor's
parameters leaves every other sensor's output byte-identical.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from navcore import schema
from navcore.errors import InputError

from .models import MarkerModel, OdometerModel, PendulumModel

CFG_KEYS = ("imu", "odometer", "pendulum", "markers", "raw_adc", "static_s")
STREAMS = ("imu.gyro.turn_on", "imu.gyro.white", "imu.gyro.bias", "imu.gyro.bias_fast", "imu.gyro.rw",
           "imu.accel.turn_on", "imu.accel.white", "imu.accel.bias", "imu.accel.bias_fast", "imu.accel.rw",
           "odometer.slip", "pendulum.turn_on", "pendulum.noise", "markers", "raw_adc.turn_on", "raw_adc.noise")


def _dataclass_from(cls, d, where):
    if d is None:
        d = {}
    if not isinstance(d, dict):
        raise InputError(f"expected a mapping of {cls.__name__} fields, got {type(d).__name__}", field=where)
    names = {f.name for f in dataclasses.fields(cls)}
    for k in d:
        if k not in names:
            raise InputError(f"unknown key (expected one of: {', '.join(sorted(names))})", field=f"{where}.{k}")
    kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
    try:
        return cls(**kw)
    except (TypeError, ValueError) as e:
        raise InputError(str(e), field=where) from None


def imu_model_from_cfg(c, rate_hz: float):
    from .models import AccelErrors, GyroErrors, ImuErrorModel
    from .presets import PRESETS, imu_preset

    if c is None:
        c = {}
    if isinstance(c, str):
        c = {"preset": c}
    if not isinstance(c, dict):
        raise InputError("expected a preset name or {preset, overrides}", field="sensors.imu")
    for k in c:
        if k not in ("preset", "overrides"):
            raise InputError("unknown key (expected preset, overrides)", field=f"sensors.imu.{k}")
    name = c.get("preset", "yang2012-mems")
    if name not in PRESETS:
        raise InputError(f"unknown IMU preset '{name}' (known: {', '.join(PRESETS)})", field="sensors.imu.preset")
    model = imu_preset(name)
    ov = dict(c.get("overrides") or {})
    allowed = {f.name for f in dataclasses.fields(ImuErrorModel)} - {"name"}
    for k, v in ov.items():
        if k not in allowed:
            raise InputError(f"unknown key (expected one of: {', '.join(sorted(allowed))})",
                             field=f"sensors.imu.overrides.{k}")
        if k in ("gyro", "accel"):
            _dataclass_from(GyroErrors if k == "gyro" else AccelErrors, v, f"sensors.imu.overrides.{k}")
    if "rate_hz" in ov and abs(float(ov["rate_hz"]) - rate_hz) > 1e-6 * rate_hz:
        raise InputError(f"IMU rate {ov['rate_hz']} Hz differs from the truth rate {rate_hz:.6g} Hz "
                         "(the IMU samples at the truth rate)", field="sensors.imu.overrides.rate_hz")
    model = model.replace(ov)
    return dataclasses.replace(model, rate_hz=rate_hz)


def check_config(cfg: dict | None, rate_hz: float) -> None:
    """Validate a scenario's ``sensors:`` section without a truth (raises InputError): the same key
    and value checks ``simulate_logs`` makes, so a bad section is found before the physics runs."""
    import math

    if cfg is not None and not isinstance(cfg, dict):
        raise InputError(f"expected a mapping, got {type(cfg).__name__}", field="sensors")
    cfg = dict(cfg or {})
    for k in cfg:
        if k not in CFG_KEYS:
            raise InputError(f"unknown key (expected one of: {', '.join(CFG_KEYS)})", field=f"sensors.{k}")
    model = imu_model_from_cfg(cfg.get("imu"), rate_hz)
    odo = _dataclass_from(OdometerModel, cfg.get("odometer"), "sensors.odometer")
    pen = _dataclass_from(PendulumModel, cfg.get("pendulum"), "sensors.pendulum")
    if cfg.get("markers") is not None:
        _dataclass_from(MarkerModel, cfg.get("markers"), "sensors.markers")
    raw_opt = cfg.get("raw_adc", "auto")
    if raw_opt not in ("auto", True, False) or isinstance(raw_opt, (int, float)) and not isinstance(raw_opt, bool):
        raise InputError(f"expected auto, true or false, got {raw_opt!r}", field="sensors.raw_adc")
    if raw_opt is True and model.analog is None:
        raise InputError(f"raw ADC logs need an IMU preset with an analog front end, '{model.name}' has none",
                         field="sensors.raw_adc")
    st = cfg.get("static_s")
    if st is not None and (isinstance(st, bool) or not isinstance(st, (int, float)) or not math.isfinite(st)
                           or st < 0):
        raise InputError(f"expected a non-negative number of seconds, got {st!r}", field="sensors.static_s")
    for name, m in (("odometer", odo), ("pendulum", pen)):
        r = getattr(m, "rate_hz", None)
        if r is not None:
            if isinstance(r, bool) or not isinstance(r, (int, float)) or not r > 0:
                raise InputError(f"expected a positive rate, got {r!r}", field=f"sensors.{name}.rate_hz")
            _stride(rate_hz, r, f"sensors.{name}.rate_hz")


def detect_static_samples(truth, speed_tol=1e-3, rate_tol=1e-4) -> int:
    """Number of samples at the start with the pig at rest (speed and body rate below tolerance)."""
    v = np.sqrt(sum(np.asarray(truth[f"vel_{a}_mps"]) ** 2 for a in "enu"))
    w = np.sqrt(sum(np.asarray(truth[f"omega_nb_{a}_radps"]) ** 2 for a in "xyz"))
    moving = (v > speed_tol) | (w > rate_tol)
    return int(np.argmax(moving)) if moving.any() else len(v)


def _stride(truth_rate, rate, where):
    k = truth_rate / rate
    if abs(k - round(k)) > 1e-6 or round(k) < 1:
        raise InputError(f"rate {rate} Hz must divide the truth rate {truth_rate:.6g} Hz", field=where)
    return int(round(k))


def _units(name):
    t = schema.TABLES[name]
    return {c.name: c.unit for c in t.columns}


def simulate_logs(truth: dict, cfg: dict | None, seed: int, twin_slips: dict | None = None,
                  hf: dict | None = None) -> tuple[dict, dict]:
    """All log tables (dict name -> table) and the meta.json content, without writing.

    ``twin_slips``: the twin's slip labels (navcore 'slips'), merged into the odometer labels.
    ``hf``: the twin's 'truth_hf' table (motion above the truth's band), sampled by the IMU (sensors.imu_hf).
    """
    from . import adc as adcmod
    from .imu import ideal_increments, interval_lengths
    from .imu_errors import synthesize_imu
    from .markers import simulate_markers
    from .odometer import simulate_odometer
    from .pendulum import simulate_pendulums

    cfg = dict(cfg or {})
    for k in cfg:
        if k not in CFG_KEYS:
            raise InputError(f"unknown key (expected one of: {', '.join(CFG_KEYS)})", field=f"sensors.{k}")
    t = np.asarray(truth["time_s"], dtype=float)
    if len(t) < 3:
        raise InputError("truth has fewer than 3 samples", field="time_s")
    dt_med = float(np.median(np.diff(t)))
    rate = 1.0 / dt_med
    model = imu_model_from_cfg(cfg.get("imu"), rate)
    odo = _dataclass_from(OdometerModel, cfg.get("odometer"), "sensors.odometer")
    pen = _dataclass_from(PendulumModel, cfg.get("pendulum"), "sensors.pendulum")
    mk = None if cfg.get("markers") is None else _dataclass_from(MarkerModel, cfg.get("markers"), "sensors.markers")
    raw_opt = cfg.get("raw_adc", "auto")
    if raw_opt not in ("auto", True, False):
        raise InputError(f"expected auto, true or false, got {raw_opt!r}", field="sensors.raw_adc")
    raw_on = (model.analog is not None) if raw_opt == "auto" else bool(raw_opt)
    if raw_on and model.analog is None:
        raise InputError(f"raw ADC logs need an IMU preset with an analog front end, '{model.name}' has none",
                         field="sensors.raw_adc")
    if cfg.get("static_s") is not None:
        n_static = int(np.searchsorted(t, t[0] + float(cfg["static_s"]), side="right"))
    else:
        n_static = detect_static_samples(truth)

    raw_note = None
    if raw_on and raw_opt == "auto" and n_static < 10:
        raw_on = False
        raw_note = (f"raw ADC log skipped: the truth starts with only {n_static} static samples "
                    "(the seed's zero offset needs a static segment); set sensors.raw_adc: true to require it")
    imu, realisation = synthesize_imu(truth, model, seed, return_info=True, hf=hf)
    tables = {}
    meta_imu = {"calibration": "sensor digital output (turn-on bias included)"}
    static_ref = None
    if raw_on:
        if n_static < 10:
            raise InputError(f"the truth starts with only {n_static} static samples; the raw ADC zero offset "
                             "needs a static segment (seed eq. 32)", field="sensors.static_s")
        a, b = ideal_increments(truth, 0, n_static)
        d0 = interval_lengths(t)[:n_static, None]
        ideal_static = np.concatenate([a / d0, b / d0], axis=1)
        meas = np.stack([imu[f"gyro_{x}_radps"] for x in "xyz"] + [imu[f"accel_{x}_mps2"] for x in "xyz"], -1)
        cal, static_ref = adcmod.static_zero_calibration(meas, ideal_static, n_static)
        dt = interval_lengths(t)
        for i, x in enumerate("xyz"):
            imu[f"gyro_{x}_radps"] = cal[:, i]
            imu[f"accel_{x}_mps2"] = cal[:, 3 + i]
            imu[f"dtheta_{x}_rad"] = cal[:, i] * dt
            imu[f"dvel_{x}_mps"] = cal[:, 3 + i] * dt
        meta_imu = {"calibration": "seed eq. 32: zero offset from the static segment, static reference added back",
                    "static_reference": static_ref.tolist()}
    else:
        meas = None
    tables["imu"] = imu

    odo_tab, slips, odo_info = simulate_odometer(truth, odo, seed, _stride(rate, odo.rate_hz, "sensors.odometer.rate_hz"),
                                                 twin_slips=twin_slips)
    tables["odometer"] = odo_tab
    tables["odometer_slips"] = slips
    f_b = None
    if pen.use_model or "b1_rad" not in truth:
        f_b = np.stack([truth[f"f_b_{x}_mps2"] for x in "xyz"], -1) if "f_b_x_mps2" in truth else \
            np.stack([synthesize_imu(truth, model, seed, ideal=True)[f"accel_{x}_mps2"] for x in "xyz"], -1)
    pend_tab, pend_info = simulate_pendulums(truth, pen, seed, f_b=f_b,
                                             stride=_stride(rate, pen.rate_hz, "sensors.pendulum.rate_hz"))
    tables["pendulum"] = pend_tab
    if mk is not None:
        mk_tab, mk_info = simulate_markers(truth, mk, seed)
    else:
        mk_tab, mk_info = _empty_markers()
    tables["markers"] = mk_tab
    adc_cal = None
    if raw_on:
        if abs(pen.rate_hz - rate) > 1e-6 * rate:
            raise InputError("the raw ADC samples the pendulums at the IMU rate; set pendulum.rate_hz to it",
                             field="sensors.pendulum.rate_hz")
        pend = np.stack([pend_tab["b1_rad"], pend_tab["b2_rad"]], -1)
        raw, adc_cal = adcmod.raw_adc_table(t, meas, pend, model.analog, seed, n_static, static_ref)
        tables["raw_adc"] = raw

    q0 = [float(truth[f"q_{a}"][0]) for a in "xyzw"]
    meta = {
        "schema_version": schema.SCHEMA_VERSION,
        "seed": int(seed),
        "rates_hz": {"imu": rate, "odometer": odo.rate_hz, "pendulum": pen.rate_hz,
                     **({"raw_adc": rate} if raw_on else {})},
        "units": {name: _units(name) for name in ("imu", "odometer", "pendulum", "markers", "raw_adc")},
        "launch": {"lat_rad": float(truth["lat_rad"][0]), "lon_rad": float(truth["lon_rad"][0]),
                   "height_m": float(truth["height_m"][0]),
                   "lat_deg": float(np.rad2deg(truth["lat_rad"][0])), "lon_deg": float(np.rad2deg(truth["lon_rad"][0])),
                   "azimuth_rad": float(truth["heading_rad"][0]), "azimuth_deg": float(np.rad2deg(truth["heading_rad"][0])),
                   "roll_rad": float(truth["roll_rad"][0]), "pitch_rad": float(truth["pitch_rad"][0]),
                   "q_nb": q0,
                   # pipeline chainage of the pig at launch: the estimator adds it to its bend arclengths
                   # (they are then chainage, comparable with the pipeline's labels)
                   "chainage_m": float(truth["arclength_m"][0])},
        "static_segment": {"samples": int(n_static), "duration_s": float(t[min(n_static, len(t) - 1)] - t[0])},
        "imu": meta_imu,
        "sensor_model": {"imu": model.to_dict(), "imu_realisation": realisation,
                         "odometer": dataclasses.asdict(odo), "odometer_info": odo_info,
                         "pendulum": dataclasses.asdict(pen), "pendulum_info": pend_info,
                         "markers": None if mk is None else dataclasses.asdict(mk), "markers_info": mk_info},
        "raw_adc": adc_cal,
        "raw_adc_note": raw_note,
        "streams": list(STREAMS),
        "cfg": cfg,
    }
    return tables, meta


def _empty_markers():
    return ({"marker_id": np.array([], dtype=object), "time_s": np.zeros(0), "arclength_m": np.zeros(0),
             "lat_rad": np.zeros(0), "lon_rad": np.zeros(0), "height_m": np.zeros(0),
             "sigma_h_m": np.zeros(0), "sigma_v_m": np.zeros(0)}, {"n_markers": 0})


def write_logs(truth: dict, cfg: dict, seed: int, out_dir: Path, meta: dict, hf: dict | None = None) -> dict:
    """Simulate every sensor and write out_dir/logs/* (see the module docstring); returns meta.json's dict.

    ``hf``: the run's 'truth_hf' table; None: out_dir/truth_hf.parquet when it exists (else none)."""
    out_dir = Path(out_dir)
    twin_labels = out_dir / "labels" / "slips.parquet"
    twin_slips = schema.read_table(twin_labels, "slips") if twin_labels.exists() else None
    if hf is None and (out_dir / "truth_hf.parquet").exists():
        hf = schema.read_table(out_dir / "truth_hf.parquet", "truth_hf")
    tables, m = simulate_logs(truth, cfg, seed, twin_slips=twin_slips, hf=hf)
    m = {**{k: v for k, v in (meta or {}).items() if k not in m}, **m}
    logs = out_dir / "logs"
    small = {k: m.get(k) for k in ("scenario", "seed") if k in m}
    for name in ("imu", "odometer", "pendulum", "markers", "raw_adc"):
        if name in tables:
            schema.write_table(logs / f"{name}.parquet", name, tables[name], metadata=small)
    schema.write_table(out_dir / "labels" / "odometer_slips.parquet", "slips", tables["odometer_slips"],
                       metadata=small)
    schema.write_json_atomic(logs / "meta.json", m)
    return m
