"""Generalisation study (issue 13): a 2-run matrix on the short line end to end, the fixed matrix and
the CLI's one-line errors."""
from __future__ import annotations

import json
import math

import pyarrow.parquet as pq
import pytest

from scenarios import study_generalisation as sg
from scenarios.cli import main


def test_matrix_is_fixed_and_covers_the_ranges():
    a, b = sg.build_matrix(13), sg.build_matrix(13)
    assert a == b
    assert len(a) * len(sg.PRESETS) * 2 >= 60
    assert len({c.shape for c in a}) >= 4
    assert min(c.lat_deg for c in a) == -60.0 and max(c.lat_deg for c in a) == 70.0
    assert min(c.speed_mps for c in a) == 0.5 and max(c.speed_mps for c in a) == 3.0
    assert all(0.0 <= c.heading_deg < 360.0 for c in a)
    assert max(c.heading_deg for c in a) - min(c.heading_deg for c in a) > 300.0
    assert sg.build_matrix(14) != a
    fam = [c for c in a if c.shape.startswith("family:")]
    lengths = [sg.spec_length_m(sg.case_spec(c, 13)) for c in fam]
    assert all(1000.0 <= L <= 3000.0 for L in lengths)
    spec = sg.case_spec(a[0], 13)
    assert spec["launch"]["lat_deg"] == a[0].lat_deg and spec["launch"]["heading_deg"] == a[0].heading_deg


def test_what_the_user_writes():
    # pigtwin's processing (README), no noise file and no initial sigmas: the datasheet rule does the rest
    assert sg.run_estimator(False) == {"filter": "ekf", "smooth": True, "heading_consider": True}
    assert sg.run_estimator(True) == {"filter": "ekf", "smooth": True, "marker_adjust": True, "heading_consider": True}
    for survey in (False, True):
        assert not {"noise", "noise_file", "initial"} & set(sg.run_estimator(survey))
    s = sg.run_sensors("adis16465-like", True, 250.0)
    assert s["imu"] == "adis16465-like" and s["markers"]["arclengths_m"] == [sg.LAUNCHER_S_M, 250.0]
    assert "markers" not in sg.run_sensors("adis16465-like", False, 250.0)


def test_two_run_study_on_the_short_line(tmp_path):
    case = sg.Case("case00-short-v1", "short-v1", 52.1, 37.0, 1.5, 7)
    out = tmp_path / "study"
    res = sg.run_study(out, cases=[case], presets=("stim300-like",), surveys=(False, True), workers=0,
                       log=lambda *a: None)
    rows = res["rows"]
    assert [r["status"] for r in rows] == ["ok", "ok"], res["failed"]
    tab = pq.read_table(out / "study.parquet").to_pylist()
    assert len(tab) == 2 and (out / "study.csv").exists() and (out / "study.png").stat().st_size > 10000
    for r in tab:
        for k in ("filter", "smoother", "dr"):
            assert math.isfinite(r[f"{k}_horizontal_error_rms_m"]) and math.isfinite(r[f"{k}_vertical_error_rms_m"])
        assert math.isfinite(r["smoother_consistency_position"])
        for k in sg.CRITERIA + ("ok_all",):
            assert isinstance(r[k], bool)
        assert r["ok_filter_h"] == (r["filter_horizontal_error_rms_m"] <= r["dr_horizontal_error_rms_m"])
    surveyed = [r for r in tab if r["survey"]][0]
    res_json = json.loads((out / "runs" / surveyed["run_id"] / "result.json").read_text())
    assert res_json["estimator"] == sg.run_estimator(True)
    assert len(res_json["sensors"]["markers"]["arclengths_m"]) == 2      # launcher and receiver
    kept = sorted(f.relative_to(out / "runs" / surveyed["run_id"]).as_posix()
                  for f in (out / "runs" / surveyed["run_id"]).rglob("*") if f.is_file())
    assert kept == ["done.json", "estimate/estimate.json", "result.json", "scenario.yaml", "score.json"]
    from scenarios.spec import load_scenario

    sc = load_scenario(out / "runs" / surveyed["run_id"] / "scenario.yaml")   # `pigtwin run` reproduces the run
    assert sc.seed == case.seed and sc.sensors["imu"] == "stim300-like" and sc.estimator == sg.run_estimator(True)
    text = (out / "summary.md").read_text()
    assert "| stim300-like | yes | 1 |" in text and "## Runs failing each criterion" in text
    # resume: nothing recomputed, the same table
    res2 = sg.run_study(out, cases=[case], presets=("stim300-like",), surveys=(False, True), workers=0,
                        log=lambda *a: None)
    assert res2["timing"]["truths_computed"] == 0 and res2["timing"]["runs_computed"] == 0
    assert pq.read_table(out / "study.parquet").to_pylist()[0]["filter_horizontal_error_rms_m"] == \
        tab[0]["filter_horizontal_error_rms_m"]
    # another matrix in the same folder is refused
    with pytest.raises(Exception, match="another study matrix"):
        sg.run_study(out, cases=[case], presets=("adis16465-like",), workers=0, log=lambda *a: None)


@pytest.mark.parametrize("argv, field", [
    (["--cases", "0"], "--cases"),
    (["--workers", "-1"], "--workers"),
    (["--seed", "-3"], "--seed"),
    (["--timeout", "0"], "--timeout"),
    (["--retries", "-1"], "--retries"),
])
def test_cli_bad_options_one_line_exit_2(tmp_path, capsys, argv, field):
    out = tmp_path / "o"
    rc = main(["study", "generalisation", "--out", str(out)] + argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("pigtwin: error:") and field in err[0]
    assert not out.exists()


def test_cli_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["study", "generalisation", "--out", str(f)]) == 2
    assert capsys.readouterr().err.startswith("pigtwin: error:")
