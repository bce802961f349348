# tune-handmade-v2 (issue 18): tune-handmade-v1 trained on the long lines instead of the short ones.
# Released: never edit; make -v3. Written after v1's results: v1 trained on 30-70 m lines (40-60 s of
# log), too short for the gyro bias terms to matter, so its tuner cut the yang2012-mems gyro bias sigma
# x0.03 and the ARW x0.45 (a short-horizon gain) and its filters were overconfident on the 0.4-0.9 km
# held-out lines (err/sigma 3.3). v2 trains on 0.4-0.9 km lines (field-line-family-v1 runs 1-6, never
# held out in v1) and holds out runs v1 never evaluated: the short bend-slip lines (runs 101-106) and
# new sensor seeds (201, 202) of the library pipelines. The criterion is v1's, unchanged.
study: tune-handmade-v2
description: >
  v2: v1 trained on long lines (see the header). Per IMU grade and per estimator configuration: CMA-ES tuning (scenarios.tune) of the filter's IMU
  noise, aiding noise, gates and (with the straight-joint constraint on) its joint-axis and dogleg
  noise, starting from the grade's hand-made noise file, on 6 runs of field-line-family-v1 (0.4-0.9 km
  lines, vibration, weld shocks and the high band on). Then an adaptive policy (PPO on the per-segment
  environment, actions around the tuned model). All are evaluated on 12 held-out runs per grade of
  other lines: 6 short pipelines of bend-slip-family-v3 and 2 new sensor seeds each of the seed track
  (yang2012-track-v3), bends-v1 at 1 m/s and at 3 m/s; the second grade sees the same physical runs
  with its own IMU (REF[imu=adis16465-like]).
grades:
  - name: yang2012-mems
    imu: null                       # the sources' own IMU (every source below uses yang2012-mems)
    handmade: yang2012-mems-v1         # scenarios/noise/yang2012-mems-v1.yaml
  - name: adis16465-like
    imu: adis16465-like
    handmade: adis16465-like-v1        # scenarios/noise/adis16465-like-v1.yaml
train:
  - {source: field-line-family-v1, indices: [1, 2, 3, 4, 5, 6]}
holdout:
  - {source: bend-slip-family-v3, indices: [101, 102, 103, 104, 105, 106]}
  - {source: yang2012-track-v3, indices: [201, 202]}
  - {source: bends-v1-1mps-v3, indices: [201, 202]}
  - {source: bends-v1-3mps-v3, indices: [201, 202]}
family_seed: 1
estimators:                          # what pigtwin estimate runs: forward UKF (its default), and with --straight-joint
  default: {filter: ukf, smooth: false}
  straight-joint: {filter: ukf, smooth: false, use_straight_joint: true}
tune:
  budget: 200                        # objective evaluations (each = the estimator on the 6 training runs); v1's 150
                                     # still improved in its last generation on the training objective
  popsize: 10
  sigma0: 0.3
  seed: 1
  log10_range: 2.0                   # multipliers 0.01..100 of the hand-made value (gates: 1/3..3)
  gates: true
  consistency_band: [0.8, 1.3]       # training constraint on each run's err/sigma RMS (inside the criterion's band)
  consistency_weight: 2.0            # penalty per unit of ln(err/sigma / band edge)
adaptive:
  estimator: default
  algo: PPO
  segment_s: 20.0
  log10_range: 0.5                   # the policy's multipliers 0.32..3.2 of the tuned model (gates 1/3..3)
  timesteps: 6000
  n_steps: 128
  batch_size: 64
  seed: 0
criterion:
  # headline: all held-out runs of both grades pooled (24 runs), per estimator configuration
  geometric_mean_ratio_max: 0.8      # tuned / hand-made geometric mean of the per-run horizontal RMS error
  better_fraction_min: 0.75          # share of held-out runs where tuned < hand-made
  consistency_band: [0.7, 1.5]       # tuned err/sigma RMS, pooled over the epochs of the held-out runs valid for their IMU
  # adaptive vs fixed tuned: the same three numbers with adaptive in place of tuned and tuned in place of hand-made
