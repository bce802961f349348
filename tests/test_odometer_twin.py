"""Issue #4 Must-show on the twin's own bends-v1 run (not an analytic truth): the odometer with injected
slip and lift-off never reads more than the true distance in a slip, and the labels cover every sample
where the measured and the true distance part by more than one tick.

True distance = the truth's ``wheel_distance_m``: the path length of the wheel's contact point on the
meshed (faceted, weld-beaded) bore wall (twin/truth.py ``wall_contact``). The twin's sphere wheel on a
flat facet with the pig rolled by phi rolls on r cos(phi): it over-reads by up to 1/cos(pi/32) - 1 =
0.48 % on a 32-gon bore. That mesh artefact is labelled by the twin (kind ``overread``), never clipped.
"""
from __future__ import annotations

import numpy as np
import pytest

from navcore import schema
from sensors.models import OdometerModel
from sensors.odometer import simulate_odometer


@pytest.fixture(scope="module")
def twin_bends():
    from scenarios.spec import resolve_scenario
    from twin.run import open_pipeline, simulate

    sc = resolve_scenario("bends-v1-1mps-v1")
    pipe = open_pipeline(sc.pipeline)
    res, truth, events, slips, diag = simulate(pipe, sc.pig, sc.twin, sc.drive, sc.seed)
    return res, truth, events, slips, (sc, pipe)


def _inside(t, labels, kinds=None):
    m = np.zeros(len(t), bool)
    for a, b, k in zip(labels["t_start_s"], labels["t_end_s"], labels["kind"]):
        if kinds is None or k in kinds:
            m |= (t > a) & (t <= b)
    return m


def must_show(truth, tab, labels, info):
    """Assert the Must-show; returns numbers for the report."""
    t = np.asarray(truth["time_s"])
    true = truth["wheel_distance_m"] - truth["wheel_distance_m"][0]
    meas = tab["odo_distance_m"]
    tick = info["tick_m"]
    deficit = true - meas
    # (1) labels cover every > 1 tick difference: outside the labels true - measured stays within one tick of
    # its value at the end of the previous label
    k = np.flatnonzero(~_inside(t, labels))
    worst = 0.0
    for r in np.split(k, np.flatnonzero(np.diff(k) > 1) + 1):
        if not len(r):
            continue
        ref = deficit[r[0] - 1] if r[0] > 0 else 0.0
        dev = np.abs(deficit[r] - ref)
        worst = max(worst, float(dev.max()))
        assert np.all(dev <= tick * (1 + 1e-9)), (t[r[0]], dev.max() / tick)
    # (2) in a slip or lift-off (injected or the twin's) the measured distance never gains on the true one:
    # at every sample of the interval, measured increment <= true increment + one tick (the count's
    # quantization)
    lim = tick
    for a, b, kind in zip(labels["t_start_s"], labels["t_end_s"], labels["kind"]):
        if kind not in ("slip", "liftoff"):
            continue
        i0 = int(np.searchsorted(t, a, side="right")) - 1
        m = (t > a) & (t <= b)
        gain = (meas[m] - meas[max(i0, 0)]) - (true[m] - true[max(i0, 0)])
        assert np.all(gain <= lim * (1 + 1e-9)), (kind, a, b, gain.max())
    # (3) at every sample measured <= true + the over-read the twin labelled so far (+ one tick)
    e = truth["wheel_rolled_m"] - truth["wheel_distance_m"]
    allow = np.zeros(len(t))
    for a, b, kind in zip(labels["t_start_s"], labels["t_end_s"], labels["kind"]):
        if kind != "overread":
            continue
        i0 = max(int(np.searchsorted(t, a, side="right")) - 1, 0)
        i1 = int(np.searchsorted(t, b, side="right")) - 1
        gain = np.maximum(e[i0: i1 + 1] - e[i0], 0.0)
        allow[i0: i1 + 1] += gain
        allow[i1 + 1:] += gain[-1]
    over = meas - true
    assert np.all(over <= allow + tick * (1 + 1e-9)), (over - allow).max()
    return {"max_meas_minus_true_m": float(over.max()), "worst_unlabelled_dev_m": worst,
            "overread_allowance_m": float(allow[-1]), "labelled_fraction": float(_inside(t, labels).mean())}


def _check_run(truth, events, twin_slips):
    schema.validate("slips", twin_slips)
    m = OdometerModel(slip_rate_per_km=30.0, liftoff_rate_per_km=10.0)
    tab, labels, info = simulate_odometer(truth, m, seed=3, twin_slips=twin_slips)
    assert info["n_injected_slips"] >= 3 and info["n_injected_liftoffs"] >= 1
    out = must_show(truth, tab, labels, info)
    schema.validate("slips", labels)
    schema.validate("odometer", tab)
    # the twin's low-friction zone (255-270 m) is one big twin slip label
    tw = ((labels["source"] == "twin") & (labels["kind"] == "slip") & (labels["slip_distance_m"] > 1.0)
          & (labels["s_end_m"] > 255.0) & (labels["s_start_m"] < 270.0))
    assert tw.sum() == 1
    assert abs(labels["s_start_m"][tw][0] - 255.0) < 0.1 and abs(labels["s_end_m"][tw][0] - 270.0) < 0.1
    # over-read is labelled (the wheel on a rolled pig's facet) and only from the twin's truth
    ov = labels["kind"] == "overread"
    assert ov.any() and set(labels["source"][ov]) == {"twin"}
    assert labels["slip_distance_m"][ov].sum() < -0.1               # they hold a net over-read (~0.6-0.8 m here)
    # every twin label has its start / end events
    ev = {(e["event"], round(e["time_s"], 9)) for e in events}
    for a, b, kind in zip(twin_slips["t_start_s"], twin_slips["t_end_s"], twin_slips["kind"]):
        assert (f"{kind}_start", round(a, 9)) in ev and (f"{kind}_end", round(b, 9)) in ev
    return out


def test_odometer_on_the_twins_bends_v1_with_slip_never_overreads_in_a_slip_and_labels_cover(twin_bends):
    res, truth, events, twin_slips, _ = twin_bends
    assert res.status == "end"
    # default twin table: slip / liftoff only (the odometer model labels the over-read from the truth)
    assert set(twin_slips["kind"]) <= {"slip", "liftoff"}
    _check_run(truth, events, twin_slips)


def test_same_with_the_twins_own_overread_labels(twin_bends):
    from dataclasses import replace

    from twin.truth import make_truth

    res, _, _, _, (sc, pipe) = twin_bends
    truth, events, slips, _ = make_truth(res, pipe.cl, sc.pig, replace(sc.twin, overread_labels=1),
                                         pipe.bore_inscribed_m)
    assert "overread" in set(slips["kind"])
    _check_run(truth, events, slips)


def test_twin_wheel_contact_follows_the_faceted_beaded_wall(twin_bends):
    # on the first straight (normal friction, pig upright) the wheel reads its contact path to < 100 ppm
    # (the old reference at ID/2 on the radial line flagged every weld bead as a lift-off)
    res, truth, events, slips, _ = twin_bends
    s = truth["arclength_m"]
    i, j = np.searchsorted(s, [3.0, 27.0])
    ratio = (truth["wheel_rolled_m"][j] - truth["wheel_rolled_m"][i]) / (
        truth["wheel_distance_m"][j] - truth["wheel_distance_m"][i])
    assert abs(ratio - 1.0) < 1e-4, ratio
    assert truth["wheel_contact"][i:j].mean() > 0.99
