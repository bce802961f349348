"""Issue 18's tuning study: another IMU grade on the same runs, gates and pipeline-aware noises as
tunable parameters, err/sigma consistency in closed form, the study's criterion arithmetic, its
resumable stages and outputs, bad input exits 2."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from test_gym_env import short_run  # noqa: F401  (session fixture: the short run and its cache)
from test_tune import estimate_cli_rms


def test_imu_override_relogs_only_the_imu(short_run):  # noqa: F811
    from estimator.io import load_logs
    from navcore.schema import read_table
    from scenarios.runs import resolve_sources, run_folder
    path, cache = short_run
    plain = run_folder(resolve_sources(path)[0], 2, cache)
    other = run_folder(resolve_sources(f"{path}[imu=adis16465-like]")[0], 2, cache)
    assert other != plain and (other / "logs" / "meta.json").is_file()
    a, b = load_logs(plain / "logs"), load_logs(other / "logs")
    assert a.meta["sensor_model"]["imu"]["name"] == "yang2012-mems"
    assert b.meta["sensor_model"]["imu"]["name"] == "adis16465-like" and b.meta["imu_override"] == "adis16465-like"
    # same truth, same sensor seed: the odometer and pendulum logs are the same bit for bit, the IMU is not
    for name in ("odometer", "pendulum"):
        ta, tb = getattr(a, name), getattr(b, name)
        assert set(ta) == set(tb)
        for k in ta:
            assert np.array_equal(np.asarray(ta[k]), np.asarray(tb[k])), (name, k)
    assert not np.array_equal(np.asarray(a.imu["gyro_z_radps"]), np.asarray(b.imu["gyro_z_radps"]))
    # the truth is the plain run's (shared, not simulated again)
    tp = plain / "truth.parquet" if (plain / "truth.parquet").exists() else plain.parent / "truth.parquet"
    assert not (other / "truth.parquet").exists() and (other.parent / "truth.parquet").samefile(tp)
    assert read_table(tp, "truth")["time_s"].size > 0
    # the same reference again is served from the cache (same folder, file untouched)
    m0 = (other / "logs" / "imu.parquet").stat().st_mtime_ns
    assert run_folder(resolve_sources(f"{path}[imu=adis16465-like]")[0], 2, cache) == other
    assert (other / "logs" / "imu.parquet").stat().st_mtime_ns == m0


@pytest.mark.parametrize("ref, needle", [("yang2012-track-v3[imu=nope]", "unknown IMU preset"),
                                         ("yang2012-track-v3[gyro=x]", "REF[imu=PRESET]")])
def test_imu_override_bad_reference(ref, needle):
    from navcore.errors import InputError
    from scenarios.runs import resolve_sources
    with pytest.raises(InputError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        resolve_sources(ref)


def test_tunable_params_follow_the_configuration_and_gates_map_to_the_config():
    from estimator.config import EstimatorConfig, NoiseModel
    from scenarios.gym_env import (DEFAULT_PARAMS, GATE_LOG10_RANGE, GATE_PARAMS, gates_from_action, noise_from_action,
                                   tunable_params)
    p0 = tunable_params(EstimatorConfig())
    p1 = tunable_params(EstimatorConfig(use_straight_joint=True))
    assert "joint_axis_rad" not in p0 and {"joint_axis_rad", "joint_dogleg_rad"} <= set(p1)
    assert set(GATE_PARAMS) <= set(p0) and set(DEFAULT_PARAMS) <= set(p0)
    assert "odo_gate_sigma" not in tunable_params(EstimatorConfig(), gates=False)
    # v0's action space is unchanged by the study's additions
    assert len(DEFAULT_PARAMS) == 8 and not set(GATE_PARAMS) & set(DEFAULT_PARAMS)
    cfg = EstimatorConfig()
    a = np.zeros(len(p1))
    a[p1.index("odo_gate_sigma")] = 1.0
    a[p1.index("gate_sigma")] = -0.5
    a[p1.index("nhc_mps")] = 0.5
    g = gates_from_action(cfg, a, p1, 2.0)
    assert g["odo_gate_sigma"] == pytest.approx(cfg.odo_gate_sigma * 3.0)
    assert g["gate_sigma"] == pytest.approx(cfg.gate_sigma * 10 ** (-0.5 * GATE_LOG10_RANGE))
    nm = noise_from_action(NoiseModel(), a, p1, 2.0)
    assert nm.nhc_mps == pytest.approx(NoiseModel().nhc_mps * 10.0)
    assert nm.odometer_mps == NoiseModel().odometer_mps


def test_horizontal_consistency_closed_form():
    from scenarios.gym_env import horizontal_consistency
    rng = np.random.default_rng(5)
    n = 200_000
    se = np.full(n, 0.3)
    sn = np.full(n, 0.7)
    de, dn = rng.normal(0, 0.3, n), rng.normal(0, 0.7, n)
    assert horizontal_consistency(de, dn, se, sn) == pytest.approx(1.0, abs=0.01)
    # errors twice the sigmas: 2 (overconfident); sigmas twice the errors: 0.5 (conservative)
    assert horizontal_consistency(2 * de, 2 * dn, se, sn) == pytest.approx(2.0, rel=0.01)
    assert horizontal_consistency(de, dn, 2 * se, 2 * sn) == pytest.approx(0.5, rel=0.01)
    assert math.isnan(horizontal_consistency([1.0], [1.0], [0.0], [0.0]))


def test_env_consistency_band_penalises_and_reports(short_run):  # noqa: F811
    from scenarios.gym_env import NoiseTuningEnv
    path, cache = short_run
    kw = dict(scenarios=[path], seeds=[1], segment_s=None, cache_dir=cache, estimator={"smooth": False})
    free = NoiseTuningEnv(**kw)
    free.reset(options={"source": 0, "index": 1})
    _, r0, *_x, i0 = free.step(np.zeros(free.action_space.shape))
    c = i0["consistency"]
    assert math.isfinite(c) and c > 0 and i0["consistency_penalty"] == 0.0
    # a band the run's err/sigma is above by a factor 2: penalty = weight * ln 2
    band = NoiseTuningEnv(**kw, consistency_band=(c / 4, c / 2), consistency_weight=3.0)
    band._runs = free._runs
    band.reset(options={"source": 0, "index": 1})
    _, r1, *_x, i1 = band.step(np.zeros(band.action_space.shape))
    assert i1["consistency_penalty"] == pytest.approx(3.0 * math.log(2.0), rel=1e-9)
    assert r1 == pytest.approx(r0 - 3.0 * math.log(2.0), rel=1e-9)
    # the reported consistency is the scorer's: horizontal error over the table's horizontal sigma
    from estimator.runner import estimate
    run = free.get_run(0, 1)
    sol = estimate(run.logs, run.init, free.cfg, unaided=False)
    tab = sol.table
    de, dn = run.horizontal_error(np.asarray(tab["lat_rad"]), np.asarray(tab["lon_rad"]), 0, run.n_ep, components=True)
    ok = run.truth_ok
    v = np.asarray(tab["sigma_e_m"])[ok] ** 2 + np.asarray(tab["sigma_n_m"])[ok] ** 2
    assert c == pytest.approx(float(np.sqrt(np.mean((de ** 2 + dn ** 2) / v))), rel=1e-6)
    # segment mode with one constant action gives the same consistency (filter covariance carried over)
    seg = NoiseTuningEnv(**{**kw, "segment_s": 10.0})
    seg._runs = free._runs
    seg.reset(options={"source": 0, "index": 1})
    w2, n = 0.0, 0
    done = False
    while not done:
        _, _, done, _, info = seg.step(np.zeros(seg.action_space.shape))
        w2 += info["consistency"] ** 2 * info["n_epochs"]
        n += info["n_epochs"]
    assert math.sqrt(w2 / n) == pytest.approx(c, rel=1e-3)


def test_straight_joint_dogleg_noise_reaches_the_rows_at_params_time():
    """The env prepares observations once with the base noise; the dogleg variance must still follow the
    tuned noise (it is applied at params time)."""
    import dataclasses

    from estimator.config import EstimatorConfig
    from estimator.observations import straight_joint as sj
    cfg = EstimatorConfig(use_straight_joint=True)
    nm = dataclasses.replace(cfg.noise, joint_dogleg_rad=math.radians(0.3))
    p_base, p_new = sj.params(cfg, None), sj.params(cfg.replace(noise=nm), None)
    assert p_base.dog2 == pytest.approx(cfg.noise.joint_dogleg_rad ** 2)
    assert p_new.dog2 == pytest.approx(math.radians(0.3) ** 2)
    assert "joint_dogleg_rad" in sj.OBSERVATION.tunable and "joint_dogleg_rad" in sj.OBSERVATION.noise_fields


def test_compare_closed_form():
    from scenarios.tune_study import compare
    crit = {"geometric_mean_ratio_max": 0.8, "better_fraction_min": 0.75, "consistency_band": [0.7, 1.5]}
    base = [{"horizontal_rms_m": x, "consistency": 1.0, "n_epochs": 10} for x in (1.0, 2.0, 4.0, 8.0)]
    new = [{"horizontal_rms_m": x, "consistency": c, "n_epochs": n}
           for x, c, n in ((0.5, 1.0, 10), (1.0, 2.0, 30), (2.0, 1.0, 10), (16.0, 50.0, 10))]
    c = compare(base, new, [True, True, True, False], crit)
    assert c["geometric_mean_ratio"] == pytest.approx((0.5 * 0.5 * 0.5 * 2.0) ** 0.25)
    assert c["better_fraction"] == 0.75 and c["n_better"] == 3 and c["n_valid"] == 3
    # pooled over the epochs of the valid runs: sqrt((10*1 + 30*4 + 10*1) / 50)
    assert c["consistency_valid_runs"] == pytest.approx(math.sqrt(140 / 50))
    assert c["holds"] == {"geometric_mean_ratio": True, "better_fraction": True, "consistency": False}
    assert not c["all_hold"]


def _mini_study(tmp_path, path):
    d = yaml.safe_load(open(__import__("scenarios.tune_study", fromlist=["x"]).STUDIES / "tune-handmade-v1.yaml"))
    d["study"] = "tune-test"
    d["train"] = [{"source": path, "indices": [1]}]
    d["holdout"] = [{"source": path, "indices": [2, 3]}]
    d["estimators"] = {"default": {"filter": "ukf", "smooth": False}}
    d["tune"].update(budget=4, popsize=3)
    d["adaptive"].update(timesteps=16, n_steps=8, batch_size=8, segment_s=10.0)
    p = tmp_path / "tune-test.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def test_study_runs_resumes_and_its_noise_file_feeds_pigtwin_estimate(short_run, tmp_path):  # noqa: F811
    from estimator.config import NoiseModel, gates_from_noise_file
    from scenarios.tune_study import run_study
    path, cache = short_run
    sp = _mini_study(tmp_path, path)
    out = tmp_path / "study"
    logs = []
    rep = run_study(sp, out, adaptive=False, log=logs.append, cache_dir=cache)
    for f in ("report.json", "report.md", "heldout.png", "tuned-default-yang2012-mems.yaml",
              "tuned-default-adis16465-like.yaml"):
        assert (out / f).is_file(), f
    e = rep["estimators"]["default"]
    assert e["tuned_vs_handmade"]["n_runs"] == 4            # 2 held-out runs x 2 grades
    assert rep["adaptive"] == {"skipped": "--no-adaptive"}
    for g in ("yang2012-mems", "adis16465-like"):
        t = e["grades"][g]["tuned"]
        assert t["objective"] <= t["start_objective"] and t["n_evals"] == 4
        assert [r["run"][1] for r in e["grades"][g]["holdout"]["tuned"]] == [2, 3]
    assert e["grades"]["adis16465-like"]["holdout"]["tuned"][0]["run"][0].endswith("[imu=adis16465-like]")
    # the tuned file: noise + gates, and pigtwin estimate --noise reproduces the study's held-out error
    nf = out / "tuned-default-yang2012-mems.yaml"
    t = e["grades"]["yang2012-mems"]["tuned"]
    assert NoiseModel.from_file(nf) == NoiseModel.from_dict(t["noise"])
    assert gates_from_noise_file(nf) == pytest.approx(t["gates"])
    ref = estimate_cli_rms(path, cache, 2, nf, tmp_path / "est")
    assert ref == pytest.approx(e["grades"]["yang2012-mems"]["holdout"]["tuned"][0]["horizontal_rms_m"], rel=2e-3)
    # a second run reuses every stage and writes the same report
    logs2 = []
    rep2 = run_study(sp, out, adaptive=False, log=logs2.append, cache_dir=cache)
    assert sum("reused" in x for x in logs2) == 4
    assert json.dumps(rep2["estimators"], sort_keys=True) == json.dumps(rep["estimators"], sort_keys=True)
    md = (out / "report.md").read_text()
    assert "Criterion (fixed in the study file" in md and "| yang2012-mems |" in md


def test_study_adaptive_stage_runs_when_sb3_is_installed(short_run, tmp_path):  # noqa: F811
    pytest.importorskip("stable_baselines3")
    from scenarios.tune_study import run_study
    path, cache = short_run
    sp = _mini_study(tmp_path, path)
    rep = run_study(sp, tmp_path / "study", adaptive=True, log=lambda *_: None, cache_dir=cache)
    a = rep["adaptive"]
    assert a["adaptive_vs_tuned"]["n_runs"] == 4
    for g in ("yang2012-mems", "adis16465-like"):
        assert len(a["grades"][g]["adaptive"]) == 2 and a["grades"][g]["timesteps"] == 16


@pytest.mark.parametrize("edit, needle", [
    (lambda d: d.update(bogus=1), "unknown key"),
    (lambda d: d.pop("criterion"), "missing key"),
    (lambda d: d["grades"][0].update(handmade="no-such-noise-v9"), "hand-made noise file not found"),
    (lambda d: d["holdout"].append({"source": "no-such-scenario-v1", "indices": [1]}), "no-such-scenario-v1"),
])
def test_study_bad_input_exits_2_before_work(tmp_path, capsys, edit, needle):
    from scenarios.cli import main
    from scenarios.tune_study import STUDIES
    d = yaml.safe_load((STUDIES / "tune-handmade-v1.yaml").read_text())
    edit(d)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d))
    out = tmp_path / "out"
    assert main(["tune", "--study", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and "Traceback" not in err[0]
    assert not out.exists()


def test_noise_file_gate_section_checked(tmp_path):
    from estimator.config import gates_from_noise_file
    from navcore.errors import InputError
    p = tmp_path / "n.yaml"
    p.write_text("noise: {nhc_mps: 0.1}\nestimator: {gate_sigma: -1}\n")
    with pytest.raises(InputError, match="positive"):
        gates_from_noise_file(p)
    p.write_text("noise: {nhc_mps: 0.1}\nestimator: {ukf_alpha: 1}\n")
    with pytest.raises(InputError, match="unknown gate"):
        gates_from_noise_file(p)
    p.write_text("nhc_mps: 0.1\n")
    assert gates_from_noise_file(p) == {}


def test_study_estimator_subsets_share_one_out_folder(short_run, tmp_path):  # noqa: F811
    """Configurations computed by separate runs (``only``) are reused by the full run, which reports all."""
    from navcore.errors import InputError
    from scenarios.tune_study import run_study
    path, cache = short_run
    sp = _mini_study(tmp_path, path)
    d = yaml.safe_load(sp.read_text())
    d["estimators"]["ekf"] = {"filter": "ekf", "smooth": False}
    d["tune"].update(budget=2, popsize=2)
    sp.write_text(yaml.safe_dump(d, sort_keys=False))
    out = tmp_path / "study"
    part = run_study(sp, out, adaptive=False, log=lambda *_: None, cache_dir=cache, only=["ekf"])
    assert list(part["estimators"]) == ["ekf"]
    logs = []
    full = run_study(sp, out, adaptive=False, log=logs.append, cache_dir=cache)
    assert list(full["estimators"]) == ["default", "ekf"]
    assert sum("reused" in x for x in logs) == 4           # ekf's tune + holdout stages for the 2 grades
    with pytest.raises(InputError, match="unknown estimator"):
        run_study(sp, out, adaptive=False, log=lambda *_: None, cache_dir=cache, only=["nope"])
