# pigtwin tune --study tune-handmade-v2: tuned noise for the adis16465-like grade, estimator 'straight-joint' {'filter': 'ukf', 'smooth': False, 'use_straight_joint': True}
# (what the filter assumes; SI units; the estimator: section sets its gates). Use: pigtwin estimate LOGS --noise THIS
estimator:
  gate_sigma: 9.54063793910187
  odo_gate_sigma: 4.646985025787289
noise:
  accel_bias_rw_mps2_rts: 2.4517e-06
  accel_bias_sigma_mps2: 2.1883346341017337e-06
  accel_bias_tau_s: 3600.0
  accel_vrw_mps2_rthz: 0.0019513118278998562
  gyro_arw_radps_rthz: 6.703753601792669e-06
  gyro_bias_rw_radps_rts: 1.5306212974575366e-06
  gyro_bias_sigma_radps: 1.5764129158470554e-06
  gyro_bias_tau_s: 3600.0
  gyro_scale_misalignment: 0.0
  joint_axis_rad: 3.5085950295340953e-05
  joint_dogleg_rad: 0.00020553040259115631
  nhc_mps: 0.05660548075834826
  odo_scale_rw_rts: 1.0e-05
  odo_scale_sigma: 0.01
  odometer_mps: 0.20461782901509365
  pendulum_b1_extra_rad: 0.0
  pendulum_rad: 0.012565068827147682
  zupt_mps: 0.005
