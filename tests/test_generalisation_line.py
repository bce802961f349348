"""Issue 13: a short line on which the filter lost to dead reckoning (the README's example settings,
an industrial MEMS IMU whose 2 mg turn-on accelerometer bias the hand-made noise file does not
cover: the vertical channel runs away and the gates lock the NHC out), and the same line processed
the way a user now writes it: the scenario names only the IMU grade, the estimator derives its
noise and initial sigmas from the datasheet in the log's meta.json (estimator.datasheet), with
pigtwin's processing (EKF + smoother, heading as a Schmidt consider state)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from _lines import analytic_line, position_errors

ROOT = Path(__file__).resolve().parents[1]
D = np.deg2rad


def _line(lat_deg: float):
    """0.3 m ID: straights of 60-150 m, field bends of 6-7 deg at 25-30D, elbows of 45-90 deg at 3-5D,
    launched at heading 37 deg, 1.5 m/s, 10 s static."""
    from sensors.trajectory import hbend, straight, vbend
    d_m = 0.3
    segs = (straight(80.0), hbend(D(7.0), 30 * d_m * D(7.0)), straight(150.0), vbend(D(-6.0), 25 * d_m * D(6.0)),
            straight(60.0), hbend(D(-90.0), 3 * d_m * D(90.0)), straight(120.0), vbend(D(6.0), 25 * d_m * D(6.0)),
            straight(90.0), hbend(D(45.0), 5 * d_m * D(45.0)), straight(100.0))
    return analytic_line(segs, lat_deg=lat_deg, heading_deg=37.0, speed_mps=1.5)


_errors = position_errors


@pytest.mark.parametrize("lat_deg", [52.1, 41.7])
def test_the_filter_no_longer_loses_to_dead_reckoning(lat_deg):
    from sensors.logs import simulate_logs
    from estimator.config import EstimatorConfig, NoiseModel
    from estimator.deadreckoning import dead_reckon
    from estimator.init import initialize
    from estimator.io import Logs
    from estimator.runner import estimate

    truth = _line(lat_deg)
    tables, meta = simulate_logs(truth, {"imu": "adis16465-like"}, 7)
    meta.setdefault("launch", {}).update({"lat_rad": truth["lat_rad"][0], "lon_rad": truth["lon_rad"][0],
                                          "height_m": truth["height_m"][0]})
    logs = Logs(tables["imu"], tables["odometer"], tables["pendulum"], None, meta, "synthetic", "schema", ())
    init = initialize(logs)
    k0 = init.start_index
    dth = np.stack([logs.imu[f"dtheta_{a}_rad"][k0:] for a in "xyz"], -1)
    dr = _errors(dead_reckon(logs.imu["time_s"][k0:], dth, logs.odometer["time_s"],
                             logs.odometer["odo_distance_m"], init.state, gyro_bias=init.gyro_bias), truth)
    # before: the README's example settings (EKF + smoother + the hand-made noise file)
    before = estimate(logs, init, EstimatorConfig(
        filter="ekf", smooth=True, noise=NoiseModel.from_file(ROOT / "scenarios/noise/adis16465-like-v1.yaml"),
        auto_noise=False), unaided=False)
    eb = _errors(before.filter_table, truth)
    # after: pigtwin's processing (EKF + smoother, heading as a consider state), nothing about the IMU but
    # what the log's datasheet says
    after = estimate(logs, init, EstimatorConfig(filter="ekf", smooth=True, heading_consider=True), unaided=False)
    assert any("datasheet" in n for n in after.notes)
    ef, es = _errors(after.filter_table, truth), _errors(after.table, truth)
    print(f"lat {lat_deg}: dead reckoning h {dr['h']:.2f} v {dr['v']:.2f} m; before h {eb['h']:.1f} v {eb['v']:.1f} m; "
          f"after filter h {ef['h']:.2f} v {ef['v']:.2f} nees {ef['nees']:.2f}, smoother h {es['h']:.2f} "
          f"v {es['v']:.2f} nees {es['nees']:.2f}")
    # how it failed: the hand-made noise file still loses to dead reckoning; its vertical channel,
    # 921 m off before the gates re-admitted with a widened covariance, is now 5 m off (3x DR)
    assert eb["h"] > 3 * dr["h"] and eb["v"] > 3 * dr["v"]
    for e in (ef, es):
        # vertical: far better than dead reckoning. Horizontal: the heading is the gyro's in both, and
        # with the aiding rows blind to the held heading (stages.consider_unseen) the filter no longer
        # loses to dead reckoning (measured 0.86 m against 0.91 m; 1.00 m before)
        assert e["v"] <= 0.1 * dr["v"] and e["h"] <= dr["h"]
        # not overconfident; under-confident along the track by design (measured 0.35): the position
        # sigma carries the default 1 % odometer-scale prior (estimator.headingvar), where this twin's
        # wheel is calibrated exactly and slips ~0.2 %
        assert 0.25 <= e["nees"] <= 2.0
