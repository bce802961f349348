# pigtwin tune --study tune-handmade-v1: tuned noise for the adis16465-like grade, estimator 'straight-joint' {'filter': 'ukf', 'smooth': False, 'use_straight_joint': True}
# (what the filter assumes; SI units; the estimator: section sets its gates). Use: pigtwin estimate LOGS --noise THIS
estimator:
  gate_sigma: 7.061422676134386
  odo_gate_sigma: 3.2989425734170026
noise:
  accel_bias_rw_mps2_rts: 2.4517e-06
  accel_bias_sigma_mps2: 5.8837211624522576e-06
  accel_bias_tau_s: 3600.0
  accel_vrw_mps2_rthz: 0.000969858910104811
  gyro_arw_radps_rthz: 1.049206315592002e-05
  gyro_bias_rw_radps_rts: 2.748129047693661e-06
  gyro_bias_sigma_radps: 3.847522416875477e-05
  gyro_bias_tau_s: 3600.0
  gyro_scale_misalignment: 0.0
  joint_axis_rad: 0.006838024013013793
  joint_dogleg_rad: 0.005416179966512383
  nhc_mps: 0.03281423847832187
  odo_scale_rw_rts: 1.0e-05
  odo_scale_sigma: 0.01
  odometer_mps: 0.08932611323568065
  pendulum_b1_extra_rad: 0.0
  pendulum_rad: 0.011750035033241383
  zupt_mps: 0.005
