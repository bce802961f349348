id: yang2012-track-best-v3
description: >
  v3: the processing of -v2 on the yang2012-track-v3 logs (weld shocks, cup-wall vibration and the
  high band on; same pipeline, pig, drive, sensors and seed).
  pigtwin's best on the yang2012-track-v1 run (same pipeline, pig, drive, sensors and seed):
  yang2012-track-pigtwin-v1 plus the surveyed positions of the launcher and the receiver (above-ground
  markers at the start and the end of the run, 5 cm survey sigma) applied as a closure adjustment of
  the smoothed track (heading offset + drift, odometer scale). v1 of this scenario used the
  default noise model, the static pendulum model and a UKF with the gates off.
pipeline: yang2012-track-v1
pig: default
drive:
  profile: [[0.0, 0.8], [84.0, 1.0], [150.0, 0.6], [220.0, 0.5], [300.0, 0.9], [400.0, 0.8]]
  basis: s
  static_s: 10.0
  launch_accel_mps2: 0.3
twin:
  weld_response: 1
  vibration: 1
  sensor_rate_hz: 200.0
  imu_hf_rate_hz: 2000.0   # the weld / vibration motion above the truth's band up to 800 Hz (truth_hf.parquet)
seed: 1
sensors:
  markers:                 # the surveyed launcher and receiver (5 cm survey sigma)
    arclengths_m: [1.5, 396.0]
    survey_sigma_h_m: 0.05
    survey_sigma_v_m: 0.05
    detection_jitter_s: 0.02
estimator:                 # pigtwin's configuration for this sensor grade (+ launcher / receiver)
  filter: ekf
  smooth: true
  noise_file: scenarios/noise/yang2012-mems-v1.yaml
  heading_consider: true     # heading from the gyro: odometer/NHC/pendulums cannot observe it
  pendulum_accel_compensation: true
  marker_adjust: true        # launcher / receiver as a closure adjustment (estimator.markeradjust)
