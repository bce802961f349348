# pigtwin estimator noise model (SI units; what the filter assumes)
accel_bias_rw_mps2_rts: 0.00014709975
accel_bias_sigma_mps2: 0.0001169463611338739
accel_bias_tau_s: 3600.0
accel_vrw_mps2_rthz: 1.3191808513832158e-05
gyro_arw_radps_rthz: 0.0003022962990872546
gyro_bias_rw_radps_rts: 1.3698973672056258e-06
gyro_bias_sigma_radps: 1.0842108657683978e-05
gyro_bias_tau_s: 3600.0
nhc_mps: 0.11752854151490633
odo_scale_rw_rts: 1.0e-05
odo_scale_sigma: 0.01
odometer_mps: 0.08052089328706094
pendulum_b1_extra_rad: 0.0
pendulum_rad: 0.0021411637844426044
zupt_mps: 0.005
