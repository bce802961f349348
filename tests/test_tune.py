"""pigtwin tune: CMA-ES improves a mis-set noise model, the file round-trips through pigtwin estimate
--noise, bad input exits 2."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from test_gym_env import short_run  # noqa: F401  (session fixture: the short run and its cache)


def test_tune_improves_a_mis_set_start(short_run):  # noqa: F811
    from scenarios.gym_env import NoiseTuningEnv
    from scenarios.matched import matched_noise_from_meta, mis_set
    from scenarios.tune import evaluate_noise, objective, tune
    path, cache = short_run
    probe = NoiseTuningEnv(scenarios=[path], seeds=[1], segment_s=None, cache_dir=cache,
                           estimator={"smooth": False})
    matched = matched_noise_from_meta(probe.get_run(0, 1).logs.meta)
    start = mis_set(matched, 10.0, "imu-down")
    env = NoiseTuningEnv(scenarios=[path], seeds=[1], segment_s=None, cache_dir=cache, base_noise=start,
                         estimator={"smooth": False})
    env._runs = probe._runs
    res = tune(env, [(0, 1)], 10, popsize=6, seed=3, log=lambda *_: None)
    assert res.n_evals == 10 and len(res.history) == 10
    assert res.objective <= res.start_objective
    assert min(h["objective"] for h in res.history) == res.objective
    # the returned model reproduces the best objective exactly (the objective is deterministic)
    again = evaluate_noise(env, res.noise, [(0, 1)])[0]
    assert again["cost"] == pytest.approx(res.objective, rel=1e-12)
    assert objective(env, np.zeros(8), [(0, 1)]) == pytest.approx(res.start_objective, rel=1e-12)
    # the start model mapped to action 0 is the mis-set model
    assert evaluate_noise(env, start, [(0, 1)])[0]["cost"] == pytest.approx(res.start_objective, rel=1e-12)


def test_tune_cli_file_feeds_pigtwin_estimate(short_run, tmp_path):  # noqa: F811
    from estimator.config import NoiseModel
    from scenarios.cli import main
    path, cache = short_run
    out = tmp_path / "tuned.yaml"
    rc = main(["tune", path, "--seeds", "1", "--budget", "4", "--popsize", "3", "--mis-set", "10",
               "--holdout", path, "--holdout-seeds", "2", "--out", str(out), "--cache-dir", cache])
    assert rc == 0
    nm = NoiseModel.from_file(out)
    rep = json.loads((tmp_path / "tuned.report.json").read_text())
    assert rep["n_evals"] == 4 and rep["objective"] <= rep["start_objective"]
    assert NoiseModel.from_dict(rep["tuned"]["noise"]) == nm
    tuned_rms = rep["heldout"]["results"]["tuned"][0]["horizontal_rms_m"]
    # the same model through `pigtwin estimate --noise` on the held-out run gives the same error
    assert estimate_cli_rms(path, cache, 2, out, tmp_path / "est") == pytest.approx(tuned_rms, rel=2e-3)
    assert math.isfinite(rep["heldout"]["tuned_vs_matched"])
    # the held-out validity flags (from the logs) and the issue-8 criterion are in the report
    assert rep["heldout"]["validity"]["valid"] == [True]
    crit = rep["heldout"]["criterion"]
    assert crit["tuned_vs_matched"] == pytest.approx(rep["heldout"]["tuned_vs_matched"])
    assert crit["holds"] == (crit["tuned_vs_matched"] <= 1.10)


def estimate_cli_rms(path, cache, index, noise_file, est_dir) -> float:
    """Horizontal RMS error of `pigtwin estimate LOGS --noise FILE` on run ``index`` of the scenario ``path``."""
    from navcore.schema import read_table
    from scenarios.cli import main
    from scenarios.runs import resolve_sources, run_folder
    from scenarios.score import score_solution
    folder = run_folder(resolve_sources(path)[0], index, cache)
    assert main(["estimate", str(folder / "logs"), "--noise", str(noise_file), "--out", str(est_dir)]) == 0
    sol = read_table(est_dir / "solution.parquet", "solution")
    truth_p = folder / "truth.parquet" if (folder / "truth.parquet").exists() else folder.parent / "truth.parquet"
    return score_solution(read_table(truth_p, "truth"), sol)["horizontal_error_rms_m"]


def test_tune_cli_heading_consider_reaches_the_estimator(short_run, tmp_path):  # noqa: F811
    from scenarios.cli import main
    from scenarios.gym_env import NoiseTuningEnv
    from scenarios.tune import evaluate_noise
    from estimator.config import NoiseModel
    path, cache = short_run
    out = tmp_path / "hc.yaml"
    assert main(["tune", path, "--seeds", "1", "--budget", "1", "--heading-consider", "--out", str(out),
                 "--holdout", path, "--holdout-seeds", "2", "--cache-dir", cache]) == 0
    rep = json.loads((tmp_path / "hc.report.json").read_text())
    assert rep["estimator"]["heading_consider"] is True
    env = NoiseTuningEnv(scenarios=[path], seeds=[2], segment_s=None, cache_dir=cache,
                         estimator={"smooth": False, "heading_consider": True})
    again = evaluate_noise(env, NoiseModel.from_file(out), [(0, 2)])[0]["horizontal_rms_m"]
    assert again == pytest.approx(rep["heldout"]["results"]["tuned"][0]["horizontal_rms_m"], rel=1e-9)


@pytest.mark.parametrize("argv,needle", [
    (["--budget", "0"], "--budget"),
    (["--budget", "2", "--seeds", "x"], "--seeds"),
    (["--budget", "2", "--mis-set-pattern", "sideways"], "--mis-set-pattern"),
    (["--budget", "2", "--params", "gyro_arw_radps_rthz,warp_drive"], "warp_drive"),
])
def test_tune_cli_bad_input_exits_2(short_run, tmp_path, capsys, argv, needle):  # noqa: F811
    from scenarios.cli import main
    path, cache = short_run
    rc = main(["tune", path, "--out", str(tmp_path / "n.yaml"), "--cache-dir", cache] + argv)
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def _fake_logs(gyro_z_dps, accel_z_g, range_deg_s=150.0, range_g=1.7):
    """A Logs-like object: imu table (SI) + meta with the true IMU ranges."""
    from types import SimpleNamespace
    n = len(gyro_z_dps)
    z = np.zeros(n)
    imu = {"gyro_x_radps": z, "gyro_y_radps": z, "gyro_z_radps": np.radians(gyro_z_dps),
           "accel_x_mps2": z, "accel_y_mps2": z, "accel_z_mps2": np.asarray(accel_z_g) * 9.80665}
    meta = {"sensor_model": {"imu": {"gyro": {"range_deg_s": range_deg_s}, "accel": {"range_g": range_g}}}}
    return SimpleNamespace(imu=imu, meta=meta)


def test_imu_range_check_flags_a_held_sample_at_the_limit_only():
    from scenarios.tune import SATURATION_FRAC, imu_range_check
    rng = np.random.default_rng(1)
    ramp = np.concatenate([np.linspace(0, 147.6, 50), np.linspace(147.6, 0, 50)])   # peaks just under range
    ok = imu_range_check(_fake_logs(ramp + 0.3 * rng.standard_normal(100), np.ones(100)))
    assert ok["valid"] is True and ok["gyro_at_limit"] == 0 and ok["accel_at_limit"] == 0
    # a clipped gyro: the logger's zero-offset removal shifts the held value off +-150 (here -149.85)
    clip = np.clip(np.linspace(0, -300, 100), -150, 150) + 0.15
    bad = imu_range_check(_fake_logs(clip, np.ones(100)))
    assert bad["valid"] is False and bad["gyro_at_limit"] == int(np.sum(clip[1:] == clip[:-1])) > 0
    assert bad["max_abs_gyro_radps"] == pytest.approx(math.radians(149.85))
    # an accelerometer held at its range (1.7 g), gyro fine
    acc = np.where(np.arange(100) > 60, 1.7 - 0.01, 1.0 + 0.01 * rng.standard_normal(100))
    assert imu_range_check(_fake_logs(np.zeros(100) + rng.standard_normal(100), acc))["accel_at_limit"] == 38
    # a held value below the margin is not at the limit
    below = np.full(100, (SATURATION_FRAC - 0.01) * 150.0)
    assert imu_range_check(_fake_logs(below, np.ones(100)))["valid"] is True
    # no true sensor model (a real log): the check cannot be made
    lg = _fake_logs(clip, np.ones(100))
    lg.meta = {}
    assert imu_range_check(lg)["valid"] is None


def test_heldout_table_marks_invalid_runs_and_excludes_them_from_the_mean_only():
    from scenarios.tune import heldout_aggregates, heldout_table
    e = {"matched": [2.0, 4.0, 100.0], "tuned": [1.0, 8.0, 200.0]}
    results = {k: [{"run": ["line", 101 + j], "horizontal_rms_m": x} for j, x in enumerate(v)] for k, v in e.items()}
    valid = [True, None, False]                      # None (not checkable) counts as valid
    agg = heldout_aggregates(results, valid)
    for k, v in e.items():
        assert agg[k]["geometric_mean_m"] == pytest.approx(math.exp(np.mean(np.log(v))))   # all runs
        assert agg[k]["median_m"] == pytest.approx(np.median(v))                              # all runs
        assert agg[k]["mean_valid_m"] == pytest.approx(np.mean(v[:2]))                        # valid runs
        assert agg[k]["mean_all_m"] == pytest.approx(np.mean(v))
        assert agg[k]["n_valid"] == 2
    md = heldout_table(results, valid)
    lines = md.splitlines()
    assert "line #103 (invalid: IMU at range limit)" in lines[4] and "invalid" not in lines[2] + lines[3]
    assert "| mean (valid runs, 2 of 3) | 3.000 | 4.500 |" in md
    assert "| mean (all runs) | 35.333 | 69.667 |" in md
    assert f"**{agg['tuned']['geometric_mean_m']:.3f}**" in md
    # without flags: one plain mean row, as before
    assert "| mean | 35.333 | 69.667 |" in heldout_table(results)
