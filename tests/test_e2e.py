"""End to end: `pigtwin run` on the short scenario (twin -> sensors -> estimator -> score -> report)."""
import json
import math
import subprocess
import sys

import pytest


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("e2e") / "short"
    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "run", "short-v1", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "horiz RMS" in r.stdout      # the summary table
    (out / "stdout.txt").write_text(r.stdout)
    (out / "stderr.txt").write_text(r.stderr)
    return out


def test_score_is_finite_and_corrected_beats_uncorrected(run_dir):
    sc = json.loads((run_dir / "score.json").read_text())
    for kind in ("filter", "smoother", "unaided", "uncorrected"):
        for key in ("horizontal_error_rms_m", "horizontal_error_max_m", "horizontal_error_p95_m",
                    "vertical_error_rms_m", "deviation_per_12m_max_m", "deviation_per_12m_rms_m"):
            assert math.isfinite(sc[kind][key]), (kind, key)
    best = min(sc["filter"]["horizontal_error_rms_m"], sc["smoother"]["horizontal_error_rms_m"])
    assert best < sc["unaided"]["horizontal_error_rms_m"]
    assert best < sc["uncorrected"]["horizontal_error_rms_m"], (best, sc["uncorrected"]["horizontal_error_rms_m"])


def test_report_embeds_every_plot(run_dir):
    html = (run_dir / "report.html").read_text()
    pngs = sorted(p.name for p in (run_dir / "plots").glob("*.png"))
    assert {"track.png", "error_states.png", "imu.png", "error_vs_distance.png", "height.png", "bends.png"} <= set(pngs)
    assert html.count("<img src='data:image/png;base64,") == len(pngs)
    # the 3D view is interactive (plotly embedded), the file has no external resource and no "http" at all
    assert "Plotly.newPlot" in html and "http" not in html
    import re
    markup = re.sub(r"<script.*?</script>", "", html, flags=re.S)      # the HTML itself: every src/href is inline
    assert not [m for m in re.findall(r"""(?:src|href)\s*=\s*["']([^"']+)""", markup)
                if not m.startswith(("data:", "#"))]
    assert not re.findall(r"<script[^>]*\ssrc=", html)                 # no script loaded from anywhere
    for section in ("What was simulated", "How the logs were processed", "Scores", "What the numbers mean",
                    "Interactive 3D view", "commit", "seed", "run time", "girth welds"):
        assert section in html, section


def test_run_compares_three_processings_with_a_verdict(run_dir):
    comp = json.loads((run_dir / "comparison.json").read_text())
    assert [r["name"] for r in comp["processings"]] == ["scenario", "pigtwin", "pigtwin-survey"]
    assert len(comp["verdict"]) == 3 and comp["verdict"][0].startswith("Verdict: ")
    for name in ("pigtwin", "pigtwin-survey"):
        sc = json.loads((run_dir / "processings" / name / "score.json").read_text())
        assert sc["estimator"]["filter"] == "ekf" and "smoother" in sc
    assert (run_dir / "processings" / "pigtwin-survey" / "logs" / "markers.parquet").exists()
    out = (run_dir / "stdout.txt").read_text().rstrip().splitlines()
    assert out[-3].startswith("Verdict: ") and out[-2].startswith("By how much: ") and out[-1].startswith("Consistency: ")
    assert "build time" not in (run_dir / "stderr.txt").read_text()      # no pybullet banner
    gj = json.loads((run_dir / "centreline.geojson").read_text())
    assert any(f["geometry"]["type"] == "Point" for f in gj["features"])  # bend points, as pigtwin estimate writes


def test_score_cli_rewrites_score(run_dir):
    (run_dir / "score.json").unlink()
    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "score", str(run_dir)], capture_output=True, text=True)
    assert r.returncode == 0 and (run_dir / "score.json").exists()


def test_bad_scenario_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("id: bad\npipeline: short-v1\nspeeed: 3\n")
    r = subprocess.run([sys.executable, "-m", "scenarios.cli", "run", str(bad), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "speeed" in r.stderr
