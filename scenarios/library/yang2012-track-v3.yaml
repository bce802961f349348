id: yang2012-track-v3
description: >
  v3: v2 with the high band on (twin.imu_hf_rate_hz 2000: the weld-crossing and vibration motion above the
  truth's 80 Hz band reaches the IMU model, so aliasing and saturation within a sample appear). Note: v2's
  text is wrong about the welds: the yang2012-track-v1 pipeline has 2 mm girth welds every 12 m, so v2 and v3
  carry the cups' weld response as well as the vibration.
  v2 (issue 15): v1 with the cup-wall vibration and the weld-crossing model on (the seed's track has no girth
  welds, so only the vibration changes the logs).
  The Yang, Yang & Shen (2012) experiment: the 400 m flat athletics-track loop of 0.3 m pipe run
  counter-clockwise once, 10 s static at the start (zero offsets), then 0.5 to 1 m/s as in the
  seed (speed varies along the loop).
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
sensors: {}
estimator:                 # the seed's method: forward UKF (n = 21, alpha 0.01, beta 2, kappa 0), no smoother
  filter: ukf
  smooth: false
