# ili-10km-family-v3 (v3: ili-10km-family-v2 with the high band, twin.imu_hf_rate_hz 2000; issue 15: ili-10km-family-v1 with weld shocks, cup-wall vibration and weld doglegs): 8-12 km in-line-inspection runs with field bends, grades, a few hard bends,
# welds and friction zones (accuracy studies over long distance). Released: never edit; make -v2.
family: ili-10km-family-v3
description: >
  v3: v2 with the high band on (twin.imu_hf_rate_hz 2000: the weld-crossing and vibration motion above
  the truth's 80 Hz band reaches the IMU model, so aliasing and saturation within a sample appear).
  v2 (issue 15): weld-crossing shocks and cup-wall vibration on, weld doglegs of 0.1-0.5 deg sigma.
  8-12 km of 0.3 m ID line: 25-40 features (cold field bends of 1-6 deg at 20-40 D in random planes,
  climbs/descents of 1-8 deg over 100-500 m that level off again, hard horizontal bends of 22.5-90
  deg at 3-5 D, vertical crossings), straights of 150-400 m between them, girth welds every 12 m,
  2-5 friction zones, driven at 1-3 m/s with speed changes and 0-2 stops, 10 s static start.
pipeline:
  inner_diameter_m: 0.3
  wall_friction: 1.0
  launch:
    lat_deg: {uniform: [25.0, 55.0]}
    lon_deg: {uniform: [80.0, 130.0]}
    h_m: {uniform: [0.0, 1000.0]}
    heading_deg: {uniform: [0.0, 360.0]}
  lead_in_m: {uniform: [50.0, 150.0]}
  lead_out_m: {uniform: [50.0, 150.0]}
  features:
    count: {int: [25, 40]}
    kinds: {field: 0.45, grade: 0.25, horizontal: 0.2, vertical: 0.1}
    straight_m: {uniform: [150.0, 400.0]}
    field:
      angle_deg: {uniform: [1.0, 6.0]}
      radius_D: {uniform: [20.0, 40.0]}
      plane_roll_deg: {uniform: [-180.0, 180.0]}
    grade:
      angle_deg: {uniform: [1.0, 8.0]}
      radius_D: 40.0
      length_m: {uniform: [100.0, 500.0]}
      first: {choice: [up, down]}
    horizontal:
      angle_deg: {choice: [22.5, 45.0, 90.0]}
      radius_D: {choice: [3.0, 5.0]}
      direction: {choice: [left, right]}
    vertical:
      angle_deg: {choice: [22.5, 45.0]}
      radius_D: 5.0
      gap_m: {uniform: [5.0, 20.0]}
  welds:
    spacing_m: 12.0
    bead_height_m: {uniform: [0.001, 0.003]}
    dogleg_sigma_deg: {uniform: [0.1, 0.5]}
  friction_zones:
    count: {int: [2, 5]}
    length_m: {uniform: [10.0, 60.0]}
    friction: {uniform: [0.03, 0.3]}
    margin_m: 100.0
drive:
  speed_mps: {uniform: [1.0, 3.0]}
  speed_change_frac: 0.3
  speed_knots: {int: [2, 6]}
  static_s: 10.0
  launch_accel_mps2: 0.3
  stops: {count: {int: [0, 2]}, duration_s: {uniform: [5.0, 30.0]}}
pig:
  mass_kg: {uniform: [25.0, 35.0]}
  cup_friction: {uniform: [0.25, 0.35]}
twin:
  weld_response: 1
  vibration: 1
  sensor_rate_hz: 200.0
  imu_hf_rate_hz: 2000.0   # the weld / vibration motion above the truth's band up to 800 Hz (truth_hf.parquet)
sensors:
  imu: {choice: [yang2012-mems, adis16465-like]}
  odometer:
    radius_error_ppm: {normal: [0.0, 1000.0]}
estimator: {}
