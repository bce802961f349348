"""Issue 17: the rough edges a new user hits, one test per fixed defect (fast: no twin run except the
3-run tiny dataset whose card example is executed literally)."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args, **kw):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "scenarios.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          env=env, timeout=120, **kw)


def test_scenarios_family_flag_lists_families_and_pipeline_names():
    r = _cli("scenarios", "--family")
    assert r.returncode == 0
    first = r.stdout.splitlines()[0].split()
    assert first[0] == "family"
    assert "bend-slip-family-v1" in r.stdout and "yang2012-track-v1 " not in r.stdout
    r = _cli("scenarios")
    assert r.returncode == 0 and "yang2012-track-v1" in r.stdout
    assert ".yaml" not in r.stdout            # pipelines/x.yaml is shown as its name, like the others
    row = next(l for l in r.stdout.splitlines() if l.startswith("yang2012-track-reverse-v1 "))
    assert row.split()[1] == "yang2012-track-reverse-v1"


def test_unknown_scenario_is_named_not_a_field():
    r = _cli("run", "no-such-scenario", "--out", "/nonexistent/x")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "unknown scenario 'no-such-scenario'" in r.stderr and "field" not in r.stderr


def test_pybullet_banner_is_suppressed():
    code = "from twin.pybullet_import import import_pybullet; p = import_pybullet(); print('ok', p.DIRECT)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 0 and r.stdout.strip().startswith("ok")
    assert "build time" not in r.stdout + r.stderr


def test_progress_quiet_with_no_progress_and_off_a_terminal(tmp_path):
    from scenarios.progress import Steps, enabled

    class Tty:
        def isatty(self):
            return True

    assert enabled(False, Tty()) and not enabled(True, Tty())
    with open(tmp_path / "f", "w") as f:
        assert not enabled(False, f)
    with Steps(["a", "b"], "x", False) as st:     # a disabled bar draws nothing and does not fail
        st.step("a")
        st.step("b")
        assert st.bar is None


def test_estimate_into_run_estimate_is_scored_under_its_name(tmp_path):
    from navcore.schema import write_json_atomic
    from scenarios.score_cli import solutions_in

    run = tmp_path / "RUN"
    (run / "estimate").mkdir(parents=True)
    (run / "estimate" / "solution.parquet").write_bytes(b"x")
    write_json_atomic(run / "estimate" / "estimate.json", {"mode": "aided ekf + smoother"})
    assert solutions_in(run) == {"smoother": run / "estimate" / "solution.parquet"}
    write_json_atomic(run / "estimate" / "estimate.json", {"mode": "aided ukf"})
    assert solutions_in(run) == {"filter": run / "estimate" / "solution.parquet"}
    # pigtwin estimate --out RUN (the old place) still works
    (run / "solution.parquet").write_bytes(b"x")
    write_json_atomic(run / "estimate.json", {"mode": "aided ekf + smoother"})
    assert solutions_in(run) == {"smoother": run / "solution.parquet"}


def test_montecarlo_summary_heading_in_words_and_final_folder_name(tmp_path, monkeypatch):
    from types import SimpleNamespace

    from scenarios import montecarlo as mc
    from scenarios import simulate_cli

    h = mc.summary_heading({"scenario": "short-v1", "scenario_sha256": "ab" * 32}, "noise", 3, 5)
    assert h == "Monte-Carlo study of scenario short-v1: 5 runs, vary noise, seed 3"
    assert "{" not in h and "sha256" not in h

    def fake_simulate(sc, out, progress=False, log=print):     # logs its output folder, as the real one does
        out.mkdir(parents=True)
        (out / "truth.parquet").write_bytes(b"x")
        log(f"pigtwin simulate: wrote {out}")
        return {"status": "ok"}
    monkeypatch.setattr(simulate_cli, "simulate_scenario", fake_simulate)
    lines = []
    mc._prepare_base(tmp_path, SimpleNamespace(id="t", seed=1), lines.append)
    assert any(str(tmp_path / "base") in ln for ln in lines), lines
    assert not any(".tmp" in ln for ln in lines), lines
    assert (tmp_path / "base" / "truth.parquet").exists()


def test_montecarlo_histogram_counts_are_integers(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from scenarios import montecarlo as mc
    figs = []
    real = Figure.savefig

    def keep(self, *a, **k):
        figs.append(self)
        self.canvas.draw()
        return real(self, *a, **k)
    monkeypatch.setattr(Figure, "savefig", keep)
    d = np.linspace(0, 100, 5)
    evd = {"distance_m": d, **{f"filter_{q}_m": d * 0.01 for q in ("p95", "p50", "rms", "sigma_rms")}}
    rng = np.random.default_rng(1)
    radial = {"filter": (rng.normal(0, 1, 7), rng.normal(0, 1, 7))}
    stats = {"n_ok": 7, "filter": {"endpoint_cep50_m": 1.0, "endpoint_cep95_m": 2.0}}
    mc.plot_study(tmp_path, evd, radial, stats, ["filter"])
    hist_axes = [ax for f in figs for ax in f.axes if "end-point error" in ax.get_title()]
    assert hist_axes
    for ax in hist_axes:
        ticks = ax.get_yticks()
        assert len(ticks) >= 2 and np.allclose(ticks, np.round(ticks)), ticks


def _line_table(n=50, heading0=-1e-15):
    s = np.linspace(0, 10, n)
    lat = np.full(n, 0.5) + s * 1e-7
    z = np.zeros(n)
    return {"time_s": s, "arclength_m": s, "lat_rad": lat, "lon_rad": np.full(n, 1.0), "height_m": z + 10.0,
            "roll_rad": z, "pitch_rad": z, "heading_rad": np.r_[heading0, np.full(n - 1, 2 * np.pi - 1e-9)],
            "sigma_e_m": z, "sigma_n_m": z, "sigma_u_m": z}


def test_csv_heading_is_in_0_360(tmp_path):
    from estimator.export import heading_deg_0_360, write_csv

    h = heading_deg_0_360(np.array([-1e-15, 2 * np.pi - 1e-9, np.pi, -np.pi / 2]))
    assert np.all((h >= 0) & (h < 360)) and h[2] == 180.0 and h[3] == 270.0
    write_csv(tmp_path / "c.csv", _line_table(), spacing_m=0.5)
    rows = (tmp_path / "c.csv").read_text().splitlines()[1:]
    hd = np.array([float(r.split(",")[7]) for r in rows])
    assert np.all((hd >= 0) & (hd < 360))


def test_kml_heights_are_not_claimed_above_sea_level(tmp_path):
    from estimator.export import write_kml

    write_kml(tmp_path / "c.kml", _line_table(), spacing_m=1.0)
    t = (tmp_path / "c.kml").read_text()
    assert "<altitudeMode>absolute</altitudeMode>" not in t
    assert "<altitudeMode>clampToGround</altitudeMode>" in t and "ellipsoidal" in t


def test_weld_score_is_zero_for_the_truth_and_counts_welds():
    from scenarios.score import score_welds

    n = 200
    t = np.linspace(0, 20, n)
    s = t * 1.0
    truth = {"time_s": t, "arclength_m": s, "lat_rad": 0.5 + s * 1.57e-7, "lon_rad": np.full(n, 1.0),
             "height_m": np.zeros(n)}
    welds = {"weld_id": np.arange(3), "s_m": np.array([5.0, 10.0, 50.0]), "bead_height_m": np.zeros(3)}
    r = score_welds(welds, truth, truth)
    assert r["welds_passed"] == 2 and r["weld_horizontal_error_max_m"] < 1e-6
    off = dict(truth, lat_rad=truth["lat_rad"] + 1.0 / 6.37e6)        # ~1 m north
    r = score_welds(welds, truth, off)
    assert 0.9 < r["weld_horizontal_error_rms_m"] < 1.1


def test_verdict_is_three_lines_naming_the_winner_and_consistency():
    from scenarios.run_cli import verdict_lines

    rows = [{"label": "the seed's method", "kind": "filter", "h_rms": 30.0, "h_max": 60.0, "consistency": 20.0,
             "uncorrected": 7.3},
            {"label": "pigtwin's processing", "kind": "smoother", "h_rms": 6.0, "h_max": 12.0, "consistency": 0.9,
             "uncorrected": 7.3}]
    v = verdict_lines(rows)
    assert len(v) == 3
    assert v[0].startswith("Verdict: pigtwin's processing wins") and "6.00 m" in v[0]
    assert "5.0x better than the seed's method" in v[1] and "7.30 m" in v[1]
    assert "0.90: consistent" in v[2] and "the seed's method 20.00" in v[2]


def test_processings_are_the_studys(tmp_path):
    from scenarios import study_generalisation as study
    from scenarios.run_cli import processings
    from scenarios.spec import resolve_scenario

    sc = resolve_scenario("yang2012-track-v1")
    truth = {"arclength_m": np.array([1.0, 397.0])}
    ps = processings(sc, truth, "end")
    assert [p.name for p in ps] == ["scenario", "pigtwin", "pigtwin-survey"]
    assert ps[0].label == "the seed's method" and ps[0].estimator == {"filter": "ukf", "smooth": False}
    assert ps[1].estimator == {**study.ESTIMATOR, "use_markers": False} and ps[1].sensors is None
    assert ps[2].estimator == study.run_estimator(True)
    assert ps[2].sensors["markers"] == study.survey_markers(396.0)
    assert ps[2].sensors["markers"]["arclengths_m"] == [study.LAUNCHER_S_M, 396.0]


def test_view3d_embeds_plotly_without_any_http_and_equal_axes():
    pytest.importorskip("plotly")
    from scenarios import view3d

    n = 100
    s = np.linspace(0, 100, n)
    truth = {"time_s": s, "arclength_m": s, "lat_rad": 0.5 + s * 1.57e-7, "lon_rad": np.full(n, 1.0),
             "height_m": 0.02 * np.sin(s)}
    fig, note = view3d.figure(truth, {"pigtwin": ("pigtwin", truth)},
                              welds={"weld_id": np.arange(3), "s_m": np.array([10.0, 20.0, 30.0])})
    assert "vertical exaggerated" in note            # 0.04 m against 100 m: stated, never silent
    h = view3d.html_div(fig)
    assert "http" not in h and "Plotly.newPlot" in h and len(h) > 1_000_000   # plotly.js embedded
    truth3 = dict(truth, height_m=5.0 * np.sin(s / 10))
    _, note3 = view3d.figure(truth3, {})
    assert note3.startswith("equal axis scaling")


def test_report_base64_never_spells_http(tmp_path):
    from scenarios.report import _b64_png, _e

    p = tmp_path / "x.png"
    raw = b"\x86\xdb\x69\x86\xdb\x69" * 4           # base64 of these bytes contains 'http'
    import base64
    assert "http" in base64.b64encode(raw).decode()
    p.write_bytes(raw)
    out = _b64_png(p)
    assert "http" not in out and base64.b64decode("".join(out.split())) == raw
    assert "http" not in _e("see https://example.org")


def test_pig_urdf_has_visual_geometry_and_unchanged_collisions():
    from twin.pig import PigConfig, generate_urdf

    u = generate_urdf(PigConfig(), 0.2986)
    links = re.findall(r'<link name="(\w+)">(.*?)</link>', u, re.S)
    vis = {n: len(re.findall(r"<visual", body)) for n, body in links}
    assert vis["base"] >= 5 and vis["arm"] >= 1 and vis["wheel"] >= 1
    assert vis["pendulum_b1"] == 2 and vis["pendulum_b2"] == 2
    assert "<cylinder" in dict(links)["wheel"]
    # the dynamics see only inertial + collision: 2 cup spheres and the wheel sphere, as before
    assert len(re.findall(r"<collision", u)) == 3 and len(re.findall(r"<inertial>", u)) == 5
    assert all(re.search(r"<collision.*?<sphere", b, re.S) for n, b in links if "<collision" in b)


def test_allan_cli_tau_range_and_bandwidth_default(tmp_path, capsys):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from sensors.allan import BANDWIDTH_TAUS, main, sensor_bandwidth_hz

    rng = np.random.default_rng(0)
    fs, n = 200.0, 200 * 600
    x = rng.standard_normal(n) * 0.01
    b = np.exp(-2 * np.pi * 40 / fs)                       # one-pole 40 Hz low-pass (the anti-alias filter)
    from scipy.signal import lfilter

    y = lfilter([1 - b], [1, -b], x)
    d = tmp_path / "logs"
    d.mkdir()
    from navcore import schema

    cols = {c.name: np.zeros(n) for c in schema.TABLES["imu"].columns}
    cols.update(time_s=np.arange(n) / fs, gyro_x_radps=y)
    schema.write_table(d / "imu.parquet", "imu", cols)
    assert sensor_bandwidth_hz(d / "imu.parquet", "gyro_x_radps") is None
    (d / "meta.json").write_text(json.dumps({"sensor_model": {"imu": {"gyro": {"bandwidth_hz": 40.0}}}}))
    assert sensor_bandwidth_hz(d / "imu.parquet", "gyro_x_radps") == 40.0
    assert main([str(d / "imu.parquet"), "--columns", "gyro_x_radps", "--out", str(tmp_path / "a.png")]) == 0
    fit = json.loads(capsys.readouterr().out)["fits"]["gyro_x_radps"]
    assert fit["tau_range_s"][0] == pytest.approx(BANDWIDTH_TAUS / 40.0)
    assert main([str(d / "imu.parquet"), "--columns", "gyro_x_radps", "--out", str(tmp_path / "b.png"),
                 "--tau-min", "0.01", "--tau-max", "20"]) == 0
    fit2 = json.loads(capsys.readouterr().out)["fits"]["gyro_x_radps"]
    assert fit2["tau_range_s"] == [0.01, 20.0]
    assert main([str(d / "imu.parquet"), "--columns", "gyro_x_radps", "--tau-min", "5", "--tau-max", "1"]) == 2


def test_dataset_card_example_runs_literally_on_three_runs(tmp_path, monkeypatch):
    pd = pytest.importorskip("pandas")
    from tests.test_dataset import TINY
    from scenarios import dataset as ds

    monkeypatch.setenv("PIGTWIN_CACHE", str(tmp_path / "cache"))
    fam = tmp_path / "tiny.yaml"
    fam.write_text(TINY)
    out = tmp_path / "ds"
    r = ds.build_dataset(fam, 3, out, seed=4, workers=1, log=lambda *a: None)
    assert r["ok"] == 3
    card = (out / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", card, re.S).group(1).replace("DIR", str(out))
    ns: dict = {}
    exec(code, ns)                                     # noqa: S102 - the card's example, literally
    ids = ["run-00000", "run-00001", "run-00002"]
    for name in ("imu", "truth"):
        df = ns[name]
        assert sorted(set(df.index.get_level_values(0))) == ids
        for rid in ids:
            f = out / "runs" / rid / ("logs/imu.parquet" if name == "imu" else "truth.parquet")
            assert len(df.loc[rid]) == len(pd.read_parquet(f))
    ex = re.search(r'imu\.loc\["(run-\d+)"\]', card).group(1)
    assert ex in ids
    # the card's truth columns are those of the files; the slip arclength is said to be the wheel's
    truth_sec = card.split("### truth")[1].split("###")[0]
    assert "f_b_x_mps2" not in truth_sec and "omega_ib_x_radps" not in truth_sec and "`arclength_m`" in truth_sec
    assert "wheel" in card.split("**slips and lift-offs**")[1].split("- **stuck**")[0]
