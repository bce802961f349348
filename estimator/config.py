"""Estimator configuration: what the filter does (``EstimatorConfig``) and what it ASSUMES about the
sensors (``NoiseModel``).

Everything is SI + radians. ``NoiseModel`` is the filter's noise *assumption*; it is deliberately
separate from the sensor models that generate synthetic logs, so a mismatched (realistic) filter
can be studied. ``NoiseModel.from_datasheet`` converts datasheet units (deg/sqrt(h), deg/h, mg,
ug/sqrt(Hz), ...) once, at the edge, into a matched model.

Noise meanings (continuous-time, white-noise densities as square roots of PSDs):

- ``gyro_arw_radps_rthz``   angle random walk, rad/s/sqrt(Hz) (= rad/sqrt(s))
- ``accel_vrw_mps2_rthz``   velocity random walk, m/s^2/sqrt(Hz) (= m/s/sqrt(s))
- ``gyro_bias_sigma_radps`` / ``gyro_bias_tau_s``: first-order Gauss-Markov bias (stationary
  sigma, correlation time); ``tau = inf`` makes it a random constant plus the random walk
  ``gyro_bias_rw_radps_rts`` (rad/s/sqrt(s)). Same for the accelerometer.
- ``odometer_mps``: 1-sigma of the odometer speed over one update interval;
  ``nhc_mps``: 1-sigma of the lateral / vertical body velocity (pig in a pipe);
  ``pendulum_rad``: 1-sigma of (pendulum angle - attitude function), swing included;
  ``pendulum_b1_extra_rad``: added (root-sum-square) to B1 only, whose x-z plane also sees the
  along-track acceleration (a_x / g) of a pig that surges;
  ``zupt_mps``: 1-sigma of the velocity while standing still;
  ``odo_scale_sigma``: prior 1-sigma of the odometer scale error (when it is estimated) and
  ``odo_scale_rw_rts`` its random walk (1/sqrt(s)).
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path

from navcore.errors import InputError

__all__ = ["NoiseModel", "EstimatorConfig", "InitialSigmas"]

_DEG = math.pi / 180.0
_G0 = 9.80665


def _check_positive(obj, allow_zero=(), allow_inf=()):
    for f in fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        if not (v == v):  # NaN
            raise ValueError(f"{type(obj).__name__}.{f.name} is NaN")
        if math.isinf(v) and f.name not in allow_inf:
            raise ValueError(f"{type(obj).__name__}.{f.name} must be finite")
        if v < 0 or (v == 0 and f.name not in allow_zero):
            raise ValueError(f"{type(obj).__name__}.{f.name} must be > 0 (got {v})")


# datasheet-unit inputs of NoiseModel.from_datasheet and their defaults (None: not given)
DATASHEET_DEFAULTS = {"accel_vrw_mps_rth": None, "accel_noise_ug_rthz": None, "accel_bias_instability_mg": 1.0,
                      "gyro_bias_tau_s": math.inf, "accel_bias_tau_s": math.inf, "gyro_bias_rw_deg_h_rth": 0.0,
                      "accel_bias_rw_mg_rth": 0.0, "odometer_tick_m": None, "odometer_slip_sigma_mps": 0.0,
                      "update_interval_s": 0.01}


@dataclass(frozen=True)
class NoiseModel:
    """What the filter assumes about the sensors (SI)."""

    gyro_arw_radps_rthz: float = 0.3 * _DEG / 60.0          # 0.3 deg/sqrt(h)
    accel_vrw_mps2_rthz: float = 0.05 / 60.0               # 0.05 m/s/sqrt(h)
    gyro_bias_sigma_radps: float = 10.0 * _DEG / 3600.0    # 10 deg/h
    gyro_bias_tau_s: float = math.inf
    gyro_bias_rw_radps_rts: float = 1e-6
    accel_bias_sigma_mps2: float = 1e-3 * _G0              # 1 mg
    accel_bias_tau_s: float = math.inf
    accel_bias_rw_mps2_rts: float = 1e-5
    odometer_mps: float = 0.05
    nhc_mps: float = 0.02
    pendulum_rad: float = 0.5 * _DEG
    pendulum_b1_extra_rad: float = 0.0                     # B1 only (x-z plane): along-track acceleration / swing
    zupt_mps: float = 0.005
    odo_scale_sigma: float = 0.01
    odo_scale_rw_rts: float = 1e-5
    # gyro scale factor + misalignment (dimensionless): a turn of up to 90 degrees leaves a tilt error
    # of this times the angle, spread as roll / pitch process noise s^2 (pi/2) |dtheta| per epoch (0: off)
    gyro_scale_misalignment: float = 0.0
    # straight joints (estimator.observations.straight_joint): the pig's axis at one end of a window
    # against the joint's mean axis (joint straightness + body tilt in the cups), one sigma
    joint_axis_rad: float = 0.05 * _DEG
    # the angular misalignment at one girth weld (construction "dogleg"), one sigma: what a span of joints
    # turns by per weld inside it (assumed: the low end of the 0.1-0.5 deg field-weld fit-up range)
    joint_dogleg_rad: float = 0.1 * _DEG

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, float(getattr(self, f.name)))
        _check_positive(self, allow_zero={"pendulum_b1_extra_rad", "gyro_bias_rw_radps_rts", "accel_bias_rw_mps2_rts", "odo_scale_rw_rts",
                                          "gyro_scale_misalignment", "joint_dogleg_rad",
                                          "gyro_bias_sigma_radps", "accel_bias_sigma_mps2"},
                        allow_inf={"gyro_bias_tau_s", "accel_bias_tau_s"})

    # ------------------------------------------------------------------ derived quantities
    def bias_psd(self, which: str) -> float:
        """PSD of the bias driving noise (units^2/s): 2 sigma^2/tau (Gauss-Markov) + rw^2."""
        if which == "gyro":
            s, tau, rw = self.gyro_bias_sigma_radps, self.gyro_bias_tau_s, self.gyro_bias_rw_radps_rts
        else:
            s, tau, rw = self.accel_bias_sigma_mps2, self.accel_bias_tau_s, self.accel_bias_rw_mps2_rts
        gm = 0.0 if math.isinf(tau) else 2.0 * s * s / tau
        return gm + rw * rw

    # ------------------------------------------------------------------ datasheet helper
    @classmethod
    def from_datasheet(cls, **sheet) -> "NoiseModel":
        """A matched noise model from datasheet-unit parameters (keywords; defaults in
        ``DATASHEET_DEFAULTS``).

        gyro ARW ``gyro_arw_deg_rth`` [deg/sqrt(h)], gyro bias instability
        ``gyro_bias_instability_deg_h`` [deg/h] (the Gauss-Markov sigma, or the constant-bias prior
        when ``gyro_bias_tau_s`` is inf), gyro bias random walk ``gyro_bias_rw_deg_h_rth``
        [deg/h/sqrt(h)]; accelerometer VRW ``accel_vrw_mps_rth`` [m/s/sqrt(h)] or noise density
        ``accel_noise_ug_rthz`` [ug/sqrt(Hz)] (exactly one), bias instability
        ``accel_bias_instability_mg`` [mg], bias random walk ``accel_bias_rw_mg_rth`` [mg/sqrt(h)];
        odometer tick ``odometer_tick_m`` [m] (quantisation noise of a speed measured over
        ``update_interval_s``: tick / dt / sqrt(6) for two independent uniform end-point errors,
        root-sum-squared with ``odometer_slip_sigma_mps``). Any other NoiseModel field (SI) is
        passed through.
        """
        d = dict(DATASHEET_DEFAULTS)
        d.update(sheet)
        if "gyro_arw_deg_rth" not in d or "gyro_bias_instability_deg_h" not in d:
            raise ValueError("from_datasheet needs gyro_arw_deg_rth and gyro_bias_instability_deg_h")
        keys = ("gyro_arw_deg_rth", "gyro_bias_instability_deg_h", "accel_vrw_mps_rth", "accel_noise_ug_rthz",
                "accel_bias_instability_mg", "gyro_bias_tau_s", "accel_bias_tau_s", "gyro_bias_rw_deg_h_rth",
                "accel_bias_rw_mg_rth", "odometer_tick_m", "odometer_slip_sigma_mps", "update_interval_s")
        (gyro_arw_deg_rth, gyro_bias_instability_deg_h, accel_vrw_mps_rth, accel_noise_ug_rthz,
         accel_bias_instability_mg, gyro_bias_tau_s, accel_bias_tau_s, gyro_bias_rw_deg_h_rth,
         accel_bias_rw_mg_rth, odometer_tick_m, odometer_slip_sigma_mps, update_interval_s) = (d.pop(k) for k in keys)
        kwargs = d
        if (accel_vrw_mps_rth is None) == (accel_noise_ug_rthz is None):
            raise ValueError("give exactly one of accel_vrw_mps_rth, accel_noise_ug_rthz")
        vrw = (accel_vrw_mps_rth / 60.0) if accel_vrw_mps_rth is not None else accel_noise_ug_rthz * 1e-6 * _G0
        d = dict(
            gyro_arw_radps_rthz=gyro_arw_deg_rth * _DEG / 60.0,
            accel_vrw_mps2_rthz=vrw,
            gyro_bias_sigma_radps=gyro_bias_instability_deg_h * _DEG / 3600.0,
            gyro_bias_tau_s=gyro_bias_tau_s,
            gyro_bias_rw_radps_rts=gyro_bias_rw_deg_h_rth * _DEG / 3600.0 / 60.0,
            accel_bias_sigma_mps2=accel_bias_instability_mg * 1e-3 * _G0,
            accel_bias_tau_s=accel_bias_tau_s,
            accel_bias_rw_mps2_rts=accel_bias_rw_mg_rth * 1e-3 * _G0 / 60.0,
        )
        if odometer_tick_m is not None:
            q = odometer_tick_m / update_interval_s / math.sqrt(6.0)
            d["odometer_mps"] = math.hypot(q, odometer_slip_sigma_mps)
        d.update(kwargs)
        return cls(**d)

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        return {f.name: (str(v) if math.isinf(v := getattr(self, f.name)) else v) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: dict, path="<dict>") -> "NoiseModel":
        if not isinstance(d, dict):
            raise InputError("expected a mapping of noise parameters", path=path)
        if "noise" in d and isinstance(d["noise"], dict):
            d = d["noise"]
        known = {f.name for f in fields(cls)}
        out = {}
        for k, v in d.items():
            if k not in known:
                raise InputError(f"unknown noise parameter (expected one of: {', '.join(sorted(known))})",
                                 path=path, field=k)
            try:
                if isinstance(v, bool):           # YAML true/false is not 1.0 / 0.0
                    raise TypeError
                out[k] = float(v)
            except (TypeError, ValueError, OverflowError):
                raise InputError(f"expected a number, got {v!r}", path=path, field=k) from None
            if math.isnan(out[k]):
                raise InputError("expected a number, got NaN", path=path, field=k)
        try:
            return cls(**out)
        except ValueError as e:
            raise InputError(str(e), path=path) from None

    @classmethod
    def from_file(cls, path) -> "NoiseModel":
        """Load from YAML (.yaml/.yml) or JSON (.json). Missing keys keep their defaults."""
        path = Path(path)
        d = read_noise_mapping(path)
        return cls.from_dict(d if d is not None else {}, path=path)

    def to_file(self, path) -> Path:
        from navcore.schema import write_json_atomic, write_text_atomic
        path = Path(path)
        if path.suffix.lower() == ".json":
            return write_json_atomic(path, self.to_dict())
        import yaml
        text = "# pigtwin estimator noise model (SI units; what the filter assumes)\n" + \
            yaml.safe_dump(self.to_dict(), sort_keys=True)
        return write_text_atomic(path, text)


@dataclass(frozen=True)
class InitialSigmas:
    """Initial 1-sigma of the error state (the initial P is diagonal)."""

    # heading 0.1 deg: a surveyed launcher azimuth. With 1 deg the launch acceleration "aligns" the
    # heading from unmodelled accelerometer cross-coupling / misalignment (the twin's seed-grade
    # MEMS: short-v1 heading RMS 3.7 deg instead of 0.9 deg, worse than gyro-only dead reckoning)
    attitude_rad: tuple[float, float, float] = (0.1 * _DEG, 0.1 * _DEG, 0.1 * _DEG)
    velocity_mps: float = 0.01
    horizontal_m: float = 0.1
    vertical_m: float = 0.1
    gyro_bias_radps: float | None = None     # None: the NoiseModel's bias sigma
    accel_bias_mps2: float | None = None

    def __post_init__(self):
        a = tuple(float(x) for x in self.attitude_rad)
        if len(a) != 3 or min(a) <= 0:
            raise ValueError("InitialSigmas.attitude_rad must be three positive numbers")
        object.__setattr__(self, "attitude_rad", a)


@dataclass(frozen=True)
class EstimatorConfig:
    """How the estimator runs. Immutable; make variants with ``dataclasses.replace``."""

    filter: str = "ukf"                  # 'ukf' | 'ekf'
    smooth: bool = True                  # fixed-interval (RTS) smoother over the whole run
    combine_reverse: bool = False        # also run the filter backwards in time and combine
    update_rate_hz: float = 100.0        # filter update rate (the seed: 0.01 s)
    use_odometer: bool = True
    use_nhc: bool = True
    use_pendulum: bool = True
    use_zupt: bool = True
    use_markers: bool = True
    # straight-joint constraint (issue 16, estimator.observations.straight_joint): the y / z gyro biases
    # from the joints between detected weld transients; windows need this much odometer distance [m]
    use_straight_joint: bool = False
    joint_min_m: float = 1.5
    joint_span_s: float = 60.0           # joints grouped into spans of up to this long (0: each joint alone)
    # robust odometer
    odo_gate_sigma: float = 4.0          # reject |innovation| > gate * sqrt(S) (slip / lift-off)
    odo_gate_slip_sigma: float = 3.0     # tighter gate on the slip side (wheel slower than the INS)
    odo_max_reject_s: float = 3.0        # longer continuous rejection = the filter, not the wheel, is off:
    odo_readmit_inflation: float = 100.0 # then accept it again with its variance inflated this much
    estimate_odo_scale: bool = False     # 16th state: odometer scale error
    # joint lengths (issue 16, estimator/observations/joint_length.py): the odometer rescaled per pipe joint
    # (between consecutive detected girth welds) to the joint's reference: the pipe tally's lengths
    # (pipe_tally_m, in line order; pipe_tally_sigma_m their 1-sigma, default estimator.joints.TALLY_SIGMA_M),
    # else the nominal joint length joint_length_m (pipeline spec), else the run's learned nominal
    use_joint_length: bool = False
    joint_length_m: float | None = None
    pipe_tally_m: tuple | None = None
    pipe_tally_sigma_m: tuple | None = None
    # IMU -> odometer wheel contact point, body axes [m]: the wheel measures v_b + omega x r (a wheel
    # on the top wall reads pitch-rate x pipe radius extra in vertical bends). None: the log's
    # meta.json "odometer_lever_arm_m" if present, else zero.
    odo_lever_arm_m: tuple[float, float, float] | None = None
    gate_sigma: float = 6.0              # gate for NHC / pendulum / ZUPT (inf = off)
    # weld shocks (issue 15, estimator.shocks): the lateral velocity transient the IMU itself measures
    # above its datasheet noise, added to the NHC rows' variance (nhc_shock_inflation) or to the velocity
    # process noise along body y, z (imu_shock_noise). Both off by default: measured on the twin, the
    # NHC does not break at the joints (never rejected; it is what holds the vertical channel through
    # a shock) and either widening costs vertical accuracy (README "Weld shocks and the estimator")
    nhc_shock_inflation: bool = False
    imu_shock_noise: bool = False
    # a gated NHC / pendulum row rejected for longer than this is re-admitted with its variance
    # inflated (the same rule as the odometer's; issue 13: a locked-out NHC let the vertical channel run;
    # never the ZUPT, whose standstill is only the detector's hypothesis)
    gate_max_reject_s: float = 3.0
    gate_readmit_inflation: float = 100.0
    # pendulums hang along the specific force: predict them with the pig's kinematic acceleration
    # (odometer dv/dt, centripetal omega x v from the gyros), averaged over this window [s]
    pendulum_accel_compensation: bool = True
    # Heading (psi_u) and the z-gyro bias (eps_z) as Schmidt "consider" states: carried in the
    # covariance, corrected only by marker fixes. Odometer, NHC and pendulums carry no heading
    # information except through the lateral accelerometer (centripetal acceleration vs gyro rate x
    # speed), and unmodelled accelerometer errors (misalignment, scale factor: 1e-3 m/s^2 is a
    # 350 deg/h z-gyro bias at 0.6 m/s) then turn the heading instead of the biases. On: heading
    # is the gyro's (as in dead reckoning) and the filter stays consistent; off: the seed's filter.
    heading_consider: bool = False
    # surveyed fixes (markers, launcher, receiver) applied as a closure adjustment of the final
    # solution (estimator.markeradjust: heading offset + drift and scale per stretch) instead of
    # in-filter position updates; meant for heading_consider, whose heading the filter never moves
    marker_adjust: bool = False
    pendulum_accel_window_s: float = 0.5
    marker_gate_sigma: float = math.inf  # gate for surveyed marker fixes: off by default, since an
                                         # overconfident filter would otherwise reject the fix it needs
    # ZUPT detection (stationary: odometer not moving and IMU quiet over the window)
    zupt_window_s: float = 0.5
    zupt_gyro_radps: float = 0.005
    zupt_accel_mps2: float = 0.05
    zupt_odo_mps: float = 0.002
    # UKF (seed: n = 21 augmented, alpha 0.01, beta 2, kappa 0)
    ukf_alpha: float = 0.01
    ukf_beta: float = 2.0
    ukf_kappa: float = 0.0
    # smoother
    smoother_node_interval_s: float = 0.2  # RTS nodes (exact smoothing at nodes; interpolated between)
    initial: InitialSigmas = field(default_factory=InitialSigmas)
    noise: NoiseModel = field(default_factory=NoiseModel)
    # derive the IMU noise, the aiding noise, the initial sigmas and the clipping limits from the IMU
    # datasheet in the log's meta.json (estimator.datasheet: one documented rule) when it has one.
    # Set False by an explicit noise model or initial sigmas (scenario noise / noise_file / initial,
    # pigtwin estimate --noise), which are then used as given.
    auto_noise: bool = True

    def __post_init__(self):
        if self.filter not in ("ukf", "ekf"):
            raise ValueError(f"EstimatorConfig.filter must be 'ukf' or 'ekf', got {self.filter!r}")
        if not (self.update_rate_hz > 0 and math.isfinite(self.update_rate_hz)):
            raise ValueError("EstimatorConfig.update_rate_hz must be positive")
        for name in ("odo_gate_sigma", "odo_gate_slip_sigma", "gate_sigma", "marker_gate_sigma"):
            if not getattr(self, name) > 0:
                raise ValueError(f"EstimatorConfig.{name} must be > 0")
        if not (self.ukf_alpha > 0):
            raise ValueError("EstimatorConfig.ukf_alpha must be > 0")
        if self.odo_lever_arm_m is not None:
            la = tuple(float(x) for x in self.odo_lever_arm_m)
            if len(la) != 3 or not all(math.isfinite(x) for x in la):
                raise ValueError("EstimatorConfig.odo_lever_arm_m must be three finite numbers [m]")
            object.__setattr__(self, "odo_lever_arm_m", la)
        if not (self.pendulum_accel_window_s >= 0 and math.isfinite(self.pendulum_accel_window_s)):
            raise ValueError("EstimatorConfig.pendulum_accel_window_s must be >= 0 [s]")
        if self.joint_length_m is not None and not (math.isfinite(self.joint_length_m) and self.joint_length_m > 0):
            raise ValueError("EstimatorConfig.joint_length_m must be a positive length [m] or None")
        for name in ("pipe_tally_m", "pipe_tally_sigma_m"):
            v = getattr(self, name)
            if v is not None:
                v = tuple(float(x) for x in v)
                if not v or not all(math.isfinite(x) and x > 0 for x in v):
                    raise ValueError(f"EstimatorConfig.{name} must be positive lengths [m] or None")
                object.__setattr__(self, name, v)
        if (self.pipe_tally_sigma_m is not None
                and (self.pipe_tally_m is None or len(self.pipe_tally_sigma_m) != len(self.pipe_tally_m))):
            raise ValueError("EstimatorConfig.pipe_tally_sigma_m needs one sigma per pipe_tally_m joint")
        if not self.smoother_node_interval_s > 0:
            raise ValueError("EstimatorConfig.smoother_node_interval_s must be > 0")

    @property
    def n_states(self) -> int:
        return 16 if self.estimate_odo_scale else 15

    def replace(self, **kw) -> "EstimatorConfig":
        return dataclasses.replace(self, **kw)


NOISE_FILE_GATES = ("odo_gate_sigma", "odo_gate_slip_sigma", "gate_sigma")


def read_noise_mapping(path):
    """The parsed content of a noise file (YAML .yaml/.yml or JSON .json), checked to exist, be a regular
    file and (JSON) be at most 4 MiB; shared by ``NoiseModel.from_file`` and ``gates_from_noise_file``."""
    from navcore.yamlio import MAX_YAML_BYTES, read_yaml_file
    path = Path(path)
    if not path.exists():
        raise InputError("noise file not found", path=path)
    if not path.is_file():
        raise InputError("noise file is not a regular file", path=path)
    if path.suffix.lower() == ".json":
        try:
            raw = path.read_bytes()[:MAX_YAML_BYTES + 1]
            if len(raw) > MAX_YAML_BYTES:
                raise InputError("noise file larger than 4 MiB", path=path)
            return json.loads(raw.decode("utf-8"))
        except (OSError, ValueError, RecursionError) as e:
            raise InputError(f"not valid JSON ({type(e).__name__})", path=path) from None
    return read_yaml_file(path, "noise file")


def gates_from_noise_file(path) -> dict:
    """Gate settings of a noise file's optional ``estimator:`` section (what ``pigtwin tune`` writes beside
    the ``noise:`` mapping): {EstimatorConfig gate field: value}; only NOISE_FILE_GATES, each > 0."""
    path = Path(path)
    d = read_noise_mapping(path)
    sec = (d or {}).get("estimator") if isinstance(d, dict) and isinstance(d.get("noise"), dict) else None
    if sec is None:
        return {}
    if not isinstance(sec, dict):
        raise InputError("expected a mapping of gate settings", path=path, field="estimator")
    out = {}
    for k, v in sec.items():
        if k not in NOISE_FILE_GATES:
            raise InputError(f"unknown gate (expected one of: {', '.join(NOISE_FILE_GATES)})", path=path,
                             field=f"estimator.{k}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
            raise InputError(f"expected a positive number of sigmas, got {v!r}", path=path, field=f"estimator.{k}")
        out[k] = float(v)
    return out
