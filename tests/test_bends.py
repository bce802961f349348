"""Bend detection and curvature profile against exact pipeline geometry."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from navcore import schema
from navcore.seeds import stream
from estimator.bends import curvature_profile, detect_bends
from estimator.export import write_bends

ROOT = Path(__file__).resolve().parents[1]
BENDS_V1 = ROOT / "pipelines" / "bends-v1"


def _solution_from_centreline(c, speed=1.0):
    s = np.asarray(c["s_m"], float)
    return {"time_s": s / speed, "arclength_m": s, "lat_rad": c["lat_rad"], "lon_rad": c["lon_rad"],
            "height_m": c["height_m"], "heading_rad": c["heading_rad"], "pitch_rad": c["pitch_rad"],
            "roll_rad": np.zeros_like(s)}


@pytest.fixture(scope="module")
def bends_v1():
    if not (BENDS_V1 / "centreline.parquet").exists():
        pytest.skip("pipelines/bends-v1 not built")
    c = schema.read_table(BENDS_V1 / "centreline.parquet", "centreline")
    lb = schema.read_table(BENDS_V1 / "labels" / "bends.parquet", "bends")
    return c, lb


def test_bends_v1_labels_recovered_exactly(bends_v1):
    """Every bend of the reference line (1.5D..40D, 3..90 deg, all planes incl. a rolled one)."""
    c, lb = bends_v1
    b = detect_bends(_solution_from_centreline(c))
    assert len(b["bend_id"]) == len(lb["bend_id"]) == 15
    assert np.abs(b["s_start_m"] - lb["s_start_m"]).max() < 0.01
    assert np.abs(b["s_end_m"] - lb["s_end_m"]).max() < 0.01
    assert np.degrees(np.abs(b["angle_rad"] - lb["angle_rad"])).max() < 0.05
    assert np.abs(b["radius_m"] / lb["radius_m"] - 1).max() < 0.01
    assert list(b["direction"]) == list(lb["direction"])
    d = np.degrees(np.abs(np.remainder(b["plane_roll_rad"] - lb["plane_roll_rad"] + np.pi, 2 * np.pi) - np.pi))
    assert d.max() < 0.5
    schema.validate("bends", b)


def test_curvature_profile_is_one_over_r(bends_v1):
    c, lb = bends_v1
    prof = curvature_profile(_solution_from_centreline(c))
    s, k = prof["s_m"], prof["curvature_1pm"]
    # in the middle of each bend longer than the smoothing window: kappa = 1/R
    for i in range(len(lb["bend_id"])):
        s0, s1, r = lb["s_start_m"][i], lb["s_end_m"][i], lb["radius_m"][i]
        if s1 - s0 < 0.5:
            continue
        m = (s > s0 + 0.15) & (s < s1 - 0.15)
        assert np.allclose(k[m], 1.0 / r, rtol=0.01), (i, k[m].min(), 1 / r)
        # signed components: a left bend has kappa_left = +1/R, an up bend kappa_up = +1/R
        if lb["direction"][i] == "left":
            assert np.allclose(prof["kappa_left_1pm"][m], 1.0 / r, rtol=0.01)
        if lb["direction"][i] == "down":
            assert np.allclose(prof["kappa_up_1pm"][m], -1.0 / r, rtol=0.01)
    # on straights away from bends: zero
    inside = np.zeros_like(s, bool)
    for s0, s1 in zip(lb["s_start_m"], lb["s_end_m"]):
        inside |= (s > s0 - 0.2) & (s < s1 + 0.2)
    assert np.abs(k[~inside]).max() < 1e-6
    # the integral of the curvature over each bend is its angle
    for i in range(len(lb["bend_id"])):
        m = (s > lb["s_start_m"][i] - 0.3) & (s < lb["s_end_m"][i] + 0.3)
        assert np.trapezoid(k[m], s[m]) == pytest.approx(lb["angle_rad"][i], rel=0.01)


def test_adjacent_bends_in_different_planes_are_split():
    """sensors' example line: a sag bend runs straight into a horizontal bend, and a horizontal bend
    into a sag bend; the pig rolls and stops. All seven bends come out separately."""
    traj = pytest.importorskip("sensors.trajectory")
    spec = traj.example_spec()
    tr = traj.analytic_truth(spec)
    sol = {k: tr[k] for k in ("time_s", "arclength_m", "lat_rad", "lon_rad", "height_m", "roll_rad", "pitch_rad",
                              "heading_rad")}
    b = detect_bends(sol)
    edges = np.concatenate([[0.0], np.cumsum([sg.length_m for sg in spec.segments])])
    true = [(edges[i], edges[i + 1], sg) for i, sg in enumerate(spec.segments) if sg.kind != "straight"]
    assert len(b["bend_id"]) == len(true) == 7
    s_launch = tr["arclength_m"][0]
    for j, (s0, s1, sg) in enumerate(true):
        ang = abs(sg.dheading_rad) + abs(sg.dpitch_rad)
        assert b["s_start_m"][j] - s_launch == pytest.approx(s0, abs=0.05)
        assert b["s_end_m"][j] - s_launch == pytest.approx(s1, abs=0.05)
        assert math.degrees(b["angle_rad"][j]) == pytest.approx(math.degrees(ang), abs=0.3)
        assert b["direction"][j] == sg.kind


def test_noisy_attitude_no_false_bends(bends_v1):
    """Heading/pitch noise of 0.05 deg per 1 cm sample: no false bends, all real ones kept."""
    c, lb = bends_v1
    s = np.arange(0.0, c["s_m"][-1], 0.01)
    sol0 = _solution_from_centreline(c)
    sol = {"time_s": s, "arclength_m": s}
    for k in ("lat_rad", "lon_rad", "height_m", "pitch_rad", "roll_rad"):
        sol[k] = np.interp(s, c["s_m"], sol0[k])
    sol["heading_rad"] = np.interp(s, c["s_m"], np.unwrap(sol0["heading_rad"]))
    rng = stream(11, "bend-noise")
    sol["heading_rad"] = sol["heading_rad"] + rng.normal(0, math.radians(0.05), len(s))
    sol["pitch_rad"] = sol["pitch_rad"] + rng.normal(0, math.radians(0.05), len(s))
    b = detect_bends(sol)
    assert len(b["bend_id"]) == 15
    assert np.degrees(np.abs(b["angle_rad"] - lb["angle_rad"])).max() < 0.3
    assert np.abs(b["s_start_m"] - lb["s_start_m"]).max() < 0.05


def test_straight_line_has_no_bends(tmp_path):
    s = np.linspace(0, 500, 5001)
    lat0 = math.radians(41.7)
    sol = {"time_s": s, "arclength_m": s, "lat_rad": lat0 + s / 6.36e6, "lon_rad": np.full_like(s, 2.1),
           "height_m": np.zeros_like(s), "heading_rad": np.zeros_like(s), "pitch_rad": np.zeros_like(s),
           "roll_rad": np.zeros_like(s)}
    b = detect_bends(sol)
    assert len(b["bend_id"]) == 0
    p = write_bends(tmp_path, b)   # an empty bends table is valid
    assert len(schema.read_table(p, "bends")["bend_id"]) == 0


def test_bend_extent_when_no_sample_reaches_half_the_plane_mean():
    """A sub-bend whose mean curvature vector (taken before its junction moved) exceeds twice every
    sample left in it: its extent falls back to its own bounds instead of raising IndexError (seen
    on a drawn 2 km line in the generalisation study)."""
    import numpy as np
    from estimator.bends import _bend_extent
    prof = {"s_m": np.arange(10) * 0.05, "curvature_1pm": np.full(10, 0.1)}
    assert _bend_extent(prof, [0, 10], 0, 1.0) == (0.0, 0.45)
    assert np.allclose(_bend_extent(prof, [0, 4, 10], 1, 1.0), (0.175, 0.45))
