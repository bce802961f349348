"""The *matched* filter noise: an estimator ``NoiseModel`` derived from the simulator's TRUE sensor
parameters (the "matched configuration" of issue 8), and the factor-of-ten mis-set start of the tuner.

Mapping (true sensor model, datasheet units -> what the filter assumes, SI; via
``NoiseModel.from_datasheet`` so the unit conversions live in one place):

- gyro ARW N [deg/sqrt(h)]                       -> ``gyro_arw_radps_rthz``
- accelerometer white noise [ug/sqrt(Hz)]        -> ``accel_vrw_mps2_rthz``
- bias: the filter has one first-order Gauss-Markov process plus a random walk per sensor.
  sigma = sqrt(B^2 + b_on^2) with B the bias instability and b_on the turn-on bias, except that
  b_on is dropped when the logger removed it (raw-ADC static zero of the seed's eq. 32,
  ``meta.imu.calibration``); tau = the true longest correlation time; random walk = the true rate
  (acceleration) random walk K.
- odometer: encoder quantisation tick = 2 pi r / ticks_per_rev measured over one filter update
  interval (tick / dt / sqrt(6)); radius error -> the odometer-scale prior when it is non-zero.
- pendulum: white angle noise and 12-bit quantisation, sqrt(noise^2 + lsb^2 / 12).
- NHC and ZUPT are not sensor parameters; they keep the ``NoiseModel`` defaults.

Not represented in the filter (and so not in the matched model): scale factor, misalignment,
nonlinearity, g-sensitivity, band limit and saturation of the IMU, odometer slip, pendulum swing.

Why the pendulum swing is left out (issue 8 review, estimator with acceleration-compensated pendulums):
in the twin's runs the swing is the pybullet pendulum joints' motion (``sensor_model.pendulum.use_model``
is False, so the meta's ``natural_freq_hz`` / ``damping_ratio`` did NOT generate it). The twin pendulum's
free-swing parameters (twin.pig: length 0.08 m, 0.2 kg, damping 0.006 N m s/rad -> 1.76 Hz, damping
ratio 0.21, envelope time 1/(zeta w0) = 0.43 s) fix its bandwidth, but the amplitude is set by the
excitation (weld bumps, bends, speed changes), which is no sensor parameter; and measured on the truth
(joint angle minus atan2 of the ideal specific force, moving) the residual is 0.3-1.0 deg RMS (B2 up
to 3 deg on a bend-slip-family-v1 run) with a 1/e correlation time of 0.04-0.1 s, which the free-swing
envelope time does not predict. So no white-noise equivalent follows from the simulator's parameters
alone and the matched model keeps the angle sensor's noise only (about 0.056 deg, 5-50x below the
swing): a known weakness of this baseline, not patched by fitting. White-noise equivalents of a pig's
aiding errors measured on a twin truth belong in a separate, documented noise file (``--noise``).
"""
from __future__ import annotations

import dataclasses
import math

from estimator.config import NoiseModel

__all__ = ["matched_noise", "matched_noise_from_meta", "mis_set", "MIS_SET_PATTERNS", "IMU_FIELDS", "AID_FIELDS"]

IMU_FIELDS = ("gyro_arw_radps_rthz", "accel_vrw_mps2_rthz", "gyro_bias_sigma_radps", "gyro_bias_rw_radps_rts",
              "accel_bias_sigma_mps2", "accel_bias_rw_mps2_rts")
AID_FIELDS = ("odometer_mps", "nhc_mps", "pendulum_rad", "zupt_mps")


def matched_noise(imu, odometer=None, pendulum=None, *, update_rate_hz: float = 100.0,
                  turn_on_removed: bool = False) -> NoiseModel:
    """NoiseModel from true sensor models (sensors.models.ImuErrorModel, OdometerModel, PendulumModel)."""
    g, a = imu.gyro, imu.accel
    g_on = 0.0 if turn_on_removed else g.bias_turn_on_deg_h
    a_on = 0.0 if turn_on_removed else a.bias_turn_on_mg
    kw = {}
    if pendulum is not None:
        lsb = 0.0 if pendulum.lsb_deg is None else pendulum.lsb_deg
        kw["pendulum_rad"] = math.radians(math.hypot(pendulum.noise_deg, lsb / math.sqrt(12.0)))
    tick = None
    if odometer is not None:
        tick = 2.0 * math.pi * odometer.wheel_radius_m / odometer.ticks_per_rev
        if odometer.radius_error_ppm:
            kw["odo_scale_sigma"] = abs(odometer.radius_error_ppm) * 1e-6
    return NoiseModel.from_datasheet(
        gyro_arw_deg_rth=g.arw_deg_rth,
        gyro_bias_instability_deg_h=math.hypot(g.bias_instability_deg_h, g_on),
        gyro_bias_tau_s=g.bias_corr_time_s,
        gyro_bias_rw_deg_h_rth=g.rrw_deg_h_rth,
        accel_noise_ug_rthz=a.vrw_ug_rthz,
        accel_bias_instability_mg=math.hypot(a.bias_instability_ug * 1e-3, a_on),
        accel_bias_tau_s=a.bias_corr_time_s,
        accel_bias_rw_mg_rth=a.rrw_ug_rts * 1e-3 * 60.0,       # ug/sqrt(s) -> mg/sqrt(h)
        odometer_tick_m=tick, update_interval_s=1.0 / update_rate_hz, **kw)


def matched_noise_from_meta(meta: dict, *, update_rate_hz: float = 100.0) -> NoiseModel:
    """Matched NoiseModel from a simulated log's meta.json (``sensor_model`` written by sensors.logs)."""
    from navcore.errors import InputError
    from sensors.models import OdometerModel, PendulumModel
    from sensors.models import from_dict as imu_from_dict

    sm = meta.get("sensor_model")
    if not isinstance(sm, dict) or "imu" not in sm:
        raise InputError("no true sensor model in the log metadata (not a simulated run?)", field="sensor_model")

    def dc(cls, d):
        if d is None:
            return None
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items() if k in names})

    removed = str((meta.get("imu") or {}).get("calibration", "")).startswith("seed eq. 32")
    return matched_noise(imu_from_dict(sm["imu"]), dc(OdometerModel, sm.get("odometer")),
                         dc(PendulumModel, sm.get("pendulum")), update_rate_hz=update_rate_hz,
                         turn_on_removed=removed)


# "imu-down": the filter trusts the IMU 10x too much and the aiding sensors 10x too little (the
# damaging direction: it coasts on the INS); "imu-up" the opposite; "up"/"down" every field.
MIS_SET_PATTERNS = ("imu-down", "imu-up", "up", "down")


def mis_set(noise: NoiseModel, factor: float = 10.0, pattern: str = "imu-down",
            fields: tuple[str, ...] | None = None) -> NoiseModel:
    """``noise`` with each of ``fields`` (default: IMU_FIELDS + AID_FIELDS) multiplied or divided by ``factor``."""
    if pattern not in MIS_SET_PATTERNS:
        raise ValueError(f"pattern must be one of {MIS_SET_PATTERNS}, got {pattern!r}")
    fields = tuple(fields or IMU_FIELDS + AID_FIELDS)
    kw = {}
    for f in fields:
        if pattern == "up":
            e = 1
        elif pattern == "down":
            e = -1
        else:
            e = -1 if f in IMU_FIELDS else 1
            if pattern == "imu-up":
                e = -e
        kw[f] = getattr(noise, f) * factor ** e
    return dataclasses.replace(noise, **kw)
