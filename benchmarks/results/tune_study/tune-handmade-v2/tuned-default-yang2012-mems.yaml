# pigtwin tune --study tune-handmade-v2: tuned noise for the yang2012-mems grade, estimator 'default' {'filter': 'ukf', 'smooth': False}
# (what the filter assumes; SI units; the estimator: section sets its gates). Use: pigtwin estimate LOGS --noise THIS
estimator:
  gate_sigma: 13.106646034593663
  odo_gate_sigma: 2.2323207004015186
noise:
  accel_bias_rw_mps2_rts: 0.0001471
  accel_bias_sigma_mps2: 1.2032272650342729e-05
  accel_bias_tau_s: 3600.0
  accel_vrw_mps2_rthz: 0.10684015662921907
  gyro_arw_radps_rthz: 0.0038789313503869304
  gyro_bias_rw_radps_rts: 1.0988540628380434e-05
  gyro_bias_sigma_radps: 5.534808973041692e-06
  gyro_bias_tau_s: 3600.0
  gyro_scale_misalignment: 0.0
  joint_axis_rad: 0.0008726646259971648
  joint_dogleg_rad: 0.0017453292519943296
  nhc_mps: 2.3602518346629435
  odo_scale_rw_rts: 1.0e-05
  odo_scale_sigma: 0.01
  odometer_mps: 0.01359067023765351
  pendulum_b1_extra_rad: 0.0
  pendulum_rad: 0.0028794047569519025
  zupt_mps: 0.005
