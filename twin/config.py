"""Frozen configs of the twin: physics/world settings and the drive (speed profile, stops, creep)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TwinConfig:
    # fixed step and solver (measured, see twin/world.py and benchmarks/bench_twin.py): the odometer wheel reads
    # within 1 % of its contact path on straights of any heading at 0.5..3 m/s only from 1/500 s with 30
    # iterations; the contact breaking threshold (2 mm < the 3 mm cup play) keeps only touching triangles in
    # the contact manifolds, which halves the step cost
    physics_dt_s: float = 1.0 / 500.0
    solver_iterations: int = 30
    contact_breaking_threshold_m: float = 0.002
    contact_processing_threshold_m: float = 0.0004   # manifold points farther from the wall than this are not
    #                                        handed to the contact solver (pybullet contactProcessingThreshold on the
    #                                        bore bodies; 0 = off: every point within the breaking threshold is
    #                                        solved). A speculative point d away only acts when it would close
    #                                        within the step (approach > d / dt): measured never, beyond 0.5 mm, on
    #                                        yang2012-track-v1 at 1 m/s (bit-identical run), ~20 % of the step cost
    cone_friction: int = 1                 # 1: Coulomb friction cone (pybullet enableConeFriction); 0: pybullet's
    #                                        friction pyramid (two independent directions: up to sqrt(2) mu N when a
    #                                        contact slides along one and is pushed along the other: a different run,
    #                                        ~10-15 % cheaper per step, see README "Twin speed, issue 19 notes")
    sensor_rate_hz: float = 200.0          # truth output rate, 100..1000
    truth_cutoff_hz: float = 10.0          # zero-phase low-pass of the recorded pose before differentiation
    stuck_timeout_s: float = 5.0           # commanded > 0 but speed < stuck_speed for this long -> stuck
    stuck_speed_mps: float = 0.01
    max_time_s: float = 0.0                # 0 = no limit (the run ends at the pipe end, stuck or failure)
    idle_timeout_s: float = 600.0          # no 0.1 m of forward progress for this long, from t = 0 (static
    #                                        segment, stops and zero commanded speed included) -> stuck; 0 = off
    window_behind_m: float = 5.0           # pipe sections loaded around the pig (sliding window)
    window_ahead_m: float = 15.0
    monitor_every_s: float = 0.05          # arclength tracking / failure checks
    end_margin_m: float = 1.0              # stop when the front cup is this far from the pipe end
    start_s_m: float = 1.0                 # IMU-point arclength at launch
    settle_s: float = 1.0                  # unrecorded pre-roll: the placed pig settles before t = 0
    initial_roll_rad: float = 0.0          # initial roll of the pig about its axis
    initial_roll_sigma_rad: float = 0.0    # plus a seeded random initial roll (stream 'twin')
    wheel_contact_tol_m: float = 0.0005    # wheel/wall gap above which the wheel counts as lifted
    slip_threshold_mps: float = 0.02       # slip speed (true contact-path rate - rolled rate) that opens a slip
    slip_threshold_frac: float = 0.02      # ... or this fraction of the contact-path speed, whichever is larger
    odo_label_tol_m: float = 1e-4          # label resolution: outside the slips labels, (rolled - contact path) stays
    #                                        within this of its value at the end of the previous label (twin/truth.py);
    #                                        0 = only the slip-speed and contact labels
    overread_labels: int = 0               # 1: also write kind 'overread' rows (wheel ran ahead of its contact) to the
    #                                        twin's slips table; 0: the table holds slip / liftoff only (what
    #                                        scenarios/dataset.py checks) and the odometer model labels over-read
    #                                        (a number: scenario files type-check twin keys as numbers)
    pendulum_model: str = "physics"        # 'physics' (pybullet joints)
    weld_response: int = 0                 # 1: add the cups' weld-crossing response above truth_cutoff_hz to the truth
    #                                        (twin/weldshock.py, parameters in the pig config); 0: off (released
    #                                        scenarios before issue 15: their truth and logs unchanged)
    vibration: int = 0                     # 1: add broadband cup-wall vibration (wall roughness under the cups)
    imu_hf_rate_hz: float = 0.0            # > 0: also write truth_hf.parquet, the part of the weld / vibration motion
    #                                        above the truth's band (0.4 x sensor_rate_hz) up to 0.4 x this rate, as
    #                                        body-frame rate and specific force at the IMU point sampled at this rate
    #                                        (an integer multiple of sensor_rate_hz dividing 8 x the physics rate), so the
    #                                        IMU model sees it through its bandwidth, range and sampling (aliasing,
    #                                        saturation inside a sample; sensors/imu_hf.py); 0: off (scenarios before
    #                                        this field: truth and logs unchanged)


@dataclass(frozen=True)
class Stop:
    at_s_m: float | None = None            # stop when the IMU-point arclength reaches at_s_m ...
    at_t_s: float | None = None            # ... or at time at_t_s
    duration_s: float = 5.0


@dataclass(frozen=True)
class DriveConfig:
    # speed profile: ((x, speed_mps), ...) piecewise linear in x; basis 's' (arclength m) or 't' (s)
    profile: tuple[tuple[float, float], ...] = ((0.0, 1.0),)
    basis: str = "s"
    static_s: float = 2.0                  # pig at rest, drive off, from t = 0
    launch_accel_mps2: float = 0.5         # slew limit of the commanded speed (up)
    decel_mps2: float = 1.0                # slew limit of the commanded speed (down)
    gain_n_per_mps: float = 1000.0         # differential-pressure force per m/s of (flow - pig) speed
    max_force_n: float = 3000.0            # pressure differential cap (x bore area)
    pressure_noise_frac: float = 0.02      # relative pressure fluctuation (seeded, 0.2 s correlation)
    stops: tuple[Stop, ...] = ()
    creep: bool = False                    # stick-slip creeping: compressible gas + breakaway friction
    creep_breakaway_n: float = 250.0       # extra static friction to overcome from rest
    creep_gas_stiffness_n_per_m: float = 2000.0   # dF/dx of the gas column (force per m of flow-pig lag)
