# bend-slip-family-v3 (v3: bend-slip-family-v2 with the high band, twin.imu_hf_rate_hz 2000; issue 15: bend-slip-family-v1 with weld shocks, cup-wall vibration and weld doglegs): short lines (about 30-70 m) with 2-4 bends of every kind and 1-2 low-friction
# zones, for training bend and odometer-slip detectors. Released: never edit; make -v2.
family: bend-slip-family-v3
description: >
  v3: v2 with the high band on (twin.imu_hf_rate_hz 2000: the weld-crossing and vibration motion above
  the truth's 80 Hz band reaches the IMU model, so aliasing and saturation within a sample appear).
  v2 (issue 15): weld-crossing shocks and cup-wall vibration on, weld doglegs of 0.1-0.5 deg sigma.
  Short 0.3 m ID lines launched in a random direction: 2-4 features (horizontal bends of 22.5-90 deg
  at 1.5-5 D, vertical up/down pairs that level off again, cold field bends of 1-5 deg at 20-40 D in a
  random plane), girth welds every 6-12 m, 1-2 low-friction zones (wall friction 0.02-0.15) where the
  odometer wheel slips, driven at 0.6-2 m/s after a 5 s static segment; pig mass, cup and wheel
  friction varied; true IMU errors of the seed's analog MEMS IMU, odometer radius error drawn.
pipeline:
  inner_diameter_m: 0.3
  wall_friction: {uniform: [0.8, 1.2]}
  launch:
    lat_deg: {uniform: [25.0, 55.0]}
    lon_deg: {uniform: [80.0, 130.0]}
    h_m: {uniform: [0.0, 500.0]}
    heading_deg: {uniform: [0.0, 360.0]}
  lead_in_m: {uniform: [6.0, 10.0]}
  lead_out_m: {uniform: [4.0, 8.0]}
  features:
    count: {int: [2, 4]}
    kinds: {horizontal: 0.5, vertical: 0.25, field: 0.25}
    straight_m: {uniform: [4.0, 10.0]}
    horizontal:
      angle_deg: {choice: [22.5, 45.0, 90.0]}
      radius_D: {choice: [1.5, 3.0, 5.0], p: [1, 2, 2]}
      direction: {choice: [left, right]}
    vertical:
      angle_deg: {choice: [22.5, 45.0]}
      radius_D: {choice: [3.0, 5.0]}
      gap_m: {uniform: [2.0, 5.0]}
      first: {choice: [up, down]}
    field:
      angle_deg: {uniform: [1.0, 5.0]}
      radius_D: {uniform: [20.0, 40.0]}
      plane_roll_deg: {uniform: [-180.0, 180.0]}
  welds:
    spacing_m: {choice: [6.0, 9.0, 12.0]}
    bead_height_m: {uniform: [0.001, 0.003]}
    dogleg_sigma_deg: {uniform: [0.1, 0.5]}
  friction_zones:
    count: {int: [1, 2]}
    length_m: {uniform: [3.0, 8.0]}
    friction: {uniform: [0.02, 0.15]}
    margin_m: 5.0
drive:
  speed_mps: {uniform: [0.6, 2.0]}
  speed_change_frac: 0.3
  speed_knots: {int: [1, 3]}
  static_s: 5.0
  launch_accel_mps2: {uniform: [0.3, 0.8]}
pig:
  mass_kg: {uniform: [25.0, 35.0]}
  cup_friction: {uniform: [0.2, 0.4]}
  wheel_friction: {uniform: [0.6, 1.0]}
twin:
  weld_response: 1
  vibration: 1
  sensor_rate_hz: 200.0
  imu_hf_rate_hz: 2000.0   # the weld / vibration motion above the truth's band up to 800 Hz (truth_hf.parquet)
sensors:
  imu: yang2012-mems
  odometer:
    radius_error_ppm: {normal: [0.0, 2000.0]}
estimator: {}
