id: yang2012-track-pigtwin-v1
description: >
  The yang2012-track-v1 run (same pipeline, pig, drive, sensors and seed)
  processed the way pigtwin recommends for the seed's sensor grade, without any survey data:
  EKF + fixed-interval smoother, filter noise from the sensor specification
  (scenarios/noise/yang2012-mems-v1.yaml), acceleration-compensated pendulums, heading as a
  Schmidt consider state.
pipeline: yang2012-track-v1
pig: default
drive:
  profile: [[0.0, 0.8], [84.0, 1.0], [150.0, 0.6], [220.0, 0.5], [300.0, 0.9], [400.0, 0.8]]
  basis: s
  static_s: 10.0
  launch_accel_mps2: 0.3
twin:
  sensor_rate_hz: 200.0
seed: 1
sensors: {}
estimator:                 # pigtwin's configuration for this sensor grade (no survey data)
  filter: ekf
  smooth: true
  noise_file: scenarios/noise/yang2012-mems-v1.yaml
  heading_consider: true     # heading from the gyro: odometer/NHC/pendulums cannot observe it
  pendulum_accel_compensation: true
