id: yang2012-track-reverse-best-v2
description: >
  pigtwin's best on the yang2012-track-reverse-v1 run (same pipeline, pig, drive, sensors and seed) run the other way (clockwise):
  yang2012-track-reverse-pigtwin-v1 plus the surveyed positions of the launcher and the receiver (above-ground
  markers at the start and the end of the run, 5 cm survey sigma) applied as a closure adjustment of
  the smoothed track (heading offset + drift, odometer scale). v1 of this scenario used the
  default noise model, the static pendulum model and a UKF with the gates off.
pipeline: pipelines/yang2012-track-reverse-v1.yaml
pig: default
drive:
  profile: [[0.0, 0.8], [84.0, 1.0], [150.0, 0.6], [220.0, 0.5], [300.0, 0.9], [400.0, 0.8]]
  basis: s
  static_s: 10.0
  launch_accel_mps2: 0.3
twin:
  sensor_rate_hz: 200.0
seed: 2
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
