"""Issue 14: every hostile input of the issue gives one line `pigtwin: error: FILE, field 'KEY' ...` and
exit 2 before any work (nothing left in --out), or a bounded, clearly reported failure; the estimator
says when it is lost (health verdict, warning line, exit code)."""
from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from navcore import schema
from navcore.errors import InputError
from navcore.yamlio import MAX_YAML_NODES, load_yaml
from scenarios.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]


def one_line_error(rc, err, *needles):
    assert rc == 2, err
    lines = [ln for ln in err.strip().splitlines() if ln.strip() and not ln.startswith("pybullet build time")]
    assert len(lines) == 1, err
    assert lines[0].startswith("pigtwin: error: "), err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def cli(args, capsys):
    rc = cli_main([str(a) for a in args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def files_in(p: Path) -> list:
    return sorted(x for x in p.rglob("*") if x.is_file()) if p.exists() else []


def scenario(tmp_path, body: str, name="s.yaml") -> Path:
    p = tmp_path / name
    p.write_text("id: t\npipeline: short-v1\n" + body)
    return p


# ----------------------------------------------------------------------------- YAML reader
def test_yaml_exponent_floats_and_strings():
    d = load_yaml("a: 1.0e6\nb: 1e-3\nc: -2E+2\nd: 7\ne: '1e3'\nf: x1e3\n")
    assert d == {"a": 1.0e6, "b": 1e-3, "c": -200.0, "d": 7, "e": "1e3", "f": "x1e3"}
    assert isinstance(d["d"], int)


def test_yaml_alias_bomb_is_refused_quickly():
    levels = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for i, name in enumerate("bcdefgh"):
        prev = "abcdefgh"[i]
        levels.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]")
    text = "\n".join(levels) + "\n"
    assert len(text) < 700
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="expands to more than"):
        load_yaml(text, "bomb.yaml")
    assert time.perf_counter() - t0 < 2.0
    # just under the limit is fine
    load_yaml("a: [" + ", ".join(["1"] * (MAX_YAML_NODES // 2)) + "]")
    with pytest.raises(InputError, match="recursive"):
        load_yaml("a: &a [*a]")


def test_alias_bomb_in_scenario_description(tmp_path, capsys):
    body = "description: &a [x, x, x, x, x, x, x, x, x, x]\n"
    p = tmp_path / "bomb.yaml"
    lines = ["id: t", "pipeline: short-v1", "x0: &x0 [q, q, q, q, q, q, q, q, q, q]"]
    for i in range(1, 8):
        lines.append(f"x{i}: &x{i} [" + ", ".join([f"*x{i - 1}"] * 10) + "]")
    p.write_text("\n".join(lines) + "\n")
    rc, out, err = cli(["simulate", p, "--out", tmp_path / "o"], capsys)
    one_line_error(rc, err, str(p), "expands to more than")
    assert not (tmp_path / "o").exists()
    del body


def test_yaml_1e6_accepted_in_scenario(tmp_path):
    from scenarios.spec import load_scenario

    sc = load_scenario(scenario(tmp_path, "drive: {static_s: 2.5e0, launch_accel_mps2: 5e-1}\n"))
    assert sc.drive.static_s == 2.5 and sc.drive.launch_accel_mps2 == 0.5


# ----------------------------------------------------------------------------- simulate: never-moving runs
@pytest.mark.parametrize("body, field", [
    ("drive: {profile: [[0.0, 0.0]]}\n", "drive.profile"),
    ("drive: {launch_accel_mps2: 0}\n", "drive.launch_accel_mps2"),
    ("drive: {static_s: 1000000.0}\n", "drive.static_s"),
    ("drive: {stops: [{at_s_m: 5.0, duration_s: 1.0e5}]}\n", "drive.stops[0].duration_s"),
    ("sensors: {imu: {preset: nope}}\n", "sensors.imu.preset"),
    ("sensors: {odometer: {rate_hz: 7}}\n", "sensors.odometer.rate_hz"),
    ("estimator: {filter: kalman}\n", "estimator"),
    ("description: [1, 2]\n", "description"),
    ("seed: -1\n", "seed"),
])
def test_scenario_refused_before_physics(tmp_path, capsys, body, field):
    p = scenario(tmp_path, body)
    out = tmp_path / "o"
    t0 = time.perf_counter()
    rc, _, err = cli(["simulate", p, "--out", out, "--no-progress"], capsys)
    line = one_line_error(rc, err, str(p), field)
    assert time.perf_counter() - t0 < 10.0, "checked before the physics"
    assert files_in(out) == []
    del line


def test_pipeline_ref_leaving_the_cache(tmp_path, capsys):
    p = tmp_path / "s.yaml"
    p.write_text("id: t\npipeline: ../../../../etc/passwd\n")
    rc, _, err = cli(["simulate", p, "--out", tmp_path / "o"], capsys)
    one_line_error(rc, err, str(p), "'pipeline'")
    from twin.pipeline_mesh import pipeline_assets

    with pytest.raises(InputError):
        pipeline_assets("../short-v1")


def test_simulate_options(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    rc, _, err = cli(["simulate", "short-v1", "--out", f], capsys)
    one_line_error(rc, err, str(f), "--out")
    assert f.read_text() == "x"
    rc, _, err = cli(["simulate", "short-v1", "--out", tmp_path / "o", "--seed", "-5"], capsys)
    one_line_error(rc, err, "--seed")
    rc, _, err = cli(["simulate", "short-v1", "--out", tmp_path / "o", "--max-time", "-5"], capsys)
    one_line_error(rc, err, "--max-time")
    rc, _, err = cli(["simulate", "short-v1", "--out", "/proc/pigtwin-no/out"], capsys)
    one_line_error(rc, err, "/proc/pigtwin-no/out", "not writable")
    assert not (tmp_path / "o").exists()


def test_idle_guard_from_t0_stops_a_run_that_never_progresses(tmp_path, capsys):
    """A time-based profile that drops to 0 and stays there: the twin's no-progress guard
    (twin.idle_timeout_s, from t = 0) ends the run; simulate exits 3 with one clear line."""
    p = scenario(tmp_path, "drive: {basis: t, profile: [[0.0, 0.5], [1.0, 0.0]], static_s: 0.5}\n"
                           "twin: {idle_timeout_s: 4.0}\nsensors: {raw_adc: false}\n")
    t0 = time.perf_counter()
    rc, out, err = cli(["simulate", p, "--out", tmp_path / "o", "--no-progress"], capsys)
    assert time.perf_counter() - t0 < 120
    assert rc == 3, (out, err)
    tw = json.loads((tmp_path / "o" / "twin.json").read_text())
    assert tw["status"] == "stuck" and "no progress" in tw["failure"]["detail"]
    assert tw["sim_time_s"] < 10.0
    assert "run did not complete" in err and "Traceback" not in err


# ----------------------------------------------------------------------------- pipeline build limits
@pytest.mark.parametrize("seg, id_m, field", [
    ("{type: straight, length_m: 1e9}", 0.3, "segments[0]"),
    ("{type: straight, length_m: 10}", 1e-6, "inner_diameter_m"),
])
def test_pipeline_limits(tmp_path, capsys, seg, id_m, field):
    spec = tmp_path / "p.yaml"
    spec.write_text(f"name: p\ninner_diameter_m: {id_m}\nlaunch: {{lat_deg: 1, lon_deg: 1, h_m: 0, heading_deg: 0}}\n"
                    f"segments:\n  - {seg}\n")
    t0 = time.perf_counter()
    rc, _, err = cli(["pipeline", "build", spec, "--out", tmp_path / "o"], capsys)
    one_line_error(rc, err, str(spec), field)
    assert time.perf_counter() - t0 < 5
    assert not (tmp_path / "o").exists()


def test_pipeline_segment_count_limit():
    from twin.pipeline import MAX_SEGMENTS, parse_spec

    d = {"name": "p", "inner_diameter_m": 0.3, "launch": {"lat_deg": 1, "lon_deg": 1, "h_m": 0, "heading_deg": 0},
         "segments": [{"type": "straight", "length_m": 1.0}] * (MAX_SEGMENTS + 1)}
    with pytest.raises(InputError, match="limit"):
        parse_spec(d, "p.yaml")


# ----------------------------------------------------------------------------- dataset / montecarlo options
def test_dataset_options(tmp_path, capsys):
    out = tmp_path / "ds"
    rc, _, err = cli(["dataset", "bend-slip-family-v1", "--runs", "1", "--out", out, "--max-time", "-5"], capsys)
    one_line_error(rc, err, "--max-time")
    rc, _, err = cli(["dataset", "bend-slip-family-v1", "--runs", "1", "--out", out, "--scheduler",
                      "not-an-address"], capsys)
    one_line_error(rc, err, "--scheduler")
    f = tmp_path / "afile"
    f.write_text("")
    rc, _, err = cli(["dataset", "bend-slip-family-v1", "--runs", "1", "--out", f], capsys)
    one_line_error(rc, err, "--out")
    assert not out.exists()


def test_scheduler_that_does_not_answer(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PIGTWIN_SCHEDULER_TIMEOUT_S", "2")
    t0 = time.perf_counter()
    rc, _, err = cli(["montecarlo", "short-v1", "--runs", "1", "--out", tmp_path / "mc", "--scheduler",
                      "tcp://127.0.0.1:1"], capsys)
    one_line_error(rc, err, "--scheduler", "cannot connect")
    assert time.perf_counter() - t0 < 20
    assert not (tmp_path / "mc").exists()


def test_family_speed_above_twin_range(tmp_path, capsys):
    src = (ROOT / "scenarios" / "families" / "bend-slip-family-v1.yaml").read_text()
    import re

    text = re.sub(r"(?m)^(\s*speed_mps:).*$", r"\1 {uniform: [100, 200]}", src)
    text = re.sub(r"(?m)^family: .*$", "family: fast", text)
    f = tmp_path / "fast.yaml"
    f.write_text(text)
    rc, _, err = cli(["dataset", f, "--runs", "1", "--out", tmp_path / "ds"], capsys)
    one_line_error(rc, err, str(f), "drive.speed_mps", "10 m/s")
    assert not (tmp_path / "ds").exists()


# ----------------------------------------------------------------------------- estimate inputs
@pytest.fixture(scope="module")
def line_logs():
    from test_filters_common import synth_logs

    return synth_logs(1, "line")


def _write_logfolder(folder: Path, logs, meta=None):
    folder.mkdir(parents=True, exist_ok=True)
    schema.write_table(folder / "imu.parquet", "imu", logs.imu)
    schema.write_table(folder / "odometer.parquet", "odometer", logs.odometer)
    schema.write_table(folder / "pendulum.parquet", "pendulum", logs.pendulum)
    s = logs.init.state if hasattr(logs, "init") else None
    del s
    schema.write_json_atomic(folder / "meta.json", meta)
    return folder


@pytest.fixture(scope="module")
def line_folder(tmp_path_factory, line_logs):
    logs, init, truth, _ = line_logs
    meta = {"launch_lat_deg": math.degrees(float(truth["lat_rad"][0])),
            "launch_lon_deg": math.degrees(float(truth["lon_rad"][0])), "launch_height_m": float(truth["height_m"][0]),
            "launcher_azimuth_deg": math.degrees(float(truth["heading_rad"][0])), "imu_rate_hz": 200.0,
            "static_s": 3.0}
    return _write_logfolder(tmp_path_factory.mktemp("line") / "logs", logs, meta), meta


def _variant(tmp_path, line_folder, *, meta=None, odo_shift=0.0):
    folder, m0 = line_folder
    f = tmp_path / "logs"
    f.mkdir()
    for name in ("imu", "odometer", "pendulum"):
        tab = schema.read_table(folder / f"{name}.parquet", name)
        if name == "odometer" and odo_shift:
            tab["time_s"] = tab["time_s"] + odo_shift
        schema.write_table(f / f"{name}.parquet", name, tab)
    schema.write_json_atomic(f / "meta.json", m0 if meta is None else meta)
    return f


@pytest.mark.parametrize("key, value, field", [
    ("launch_lat_rad", "north", "launch_lat_rad"),
    ("launcher_azimuth_rad", None, "launcher_azimuth_rad"),
    ("static_s", "ten", "static_s"),
])
def test_meta_values_refused(tmp_path, capsys, line_folder, key, value, field):
    meta = dict(line_folder[1])
    meta.pop("launch_lat_deg") if key == "launch_lat_rad" else None
    meta.pop("launcher_azimuth_deg") if key == "launcher_azimuth_rad" else None
    meta[key] = value
    f = _variant(tmp_path, line_folder, meta=meta)
    rc, _, err = cli(["estimate", f, "--out", tmp_path / "o"], capsys)
    one_line_error(rc, err, str(f / "meta.json"), field)
    assert not (tmp_path / "o").exists()


def test_odometer_on_another_clock(tmp_path, capsys, line_folder):
    f = _variant(tmp_path, line_folder, odo_shift=1e5)
    rc, _, err = cli(["estimate", f, "--out", tmp_path / "o"], capsys)
    one_line_error(rc, err, "odometer.parquet", "time_s", "time base")


def test_estimate_options_and_files(tmp_path, capsys, line_folder):
    f = line_folder[0]
    out = tmp_path / "o"
    # --noise: a directory, a binary file, a boolean
    rc, _, err = cli(["estimate", f, "--out", out, "--noise", tmp_path], capsys)
    one_line_error(rc, err, "--noise" if False else str(tmp_path), "not a regular file")
    b = tmp_path / "bin.yaml"
    b.write_bytes(bytes(range(256)) * 4)
    rc, _, err = cli(["estimate", f, "--out", out, "--noise", b], capsys)
    one_line_error(rc, err, str(b))
    n = tmp_path / "n.yaml"
    n.write_text("odometer_mps: true\n")
    rc, _, err = cli(["estimate", f, "--out", out, "--noise", n], capsys)
    one_line_error(rc, err, str(n), "odometer_mps")
    # --static-s longer than the log
    rc, _, err = cli(["estimate", f, "--out", out, "--static-s", "1e9"], capsys)
    one_line_error(rc, err, "--static-s", "longer than the IMU log")
    # --initial at 1e6 m/s
    ini = tmp_path / "ini.csv"
    ini.write_text("time_s,lat_deg,lon_deg,height_m,vel_e,vel_n,vel_u,roll_deg,pitch_deg,heading_deg\n"
                   "0,41.7,123.2,0,1e6,0,0,0,0,30\n")
    rc, _, err = cli(["estimate", f, "--out", out, "--initial", ini], capsys)
    one_line_error(rc, err, str(ini), "vel_e")
    # --out: a file; a read-only place
    rc, _, err = cli(["estimate", f, "--out", ini], capsys)
    one_line_error(rc, err, "--out")
    rc, _, err = cli(["estimate", f, "--out", "/proc/pigtwin-no"], capsys)
    one_line_error(rc, err, "--out", "not writable")
    assert not out.exists()


def test_raw_adc_calibration_types(tmp_path, capsys):
    from sensors import imu as imu_mod
    from sensors import trajectory
    from test_estimator_io import _raw_adc_log

    tr = trajectory.analytic_truth(trajectory.example_spec(segments=(trajectory.straight(20.0),)))
    imu = imu_mod.ideal_imu(tr)
    run, _, chans = _raw_adc_log(tmp_path / "raw", tr, imu)
    for key, val in (("bits", "twelve"), ("static_s", "ten")):
        cal = tmp_path / f"cal_{key}.json"
        cal.write_text(json.dumps({"bits": 12, "channels": chans, key: val}))
        rc, _, err = cli(["estimate", run, "--out", tmp_path / "o", "--calibration", cal], capsys)
        one_line_error(rc, err, str(cal), f"field '{key}'")
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- static detector
def test_static_detector_finds_exactly_30s_and_static_s_wins():
    from sensors.imu import ideal_imu
    from sensors.trajectory import TrajectorySpec, analytic_truth, straight

    from estimator.init import detect_static, initialize
    from estimator.io import Logs

    spec = TrajectorySpec(segments=(straight(40.0),), speed_mps=1.0, accel_time_s=3.0, static_s=30.0, static_end_s=1.0)
    tr = analytic_truth(spec)
    imu = ideal_imu(tr)
    t = imu["time_s"]
    g = np.stack([imu[f"gyro_{a}_radps"] for a in "xyz"], 1)
    a = np.stack([imu[f"accel_{a}_mps2"] for a in "xyz"], 1)
    e = detect_static(t, g, a)
    assert t[e - 1] - t[0] == pytest.approx(30.0, abs=1e-9)          # was 30.73 s (onset averaged in)
    sp = np.sqrt(tr["vel_e_mps"] ** 2 + tr["vel_n_mps"] ** 2 + tr["vel_u_mps"] ** 2)
    assert np.all(sp[:e] < 1e-9) and sp[e] > 0                      # the first moving sample is excluded
    rng = np.random.default_rng(3)                                    # noisy: never later than the onset + 0.1 s
    e2 = detect_static(t, g + rng.normal(0, 1e-3, g.shape), a + rng.normal(0, 0.01, a.shape))
    assert 29.0 < t[e2 - 1] - t[0] <= 30.1
    meta = {"launch_lat_rad": float(tr["lat_rad"][0]), "launch_lon_rad": float(tr["lon_rad"][0]),
            "launcher_azimuth_rad": float(tr["heading_rad"][0])}
    logs = Logs(imu, None, None, None, meta, Path("."), "schema")
    ini = initialize(logs)
    assert ini.static_source == "detected" and ini.static_s == pytest.approx(30.0)
    assert np.max(np.abs(ini.gyro_bias)) < 1e-9                       # no motion in the bias
    ini2 = initialize(logs, static_s=12.0)
    assert ini2.static_source == "option" and ini2.static_s == pytest.approx(12.0, abs=0.01)
    assert ini2.detected_static_s == pytest.approx(30.0)


def test_initial_csv_says_which_biases(tmp_path, line_folder):
    from estimator.init import initialize
    from estimator.io import load_logs

    logs = load_logs(line_folder[0])
    ini = tmp_path / "ini.csv"
    t0 = float(logs.imu["time_s"][0])
    ini.write_text("time_s,lat_deg,lon_deg,height_m,vel_e,vel_n,vel_u,roll_deg,pitch_deg,heading_deg\n"
                   f"{t0},41.7,123.2,0,0,0,0,0,0,30\n")
    res = initialize(logs, initial_csv=ini, static_s=3.0)   # (this synthetic odometer is noisy at rest)
    assert any("with --initial: gyro bias from the static segment 0 .. 3.00 s (option) applied" in n
               for n in res.notes), res.notes
    assert np.any(res.gyro_bias != 0)
    res0 = initialize(logs, initial_csv=ini, static_s=0.0)
    assert np.all(res0.gyro_bias == 0) and any("biases 0" in n for n in res0.notes)


# ----------------------------------------------------------------------------- estimator health
def _faulty(logs, kind):
    L = copy.deepcopy(logs)
    t = L.imu["time_s"]
    if kind == "gyro_step":                      # 10 deg/s on the z gyro for 20 s
        m = (t > 8.0) & (t <= 28.0)
        dt = np.diff(t, prepend=t[0] - (t[1] - t[0]))
        L.imu["gyro_z_radps"] = L.imu["gyro_z_radps"] + np.where(m, math.radians(10.0), 0.0)
        L.imu["dtheta_z_rad"] = L.imu["gyro_z_radps"] * dt
    elif kind == "frozen_odometer":              # the wheel stops counting at t = 10 s
        d = L.odometer["odo_distance_m"].copy()
        k = int(np.searchsorted(L.odometer["time_s"], 10.0))
        d[k:] = d[k]
        L.odometer["odo_distance_m"] = d
    return L


@pytest.mark.parametrize("kind", ["gyro_step", "frozen_odometer"])
def test_health_flags_a_lost_filter_and_cli_exit_code(tmp_path, capsys, line_logs, line_folder, kind):
    from estimator.config import EstimatorConfig
    from estimator.health import EXIT_HEALTH_FAILED, health_report
    from estimator.runner import estimate

    logs, init, truth, _ = line_logs
    clean = health_report(estimate(logs, init, EstimatorConfig()))
    assert clean["verdict"] == "ok", clean["reasons"]
    bad = health_report(estimate(_faulty(logs, kind), init, EstimatorConfig()))
    assert bad["verdict"] == "failed", bad["reasons"]
    assert bad["observations"]["odometer"]["rejected"] > 0.2 * bad["observations"]["odometer"]["candidates"]
    assert any("rejected" in r for r in bad["reasons"])
    # the same through the command line: all outputs written, one line, exit 4, estimate.json health
    f = tmp_path / "logs"
    _write_logfolder(f, _faulty(logs, kind), line_folder[1])
    out = tmp_path / "o"
    rc, stdout, err = cli(["estimate", f, "--out", out], capsys)
    assert rc == EXIT_HEALTH_FAILED, err
    lines = [ln for ln in err.splitlines() if "health" in ln]
    assert len(lines) == 1 and "estimator health failed" in lines[0] and "Traceback" not in err
    print(f"{kind}: {lines[0]}")
    h = json.loads((out / "estimate.json").read_text())["health"]
    assert h["verdict"] == "failed" and h["reasons"]
    assert (out / "solution.parquet").exists()


def test_health_clean_cli_ok_and_suspect_warning(tmp_path, capsys, line_folder):
    out = tmp_path / "o"
    rc, _, err = cli(["estimate", line_folder[0], "--out", out], capsys)
    assert rc == 0, err
    h = json.loads((out / "estimate.json").read_text())["health"]
    assert h["verdict"] == "ok" and h["covariance"]["positive_definite"]
    assert "warning: estimator health" not in err
    assert json.loads((out / "estimate.json").read_text())["static_segment"]["source"] == "metadata"
    # suspect: a synthetic solution with 10 % of one group rejected
    from estimator.health import health_report

    n = 1000
    rej = np.zeros((n, 1), bool)
    rej[:100] = True
    sol = SimpleNamespace(innovations={"odometer": {"time_s": np.arange(n), "nis": np.ones((n, 1)), "used": ~rej,
                                                    "rejected": rej, "available": np.ones((n, 1), bool)}},
                          states={"sigma": np.ones((n, 3))}, table={"vel_e_mps": np.ones(n), "vel_n_mps": np.zeros(n),
                                                                   "vel_u_mps": np.zeros(n)})
    r = health_report(sol)
    assert r["verdict"] == "suspect" and "10 %" in r["reasons"][0]
    sol.states["sigma"][5, 1] = np.nan
    assert health_report(sol)["verdict"] == "failed"


# ----------------------------------------------------------------------------- temp files after a kill
def test_no_urdf_left_after_sigterm_or_sigkill(tmp_path):
    import os
    import signal

    env = dict(os.environ, TMPDIR=str(tmp_path), PYTHONPATH=str(ROOT))
    # a SIGKILLed run's folder (simulated: a pid that does not exist) is removed by the next twin
    stale = tmp_path / "pigtwin_999999999_abc"
    stale.mkdir()
    (stale / "pig.urdf").write_text("<robot/>")
    p = subprocess.Popen([sys.executable, "-m", "scenarios.cli", "simulate", "short-v1", "--out", str(tmp_path / "o"),
                          "--no-progress"], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 90
    while time.time() < deadline and stale.exists():
        time.sleep(0.2)
    time.sleep(1.0)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode != 0
    assert not stale.exists()
    assert not list(tmp_path.glob("pigtwin_*")), list(tmp_path.glob("pigtwin_*"))
    assert b"Traceback" not in err
