"""Each observation earns its place on the seed's experiment line (yang2012-track-v1, simulated
by the physics twin; slow: ~1 min)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from navcore import geodesy as geo
from navcore import schema


def _horizontal_rms(tab, truth):
    t = truth["time_s"]
    lat = np.interp(tab["time_s"], t, truth["lat_rad"])
    lon = np.interp(tab["time_s"], t, truth["lon_rad"])
    h = np.interp(tab["time_s"], t, truth["height_m"])
    m, n = geo.radii(lat)
    e = np.hypot((tab["lat_rad"] - lat) * (m + h), (tab["lon_rad"] - lon) * (n + h) * np.cos(lat))
    return float(np.sqrt(np.mean(e ** 2)))


@pytest.mark.slow
def test_each_observation_earns_its_place_on_yang2012_track(tmp_path):
    """Issue 5 Must-show on yang2012-track-v1's logs, processed with pigtwin's configuration for the
    seed's sensor grade (scenario yang2012-track-pigtwin-v1: EKF + smoother, filter noise from the
    sensor specification, acceleration-compensated pendulums, heading as a consider state)."""
    from estimator.init import initialize
    from estimator.io import load_logs
    from estimator.runner import estimate
    from scenarios.estimator_cfg import config_from_dict
    from scenarios.score import score_solution
    from scenarios.spec import resolve_scenario

    out = tmp_path / "yang"
    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "simulate", "yang2012-track-v1", "--out", str(out),
                        "--no-progress"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    logs = load_logs(out / "logs")
    init = initialize(logs)
    truth = schema.read_table(out / "truth.parquet")
    base = config_from_dict(resolve_scenario("yang2012-track-pigtwin-v1").estimator)
    assert base.smooth and base.heading_consider
    res = {}
    for name, cfg in (("full", base), ("no odometer", base.replace(use_odometer=False)),
                      ("no nhc", base.replace(use_nhc=False)), ("no pendulum", base.replace(use_pendulum=False))):
        sol = estimate(logs, init, cfg, unaided=False)
        res[name] = {}
        for key, tab in (("filter", sol.filter_table), ("smoother", sol.table)):
            sc = score_solution(truth, tab)
            res[name][key] = {k: sc[k] for k in ("horizontal_error_rms_m", "deviation_per_12m_rms_m",
                                                   "tilt_error_rms_deg", "consistency_position")}
    print(res)
    full = res["full"]
    # removing any observation makes the horizontal error worse, for the filter and the smoother
    for name in ("no odometer", "no nhc", "no pendulum"):
        for key in ("filter", "smoother"):
            assert res[name][key]["horizontal_error_rms_m"] > 1.2 * full[key]["horizontal_error_rms_m"], (name, key, res)
    # the pendulums also hold the tilt
    assert res["no pendulum"]["filter"]["tilt_error_rms_deg"] > 1.5 * full["filter"]["tilt_error_rms_deg"], res
    # the smoother beats the filter
    for k in ("horizontal_error_rms_m", "deviation_per_12m_rms_m", "tilt_error_rms_deg"):
        assert full["smoother"][k] < full["filter"][k], (k, res)
    # and the filter is consistent on the twin's data (it was ~19 with the seed's static pendulum model)
    assert 0.5 < full["filter"]["consistency_position"] < 2.0, res
