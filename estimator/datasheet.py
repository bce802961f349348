"""Filter defaults derived from the IMU datasheet: one rule for every line, latitude and grade.

The log's ``meta.json`` names the IMU's specification, as ``imu_datasheet`` (real logs: write the
datasheet's figures there, field names below) or, for the twin's logs, ``sensor_model.imu`` (the
preset, i.e. its datasheet; the realisation of the errors, ``sensor_model.imu_realisation``, is
never read). Units are the datasheet's:

    gyro:  arw_deg_rth, bias_instability_deg_h, bias_corr_time_s, rrw_deg_h_rth, bias_turn_on_deg_h,
           range_deg_s, scale_factor_ppm, misalignment_mrad
    accel: vrw_ug_rthz, bias_instability_ug, bias_corr_time_s, rrw_ug_rts, bias_turn_on_mg, range_g,
           scale_factor_ppm, misalignment_mrad

The rule (``noise_model`` / ``initial_sigmas``), stated once:

- white noise: gyro ARW and accelerometer VRW as given;
- in-run bias: a first-order Gauss-Markov process with the bias instability as its stationary
  sigma and the datasheet's correlation time, plus the rate random walk as a random walk;
- unmodelled deterministic accelerometer errors (scale factor, misalignment) act on the signal: a
  misalignment delta turns gravity into a bias of delta g on the horizontal axes, a scale factor s
  a bias of s g on the vertical one. A pig's attitude changes little, so these are nearly constant:
  they widen the *initial* accelerometer bias sigma (root-sum-square with (misalignment + scale
  factor) g), not the bias process;
- initial gyro bias: what is left after the static segment of length T estimates it,
  sqrt((ARW / sqrt(T))^2 + BI^2); without a static segment the turn-on bias;
- initial accelerometer bias: the turn-on bias (levelling cannot tell a horizontal bias from
  tilt) and the misalignment / scale-factor term, unless the logger removed the static zero
  offsets (the seed's eq. 32: meta.json ``imu.static_reference``, which also removes the
  misalignment term at the static attitude), then what that leaves, sqrt((VRW / sqrt(T))^2 + BI^2);
- initial roll and pitch: the levelling error that bias gives, b_a / g, root-sum-square with the
  default 0.1 degree; heading: the launcher azimuth's 0.1 degree;
- aiding noise: what the pig does, not the IMU: the white-noise equivalents measured on the
  twin's truth (scenarios/noise/yang2012-mems-v1.yaml: odometer 0.05 m/s, NHC 0.05 m/s, pendulums
  1 degree at 100 Hz), the same for every grade;
- gyro scale factor and misalignment (s = scale_factor_ppm 1e-6 + misalignment_mrad 1e-3) act on
  the turn: a bend of angle Theta leaves an error of order s Theta, in tilt through the cross-axis
  terms. The tilt is observable (pendulums, NHC), so it is given room to be corrected: spread over
  the bend's epochs as process noise, s^2 Theta |dtheta| per epoch on roll and pitch, with Theta
  = 90 degrees (the largest single bend of a line: elbows) (``NoiseModel.gyro_scale_misalignment``),
  in epochs that turn (mean rate above 5 x the gyro's white noise over the epoch and 0.5 deg/s: the
  noise and vibration must not count as turning).
  The heading gets none: nothing but a surveyed fix observes it, and white noise cannot stand for
  the constant that the smoother between two fixes relies on;
- clipping: the gyro and accelerometer ranges (``range_deg_s``, ``range_g``) mark saturated
  samples (``clipping_mask``, per axis), whose rotation / velocity increments the filter then does
  not trust: each saturated sample of an axis adds (range dt)^2 times the length of its saturated
  run so far (a run of N samples: a coherent error of order N range dt) to the attitude / velocity
  process noise *about / along that body axis* (``clipping_variance``; the filter rotates it into
  the nav frame). A saturated z gyro in a horizontal elbow loses rotation about the pipe's bend
  axis, i.e. heading, not tilt: spread over all three axes it once let a pendulum "correct" the
  tilt by 48 degrees inside a 1.5D elbow (issue 13).

None of these values is chosen by looking at a scored run.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .config import InitialSigmas, NoiseModel

__all__ = ["Datasheet", "datasheet_from_meta", "noise_model", "initial_sigmas", "clipping_mask", "clipping_variance",
           "PIG_AIDING"]

_DEG = math.pi / 180.0
_G0 = 9.80665
# white-noise equivalents of pig behaviour at 100 Hz (scenarios/noise/yang2012-mems-v1.yaml, measured
# on the twin's yang2012-track-v1 truth): what the pig does, whatever the IMU
PIG_AIDING = {"odometer_mps": 0.05, "nhc_mps": 0.05, "pendulum_rad": 1.0 * _DEG, "zupt_mps": 0.005}
_GYRO = ("arw_deg_rth", "bias_instability_deg_h", "bias_corr_time_s", "rrw_deg_h_rth", "bias_turn_on_deg_h",
         "range_deg_s", "scale_factor_ppm", "misalignment_mrad", "g_sensitivity_deg_h_per_g")
_ACCEL = ("vrw_ug_rthz", "bias_instability_ug", "bias_corr_time_s", "rrw_ug_rts", "bias_turn_on_mg", "range_g",
          "scale_factor_ppm", "misalignment_mrad")
_REQUIRED = {"gyro": ("arw_deg_rth", "bias_instability_deg_h"), "accel": ("vrw_ug_rthz", "bias_instability_ug")}


@dataclass(frozen=True)
class Datasheet:
    """An IMU specification in datasheet units (missing optional figures are 0 / inf)."""

    name: str
    gyro: dict
    accel: dict


def _num(v, default):
    if v is None:
        return default
    try:
        x = float(v)
    except (TypeError, ValueError):
        return default
    return x if x == x else default


def datasheet_from_meta(meta) -> Datasheet | None:
    """The IMU datasheet of a log (``imu_datasheet`` or ``sensor_model.imu``), or None."""
    if not isinstance(meta, dict):
        return None
    d = meta.get("imu_datasheet")
    if not isinstance(d, dict):
        sm = meta.get("sensor_model")
        d = sm.get("imu") if isinstance(sm, dict) else None
    if not isinstance(d, dict) or not isinstance(d.get("gyro"), dict) or not isinstance(d.get("accel"), dict):
        return None
    for part, keys in _REQUIRED.items():
        if any(_num(d[part].get(k), None) is None for k in keys):
            return None
    gyro = {k: _num(d["gyro"].get(k), math.inf if k in ("bias_corr_time_s", "range_deg_s") else 0.0) for k in _GYRO}
    accel = {k: _num(d["accel"].get(k), math.inf if k in ("bias_corr_time_s", "range_g") else 0.0) for k in _ACCEL}
    return Datasheet(str(d.get("name", "imu")), gyro, accel)


def _gm(sigma, tau):
    """(sigma, tau) of a Gauss-Markov bias; tau inf keeps it a random constant."""
    return sigma, (tau if tau > 0 else math.inf)


def noise_model(ds: Datasheet, base: NoiseModel | None = None) -> NoiseModel:
    """The filter's noise model by the module's rule (aiding terms: ``PIG_AIDING`` over ``base``)."""
    g, a = ds.gyro, ds.accel
    b = base or NoiseModel()
    sg, tg = _gm(g["bias_instability_deg_h"] * _DEG / 3600.0, g["bias_corr_time_s"])
    sa, ta = _gm(a["bias_instability_ug"] * 1e-6 * _G0, a["bias_corr_time_s"])
    kw = dict(gyro_arw_radps_rthz=g["arw_deg_rth"] * _DEG / 60.0, gyro_bias_sigma_radps=sg, gyro_bias_tau_s=tg,
              gyro_bias_rw_radps_rts=g["rrw_deg_h_rth"] * _DEG / 3600.0 / 60.0,
              accel_vrw_mps2_rthz=a["vrw_ug_rthz"] * 1e-6 * _G0, accel_bias_sigma_mps2=sa, accel_bias_tau_s=ta,
              accel_bias_rw_mps2_rts=a["rrw_ug_rts"] * 1e-6 * _G0,
              gyro_scale_misalignment=g["scale_factor_ppm"] * 1e-6 + g["misalignment_mrad"] * 1e-3, **PIG_AIDING)
    return dataclasses.replace(b, **kw)


def initial_sigmas(ds: Datasheet, static_s: float, zero_offsets_removed: bool,
                   base: InitialSigmas | None = None) -> InitialSigmas:
    """Initial 1-sigma of the error state by the module's rule."""
    g, a = ds.gyro, ds.accel
    b = base or InitialSigmas()
    T = max(float(static_s or 0.0), 0.0)
    bi_g = g["bias_instability_deg_h"] * _DEG / 3600.0
    if T > 0:
        sg = math.hypot(g["arw_deg_rth"] * _DEG / 60.0 / math.sqrt(T), bi_g)
    else:
        sg = math.hypot(g["bias_turn_on_deg_h"] * _DEG / 3600.0, bi_g)
    bi_a = a["bias_instability_ug"] * 1e-6 * _G0
    if zero_offsets_removed and T > 0:
        sa = math.hypot(a["vrw_ug_rthz"] * 1e-6 * _G0 / math.sqrt(T), bi_a)
    else:
        unmod = (a["misalignment_mrad"] * 1e-3 + a["scale_factor_ppm"] * 1e-6) * _G0
        sa = math.hypot(math.hypot(a["bias_turn_on_mg"] * 1e-3 * _G0, unmod), bi_a)
    tilt = math.hypot(b.attitude_rad[0], sa / _G0)
    return dataclasses.replace(b, attitude_rad=(tilt, tilt, b.attitude_rad[2]), gyro_bias_radps=sg,
                               accel_bias_mps2=sa)


def clipping_mask(imu: dict, ds: Datasheet, fraction: float = 0.98) -> tuple[np.ndarray, np.ndarray]:
    """(gyro_clipped, accel_clipped): (n, 3) masks per IMU sample and body axis, True where the
    axis is at >= ``fraction`` of the datasheet range (``.any(axis=1)``: any axis)."""
    g_lim = ds.gyro["range_deg_s"] * _DEG * fraction
    a_lim = ds.accel["range_g"] * _G0 * fraction
    n = len(imu["time_s"])
    gc = np.zeros((n, 3), bool)
    ac = np.zeros((n, 3), bool)
    for i, ax in enumerate("xyz"):
        if math.isfinite(g_lim):
            gc[:, i] = np.abs(np.asarray(imu[f"gyro_{ax}_radps"], float)) >= g_lim
        if math.isfinite(a_lim):
            ac[:, i] = np.abs(np.asarray(imu[f"accel_{ax}_mps2"], float)) >= a_lim
    return gc, ac


def _run_lengths(mask: np.ndarray) -> np.ndarray:
    """For each True sample, its 1-based position in the current run of True samples (else 0)."""
    out = np.zeros(len(mask))
    if not mask.any():
        return out
    idx = np.flatnonzero(mask)
    starts = np.r_[True, np.diff(idx) > 1]
    run_start = np.maximum.accumulate(np.where(starts, np.arange(len(idx)), 0))
    out[idx] = np.arange(len(idx)) - run_start + 1
    return out


def clipping_variance(imu: dict, ds: Datasheet, k0: int, dec: int, n_ep: int) -> np.ndarray:
    """(n_ep, 6) extra process-noise variance of each epoch from its saturated samples (the
    interval ending at the epoch), per body axis: [attitude about x, y, z rad^2, velocity along x,
    y, z (m/s)^2]; for each axis the sum over its saturated samples of (range dt)^2 times their
    position in the axis' saturated run."""
    t = np.asarray(imu["time_s"], float)
    gc, ac = clipping_mask(imu, ds)
    out = np.zeros((n_ep, 6))
    if not (gc.any() or ac.any()):
        return out
    dt = np.diff(t, prepend=t[0])
    g_lim = ds.gyro["range_deg_s"] * _DEG
    a_lim = ds.accel["range_g"] * _G0
    per = np.zeros((len(t), 6))
    for i in range(3):
        if gc[:, i].any() and math.isfinite(g_lim):
            per[:, i] = (g_lim * dt) ** 2 * _run_lengths(gc[:, i])
        if ac[:, i].any() and math.isfinite(a_lim):
            per[:, 3 + i] = (a_lim * dt) ** 2 * _run_lengths(ac[:, i])
    # epoch j (> 0) covers samples k0 + (j-1) dec + 1 .. k0 + j dec
    c = np.vstack([np.zeros((1, 6)), np.cumsum(per, axis=0)])
    ends = k0 + dec * np.arange(n_ep)
    ends = np.minimum(ends, len(t) - 1)
    tot = c[ends + 1]
    out[1:] = tot[1:] - tot[:-1]
    return out
