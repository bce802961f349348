# field-line-family-v1 (issue 18): 0.4-0.9 km lines of the kinds a tuning study must generalise to, for
# held-out evaluation (lines a tuner trained on bend-slip-family-v3 never saw). Released: never edit; make -v2.
family: field-line-family-v1
description: >
  Issue 18's held-out lines: 0.4-0.9 km of 0.3 m ID line, longer than the bend-slip family and shorter
  than the ili-10km family so a study can afford 10+ of them. 6-10 features (cold field bends of 1-6 deg
  at 20-40 D in random planes, climbs/descents of 1-8 deg over 30-120 m that level off again, hard
  horizontal bends of 22.5-90 deg at 3-5 D, vertical crossings), straights of 30-90 m between them,
  girth welds every 12 m, 1-3 friction zones where the wheel slips, driven at 1-3 m/s with speed changes
  and 0-1 stops after a 10 s static start; weld-crossing shocks, cup-wall vibration and the high band on
  (twin.imu_hf_rate_hz 2000); the seed's analog MEMS IMU (other grades: REF[imu=PRESET], scenarios.runs).
pipeline:
  inner_diameter_m: 0.3
  wall_friction: 1.0
  launch:
    lat_deg: {uniform: [-60.0, 65.0]}
    lon_deg: {uniform: [-180.0, 180.0]}
    h_m: {uniform: [0.0, 1000.0]}
    heading_deg: {uniform: [0.0, 360.0]}
  lead_in_m: {uniform: [20.0, 40.0]}
  lead_out_m: {uniform: [20.0, 40.0]}
  features:
    count: {int: [6, 10]}
    kinds: {field: 0.4, grade: 0.25, horizontal: 0.25, vertical: 0.1}
    straight_m: {uniform: [30.0, 90.0]}
    field:
      angle_deg: {uniform: [1.0, 6.0]}
      radius_D: {uniform: [20.0, 40.0]}
      plane_roll_deg: {uniform: [-180.0, 180.0]}
    grade:
      angle_deg: {uniform: [1.0, 8.0]}
      radius_D: 40.0
      length_m: {uniform: [30.0, 120.0]}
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
    count: {int: [1, 3]}
    length_m: {uniform: [5.0, 30.0]}
    friction: {uniform: [0.03, 0.3]}
    margin_m: 30.0
drive:
  speed_mps: {uniform: [1.0, 3.0]}
  speed_change_frac: 0.3
  speed_knots: {int: [1, 4]}
  static_s: 10.0
  launch_accel_mps2: 0.3
  stops: {count: {int: [0, 1]}, duration_s: {uniform: [5.0, 20.0]}}
pig:
  mass_kg: {uniform: [25.0, 35.0]}
  cup_friction: {uniform: [0.25, 0.35]}
twin:
  weld_response: 1
  vibration: 1
  sensor_rate_hz: 200.0
  imu_hf_rate_hz: 2000.0
sensors:
  imu: yang2012-mems
  odometer:
    radius_error_ppm: {normal: [0.0, 1000.0]}
estimator: {}
