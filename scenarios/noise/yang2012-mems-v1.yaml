# What the filter ASSUMES for the seed's sensor grade (the yang2012-mems IMU preset) in a pig.
# Released: never edit; add -v2. SI units (rad, m, s); datasheet values converted once here.
#
# IMU terms: the preset's own specification (sensors/presets.py, ADXRS150 / ADXL203 class), turn-on
# biases left out because the seed's logger removes them (eq. 32 static zero offsets).
gyro_arw_radps_rthz: 8.7266e-4        # 0.05 deg/s/sqrt(Hz)
gyro_bias_sigma_radps: 3.4907e-4      # bias instability 72 deg/h (Gauss-Markov sigma)
gyro_bias_tau_s: 3600.0
gyro_bias_rw_radps_rts: 5.1713e-5     # rate random walk 640 deg/h/sqrt(h)
accel_vrw_mps2_rthz: 1.0787e-3        # 110 ug/sqrt(Hz)
accel_bias_sigma_mps2: 9.8067e-4      # bias instability 100 ug
accel_bias_tau_s: 3600.0
accel_bias_rw_mps2_rts: 1.4710e-4     # 15 ug/sqrt(s)
#
# Aiding terms: white-noise equivalents, at the 100 Hz update rate, of what a pig in a pipe does
# (measured on the twin's yang2012-track-v1 truth, not fitted to the score):
#   odometer: wheel speed minus true speed, 0.040 m/s RMS per 0.01 s (bounce, facet grooves, ticks)
#   NHC: true lateral / vertical body velocity 1.2 / 1.9 mm/s RMS, correlated over seconds
#        (white equivalent ~ sigma * sqrt(2 tau / dt) = 0.002 * sqrt(2 * 3 s / 0.01 s) ~ 0.05 m/s)
#   pendulums: angle minus the acceleration-compensated model 0.16-0.25 deg RMS, correlation time
#        0.2 s (white equivalent 0.2 deg * sqrt(2 * 0.2 s / 0.01 s) ~ 1.3 deg; 1 deg used)
odometer_mps: 0.05
nhc_mps: 0.05
pendulum_rad: 0.017453                # 1 deg
zupt_mps: 0.005
