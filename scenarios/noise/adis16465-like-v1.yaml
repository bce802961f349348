# What the filter ASSUMES for the adis16465-like industrial MEMS preset in a pig. Released: never
# edit; add -v2. SI units. IMU terms from the preset's specification (sensors/presets.py); the
# turn-on biases are not in the bias process (the static segment at the start estimates the gyro
# biases; the scenario's `initial:` section carries what is left of them and the accelerometer's).
gyro_arw_radps_rthz: 4.3633e-5       # 0.15 deg/sqrt(h)
gyro_bias_sigma_radps: 9.6963e-6     # bias instability 2 deg/h
gyro_bias_tau_s: 3600.0
gyro_bias_rw_radps_rts: 3.2321e-7    # 4 deg/h/sqrt(h)
accel_vrw_mps2_rthz: 2.0000e-4       # 20.4 ug/sqrt(Hz)
accel_bias_sigma_mps2: 3.5304e-5     # bias instability 3.6 ug
accel_bias_tau_s: 3600.0
accel_bias_rw_mps2_rts: 2.4517e-6    # 0.25 ug/sqrt(s)
# aiding: the same pig as yang2012-mems-v1.yaml (white-noise equivalents at 100 Hz)
odometer_mps: 0.05
nhc_mps: 0.05
pendulum_rad: 0.017453               # 1 deg
zupt_mps: 0.005
