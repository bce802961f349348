# pigtwin tune --study tune-handmade-v2: tuned noise for the adis16465-like grade, estimator 'default' {'filter': 'ukf', 'smooth': False}
# (what the filter assumes; SI units; the estimator: section sets its gates). Use: pigtwin estimate LOGS --noise THIS
estimator:
  gate_sigma: 6.230534084730017
  odo_gate_sigma: 4.261954388942593
noise:
  accel_bias_rw_mps2_rts: 2.4517e-06
  accel_bias_sigma_mps2: 0.00022803141114191222
  accel_bias_tau_s: 3600.0
  accel_vrw_mps2_rthz: 1.3598200885291895e-05
  gyro_arw_radps_rthz: 6.464247445858013e-05
  gyro_bias_rw_radps_rts: 3.987182225572443e-07
  gyro_bias_sigma_radps: 4.166425314555747e-06
  gyro_bias_tau_s: 3600.0
  gyro_scale_misalignment: 0.0
  joint_axis_rad: 0.0008726646259971648
  joint_dogleg_rad: 0.0017453292519943296
  nhc_mps: 0.057730730176309086
  odo_scale_rw_rts: 1.0e-05
  odo_scale_sigma: 0.01
  odometer_mps: 0.019537307831060016
  pendulum_b1_extra_rad: 0.0
  pendulum_rad: 0.01741074052886427
  zupt_mps: 0.005
