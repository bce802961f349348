# pigtwin tune --study tune-handmade-v2: tuned noise for the yang2012-mems grade, estimator 'straight-joint' {'filter': 'ukf', 'smooth': False, 'use_straight_joint': True}
# (what the filter assumes; SI units; the estimator: section sets its gates). Use: pigtwin estimate LOGS --noise THIS
estimator:
  gate_sigma: 9.549193751122301
  odo_gate_sigma: 1.8815370204618151
noise:
  accel_bias_rw_mps2_rts: 0.0001471
  accel_bias_sigma_mps2: 0.01626851358498388
  accel_bias_tau_s: 3600.0
  accel_vrw_mps2_rthz: 0.05070119762728861
  gyro_arw_radps_rthz: 0.001619169360095629
  gyro_bias_rw_radps_rts: 1.4777055740127447e-05
  gyro_bias_sigma_radps: 0.0008548557227718949
  gyro_bias_tau_s: 3600.0
  gyro_scale_misalignment: 0.0
  joint_axis_rad: 9.428460568166057e-06
  joint_dogleg_rad: 0.0002887051410856535
  nhc_mps: 2.545949909508377
  odo_scale_rw_rts: 1.0e-05
  odo_scale_sigma: 0.01
  odometer_mps: 4.999114907584868
  pendulum_b1_extra_rad: 0.0
  pendulum_rad: 0.0023331528953544414
  zupt_mps: 0.005
