# pigtwin tune --study tune-handmade-v1: tuned noise for the yang2012-mems grade, estimator 'default' {'filter': 'ukf', 'smooth': False}
# (what the filter assumes; SI units; the estimator: section sets its gates). Use: pigtwin estimate LOGS --noise THIS
estimator:
  gate_sigma: 3.0589071976488857
  odo_gate_sigma: 8.967517435085055
noise:
  accel_bias_rw_mps2_rts: 0.0001471
  accel_bias_sigma_mps2: 0.0004907195982579661
  accel_bias_tau_s: 3600.0
  accel_vrw_mps2_rthz: 0.017756133123314206
  gyro_arw_radps_rthz: 0.0003905585757845801
  gyro_bias_rw_radps_rts: 1.4881436583019953e-05
  gyro_bias_sigma_radps: 1.1384967788530208e-05
  gyro_bias_tau_s: 3600.0
  gyro_scale_misalignment: 0.0
  joint_axis_rad: 0.0008726646259971648
  joint_dogleg_rad: 0.0017453292519943296
  nhc_mps: 0.3378504877599029
  odo_scale_rw_rts: 1.0e-05
  odo_scale_sigma: 0.01
  odometer_mps: 0.0636618075693841
  pendulum_b1_extra_rad: 0.0
  pendulum_rad: 0.0031610539875363453
  zupt_mps: 0.005
