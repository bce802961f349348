# pigtwin tune --study tune-handmade-v1: tuned noise for the adis16465-like grade, estimator 'default' {'filter': 'ukf', 'smooth': False}
# (what the filter assumes; SI units; the estimator: section sets its gates). Use: pigtwin estimate LOGS --noise THIS
estimator:
  gate_sigma: 7.292277656836796
  odo_gate_sigma: 4.42769597159111
noise:
  accel_bias_rw_mps2_rts: 2.4517e-06
  accel_bias_sigma_mps2: 9.473611650806635e-05
  accel_bias_tau_s: 3600.0
  accel_vrw_mps2_rthz: 0.0005697905074056466
  gyro_arw_radps_rthz: 1.206324661605713e-05
  gyro_bias_rw_radps_rts: 1.1622677748819314e-06
  gyro_bias_sigma_radps: 3.181066641470935e-06
  gyro_bias_tau_s: 3600.0
  gyro_scale_misalignment: 0.0
  joint_axis_rad: 0.0008726646259971648
  joint_dogleg_rad: 0.0017453292519943296
  nhc_mps: 0.06109230134035157
  odo_scale_rw_rts: 1.0e-05
  odo_scale_sigma: 0.01
  odometer_mps: 0.10035574708541789
  pendulum_b1_extra_rad: 0.0
  pendulum_rad: 0.01878229634621916
  zupt_mps: 0.005
