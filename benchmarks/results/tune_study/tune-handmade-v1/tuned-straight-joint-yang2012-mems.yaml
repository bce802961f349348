# pigtwin tune --study tune-handmade-v1: tuned noise for the yang2012-mems grade, estimator 'straight-joint' {'filter': 'ukf', 'smooth': False, 'use_straight_joint': True}
# (what the filter assumes; SI units; the estimator: section sets its gates). Use: pigtwin estimate LOGS --noise THIS
estimator:
  gate_sigma: 4.880460276842027
  odo_gate_sigma: 5.622352767029042
noise:
  accel_bias_rw_mps2_rts: 0.0001471
  accel_bias_sigma_mps2: 0.0005071626256227804
  accel_bias_tau_s: 3600.0
  accel_vrw_mps2_rthz: 0.009721588583322357
  gyro_arw_radps_rthz: 0.0003882546716097972
  gyro_bias_rw_radps_rts: 1.45270787768668e-05
  gyro_bias_sigma_radps: 4.852001790846308e-05
  gyro_bias_tau_s: 3600.0
  gyro_scale_misalignment: 0.0
  joint_axis_rad: 0.02236374756220089
  joint_dogleg_rad: 0.0015378642417617394
  nhc_mps: 0.22696861639507893
  odo_scale_rw_rts: 1.0e-05
  odo_scale_sigma: 0.01
  odometer_mps: 0.05498749390201461
  pendulum_b1_extra_rad: 0.0
  pendulum_rad: 0.0020642861465477906
  zupt_mps: 0.005
