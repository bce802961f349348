"""``pigtwin study generalisation --out DIR [--quick] [--workers K]``: does the estimator hold on lines
it was not developed on? (issue 13).

The matrix (fixed, seeded; ``build_matrix``): ``n_cases`` physics *cases*, each a (pipeline shape,
launch latitude, launch heading, pig speed) with its own seed; latitude, heading and speed are
evenly spread over -60..70 deg, 0..360 deg and 0.5..3 m/s (``linspace`` values, independently
permuted by the study seed, so the extremes are always in). Shapes: reference pipelines
(``REFERENCE_SHAPES``: their spec with the case's launch latitude and heading) and draws of the
1-3 km ``FAMILY`` below (the issue's new-user line: 0.3 m ID, straights of 60-300 m, field bends of
4-10 deg at 20-40D, elbows of 30-90 deg at 1.5-5D, girth welds every 11.8 m). Every case is run
with each of the five IMU presets (``PRESETS``), launcher + receiver surveyed and not: 10 scored
runs per case (default 12 cases: 120 runs; ``--quick``: 2 short cases, 20 runs).

What a run is made of (what a user would write, nothing tuned per run):
- the twin truth of its case, simulated ONCE per case (``simulate_case``: ``DIR/truths/<case>/``,
  ``scenarios.simulate_cli.simulate_scenario`` without sensor logs) and reused by the ten runs;
- sensor logs from that truth (``sensors.logs.write_logs``) with the scenario's ``sensors:``
  section ``{imu: PRESET, static_s: 10}`` plus, when surveyed, markers at the launcher (s = 1.5 m)
  and at the receiver (1 m before where the pig stopped), ``SURVEY_SIGMA_M`` survey sigma, as
  yang2012-track-best-v2 / hilly-10km-markers-v2 do. The sensor seed is the case seed, so the
  surveyed and the unsurveyed run of a preset see the same IMU noise;
- the estimator's DEFAULTS plus ``ESTIMATOR`` (pigtwin's processing: EKF + smoother + heading
  consider) and, surveyed, ``ESTIMATOR_SURVEY`` (+ marker_adjust): no noise file, no ``initial:``
  block (the noise comes from the IMU datasheet in the log's meta.json);
- ``scenarios.run_cli.estimate_run`` (filter, smoother, uncorrected dead reckoning) and
  ``scenarios.score_cli.score_dir`` (score.json). Each run folder ``DIR/runs/<run>/`` keeps
  ``scenario.yaml`` (``pigtwin run DIR/runs/<run>/scenario.yaml`` reproduces the run), ``score.json``,
  ``estimate/estimate.json`` (health) and ``result.json``; the logs and solutions are deleted.

Both phases use ``scenarios.execution.run_tasks`` (worker pool, retries, timeouts, progress bar);
a rerun resumes: finished truths and runs (checked by their done.json checksums) are skipped.

Outputs: ``DIR/study.parquet`` and ``DIR/study.csv`` (one row per run: settings, metrics, one
boolean per Must-show criterion), ``DIR/summary.md``, ``DIR/study.png``, ``DIR/study.json``
(the matrix) and ``DIR/timing.json`` (wall, CPU and load average of every session: a resume appends one).

Must-show criteria (issue 13), per run:
- ``ok_filter_h``: filter horizontal RMS <= dead reckoning's; ``ok_smoother_h``: the same for the smoother;
- ``ok_filter_v`` / ``ok_smoother_v``: vertical RMS <= dead reckoning's vertical RMS;
- ``ok_filter_consistency`` / ``ok_smoother_consistency``: position error / sigma RMS in [0.5, 2] (the
  study-wide target is >= 95 % of runs);
- ``ok_all``: all of the above. A run that failed to produce a score fails every criterion.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from navcore.errors import InputError

FORMAT = "pigtwin.study.generalisation/1"
PRESETS = ("yang2012-mems", "icm20602-like", "adis16465-like", "stim300-like", "navigation-grade")
REFERENCE_SHAPES = ("yang2012-track-v1", "bends-v1")
QUICK_SHAPES = ("short-v1", "yang2012-track-v1")
LAT_RANGE_DEG = (-60.0, 70.0)
HEADING_RANGE_DEG = (0.0, 360.0)
SPEED_RANGE_MPS = (0.5, 3.0)
DEFAULT_CASES = 12
DEFAULT_SEED = 13
STATIC_S = 10.0
LAUNCH_ACCEL_MPS2 = 0.5
SURVEY_SIGMA_M = 0.1
LAUNCHER_S_M = 1.5
RECEIVER_BEFORE_END_M = 1.0
FAMILY_LENGTH_M = (1000.0, 3000.0)
CONSISTENCY_RANGE = (0.5, 2.0)
# what the user writes in the scenario's estimator section (nothing else: defaults for the rest)
# pigtwin's processing as the README documents it: EKF + smoother, heading and z-gyro bias as Schmidt
# consider states (heading is not observable from odometer, NHC and pendulums)
ESTIMATOR = {"filter": "ekf", "smooth": True, "heading_consider": True}
ESTIMATOR_SURVEY = {"marker_adjust": True, "heading_consider": True}
FAMILY = {
    "family": "generalisation-lines-v1",
    "description": ("1-3 km lines of 0.3 m ID as a new user writes them (issue 13): straights of 60-300 m, "
                    "field bends of 4-10 deg at 20-40D, elbows of 30-90 deg at 1.5-5D, river crossings and "
                    "grades, girth welds every 11.8 m. Launch latitude and heading are set by the study matrix."),
    "pipeline": {
        "inner_diameter_m": 0.3, "wall_friction": 1.0,
        "launch": {"lat_deg": 0.0, "lon_deg": {"uniform": [-170.0, 170.0]}, "h_m": {"uniform": [0.0, 500.0]},
                   "heading_deg": 0.0},
        "lead_in_m": {"uniform": [30.0, 80.0]}, "lead_out_m": {"uniform": [30.0, 80.0]},
        "features": {
            "count": {"int": [5, 13]},
            "kinds": {"field": 0.45, "horizontal": 0.3, "vertical": 0.15, "grade": 0.1},
            "straight_m": {"uniform": [60.0, 300.0]},
            "field": {"angle_deg": {"uniform": [4.0, 10.0]}, "radius_D": {"uniform": [20.0, 40.0]},
                      "plane_roll_deg": {"uniform": [-180.0, 180.0]}},
            "horizontal": {"angle_deg": {"uniform": [30.0, 90.0]}, "radius_D": {"choice": [1.5, 3.0, 5.0]},
                           "direction": {"choice": ["left", "right"]}},
            "vertical": {"angle_deg": {"uniform": [4.0, 10.0]}, "radius_D": {"uniform": [20.0, 40.0]},
                         "gap_m": {"uniform": [20.0, 80.0]}},
            "grade": {"angle_deg": {"uniform": [1.0, 5.0]}, "radius_D": 40.0, "length_m": {"uniform": [100.0, 300.0]}},
        },
        "welds": {"spacing_m": 11.8, "bead_height_m": 0.002},
    },
    "drive": {"speed_mps": 1.0, "static_s": STATIC_S, "launch_accel_mps2": LAUNCH_ACCEL_MPS2},
    "twin": {"sensor_rate_hz": 200.0},
    "sensors": {},
    "estimator": {},
}
CRITERIA = ("ok_filter_h", "ok_smoother_h", "ok_filter_v", "ok_smoother_v", "ok_filter_consistency",
            "ok_smoother_consistency")
CRITERIA_TEXT = {
    "ok_filter_h": "filter horizontal RMS <= dead reckoning's",
    "ok_smoother_h": "smoother horizontal RMS <= dead reckoning's",
    "ok_filter_v": "filter vertical RMS <= dead reckoning's",
    "ok_smoother_v": "smoother vertical RMS <= dead reckoning's",
    "ok_filter_consistency": "filter position error / sigma RMS in [0.5, 2]",
    "ok_smoother_consistency": "smoother position error / sigma RMS in [0.5, 2]",
    "ok_all": "all of the above",
}
KINDS = ("filter", "smoother", "uncorrected")
METRICS = ("horizontal_error_rms_m", "horizontal_error_max_m", "vertical_error_rms_m", "heading_error_rms_deg",
           "endpoint_error_pct_of_distance", "consistency_position")


# ----------------------------------------------------------------------------- the matrix
@dataclass(frozen=True)
class Case:
    """One physics case: simulated once, then run with every preset, surveyed and not."""
    case_id: str
    shape: str              # a reference pipeline name or "family:<j>" (draw j of FAMILY)
    lat_deg: float
    heading_deg: float
    speed_mps: float
    seed: int


def build_matrix(seed: int = DEFAULT_SEED, n_cases: int = DEFAULT_CASES, *, quick: bool = False) -> list[Case]:
    """The fixed matrix of physics cases. Every third case is a reference shape (cycling through
    REFERENCE_SHAPES), the others are successive family draws; quick: 2 cases on QUICK_SHAPES."""
    from navcore.seeds import stream
    from scenarios.family import run_seed

    if quick:
        n_cases = len(QUICK_SHAPES)
    if not 1 <= n_cases <= 1000:
        raise InputError(f"must be in 1..1000, got {n_cases}", field="--cases")
    rng = stream(int(seed), "study.generalisation.matrix")
    lat = rng.permutation(np.linspace(*LAT_RANGE_DEG, n_cases)) if n_cases > 1 else np.array([52.1])
    hdg = rng.permutation(np.linspace(*HEADING_RANGE_DEG, n_cases, endpoint=False)
                          + float(rng.uniform(0, 360.0 / n_cases)))
    spd = rng.permutation(np.linspace(*SPEED_RANGE_MPS, n_cases)) if n_cases > 1 else np.array([1.5])
    cases, n_ref, n_fam = [], 0, 0
    for k in range(n_cases):
        if quick:
            shape = QUICK_SHAPES[k]
        elif k % 3 == 0:
            shape = REFERENCE_SHAPES[n_ref % len(REFERENCE_SHAPES)]
            n_ref += 1
        else:
            shape = f"family:{n_fam}"
            n_fam += 1
        tag = shape.replace("family:", "line")
        cases.append(Case(f"case{k:02d}-{tag}", shape, round(float(lat[k]), 3), round(float(hdg[k]) % 360.0, 3),
                          round(float(spd[k]), 3), run_seed(int(seed), k)))
    return cases


def run_ids(case: Case, presets=PRESETS, surveys=(False, True)) -> list[tuple[str, str, bool]]:
    return [(f"{case.case_id}-{p}-{'survey' if s else 'nosurvey'}", p, bool(s)) for p in presets for s in surveys]


def _family():
    from scenarios.family import parse_family

    return parse_family(FAMILY, source="scenarios/study_generalisation.py: FAMILY")


def case_spec(case: Case, study_seed: int) -> dict:
    """The pipeline spec mapping of a case (reference spec or family draw, launch lat/heading set)."""
    from navcore.yamlio import read_yaml_file
    from scenarios import family as fm

    if case.shape.startswith("family:"):
        j = int(case.shape.split(":", 1)[1])
        fam = _family()
        for t in range(200):         # the first draw (in a fixed order) whose length is in FAMILY_LENGTH_M
            i = 1000 * j + t
            spec = fm.draw_pipeline(fam, fm.run_seed(study_seed, 100000 + i), f"{fam.name}-{j:03d}")
            if FAMILY_LENGTH_M[0] <= spec_length_m(spec) <= FAMILY_LENGTH_M[1]:
                break
        else:  # pragma: no cover - the family is made to draw 1-3 km
            raise InputError(f"no family draw of {FAMILY_LENGTH_M} m length for shape {j}", field="FAMILY")
    else:
        p = Path(__file__).resolve().parents[1] / "pipelines" / case.shape / "spec.yaml"
        if not p.is_file():
            raise InputError("not a reference pipeline (pipelines/<name>/spec.yaml)", field=case.shape)
        spec = dict(read_yaml_file(p, "pipeline spec"))
    spec["launch"] = {**spec["launch"], "lat_deg": float(case.lat_deg), "heading_deg": float(case.heading_deg)}
    spec["name"] = f"{spec['name']}-{case.case_id}"
    spec["description"] = (f"{str(spec.get('description', '')).strip()} [study generalisation {case.case_id}: "
                           f"launch {case.lat_deg:g} deg latitude, heading {case.heading_deg:g} deg]")
    return spec


def case_scenario(case: Case, sensors: dict | None = None, estimator: dict | None = None,
                  pipeline: str = "pipeline/spec.yaml") -> dict:
    return {"id": f"study-{case.case_id}", "description": f"generalisation study case {case.case_id} ({case.shape})",
            "pipeline": pipeline, "pig": "default",
            "drive": {"profile": [[0.0, float(case.speed_mps)]], "basis": "s", "static_s": STATIC_S,
                      "launch_accel_mps2": LAUNCH_ACCEL_MPS2},
            "twin": {"sensor_rate_hz": 200.0}, "seed": int(case.seed),
            "sensors": dict(sensors or {}), "estimator": dict(estimator or {})}


def spec_length_m(spec: dict) -> float:
    """Centreline length of a spec mapping (bends by radius_m or radius_D)."""
    D = float(spec["inner_diameter_m"])
    tot = 0.0
    for sg in spec["segments"]:
        if sg["type"] == "straight":
            tot += float(sg["length_m"])
        else:
            r = float(sg["radius_m"]) if "radius_m" in sg else float(sg["radius_D"]) * D
            tot += math.radians(float(sg["angle_deg"])) * r
    return tot


def expected_sim_s(case: Case, length_m: float) -> float:
    v = case.speed_mps
    return STATIC_S + length_m / v + v / (2 * LAUNCH_ACCEL_MPS2)


def survey_markers(receiver_s_m: float | None) -> dict:
    """The sensors.markers section of a surveyed launcher (s = LAUNCHER_S_M) and receiver (``receiver_s_m``,
    None: not reached) with SURVEY_SIGMA_M survey sigma; also what ``pigtwin run`` adds for pigtwin's
    processing with the surveyed launcher and receiver."""
    arcs = [LAUNCHER_S_M] + ([round(float(receiver_s_m), 2)] if receiver_s_m else [])
    return {"arclengths_m": arcs, "survey_sigma_h_m": SURVEY_SIGMA_M, "survey_sigma_v_m": SURVEY_SIGMA_M,
            "detection_jitter_s": 0.02}


def receiver_s_m(truth: dict, status: str) -> float | None:
    """Where the receiver marker sits: RECEIVER_BEFORE_END_M before where the pig stopped (None if it did not
    reach the end)."""
    return (float(truth["arclength_m"][-1]) - RECEIVER_BEFORE_END_M) if status == "end" else None


def run_sensors(preset: str, survey: bool, receiver_s_m: float | None) -> dict:
    """The scenario's sensors section of one run (what a user writes)."""
    s = {"imu": preset, "static_s": STATIC_S}
    if survey:
        s["markers"] = survey_markers(receiver_s_m)
    return s


def run_estimator(survey: bool) -> dict:
    return {**ESTIMATOR, **(ESTIMATOR_SURVEY if survey else {})}


# ----------------------------------------------------------------------------- worker tasks
def simulate_case(p: dict) -> dict:
    """Task: the twin truth of one case into ``DIR/truths/<case>`` (no sensor logs)."""
    from navcore.schema import write_text_atomic
    from scenarios import dataset as ds
    from scenarios import family as fm
    from scenarios.simulate_cli import simulate_scenario
    from scenarios.spec import load_scenario

    out = Path(p["out"])
    case = Case(**p["case"])
    final = out / "truths" / case.case_id
    done = ds.verify_run(final)
    if done is not None:
        return {"case_id": case.case_id, "skipped": True, **done.get("twin", {})}
    tmp = ds.tmp_folder(out / "truths", case.case_id)
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    t0, c0 = time.perf_counter(), time.process_time()
    spec = case_spec(case, int(p["seed"]))
    write_text_atomic(tmp / "pipeline" / "spec.yaml", fm.dump_yaml(spec))
    write_text_atomic(tmp / "case.yaml", fm.dump_yaml(case_scenario(case)))
    sc = load_scenario(tmp / "case.yaml")
    summ = simulate_scenario(sc, tmp, progress=False, log=lambda *a, **k: None, sensor_logs=False)
    (tmp / "scenario.yaml").unlink(missing_ok=True)     # the resolved copy names the temp folder's spec path
    twin = {k: summ.get(k) for k in ("status", "sim_time_s", "final_arclength_m", "pipeline_length_m", "steps",
                                     "n_slips", "failure")}
    twin["wall_s"] = time.perf_counter() - t0
    twin["cpu_s"] = time.process_time() - c0
    ds.finalize(tmp, final, {"case_id": case.case_id, "case": asdict(case), "twin": twin, "code_sha256": ds.code_sha256(),
                             "host": os.uname().nodename})
    return {"case_id": case.case_id, "skipped": False, **twin}


def _clip_fractions(logs_dir: Path) -> dict:
    """Fraction of IMU samples at the gyro / accelerometer range (any axis), by the rule the filter
    uses (estimator.datasheet.clipping_mask, with the datasheet of the log's meta.json)."""
    from estimator.datasheet import clipping_mask, datasheet_from_meta
    from navcore.schema import read_table

    ds = datasheet_from_meta(json.loads((logs_dir / "meta.json").read_text()))
    imu = read_table(logs_dir / "imu.parquet", "imu")
    gc, ac = clipping_mask(imu, ds)
    g = np.max(np.abs(np.stack([imu[f"gyro_{a}_radps"] for a in "xyz"], -1)), axis=1)
    return {"gyro_clipped_frac": float(gc.any(axis=1).mean()), "accel_clipped_frac": float(ac.any(axis=1).mean()),
            "gyro_peak_deg_s": float(np.degrees(g.max())), "gyro_range_deg_s": float(ds.gyro["range_deg_s"])}


def run_one(p: dict) -> dict:
    """Task: one scored run (sensors from the case's cached truth -> estimate -> score) into DIR/runs/<run>."""
    from navcore.schema import read_table, write_json_atomic, write_text_atomic
    from scenarios import dataset as ds
    from scenarios import family as fm
    from scenarios.run_cli import estimate_run
    from scenarios.score_cli import score_dir
    import sensors.logs as sl

    out = Path(p["out"])
    rid, case = p["run_id"], Case(**p["case"])
    final = out / "runs" / rid
    done = ds.verify_run(final)
    if done is not None:
        return {"run_id": rid, "skipped": True}
    tfold = out / "truths" / case.case_id
    tdone = json.loads((tfold / ds.DONE).read_text())
    tmp = ds.tmp_folder(out / "runs", rid)
    if tmp.exists():
        shutil.rmtree(tmp)
    (tmp / "labels").mkdir(parents=True)
    tm: dict = {}
    t_all, c_all = time.perf_counter(), time.process_time()
    links = [tmp / "truth.parquet"] + [tmp / "labels" / f.name for f in sorted((tfold / "labels").glob("*.parquet"))]
    for ln in links:
        src = tfold / ln.relative_to(tmp)
        ln.symlink_to(src)
    t0 = time.perf_counter()
    truth = read_table(tfold / "truth.parquet", "truth")
    twin = tdone["twin"]
    receiver = receiver_s_m(truth, twin["status"])
    sensors = run_sensors(p["preset"], bool(p["survey"]), receiver)
    est_cfg = run_estimator(bool(p["survey"]))
    from sensors.imu_hf import read_truth_hf
    sl.write_logs(truth, sensors, case.seed, tmp, {"scenario": f"study-{rid}", "seed": case.seed,
                                                  "pipeline": f"{case.case_id}", "status": twin["status"]},
                  hf=read_truth_hf(tfold / "truth.parquet"))
    del truth
    tm["sensors_s"] = time.perf_counter() - t0
    clip = _clip_fractions(tmp / "logs")
    t0 = time.perf_counter()
    est = estimate_run(tmp, est_cfg, log=lambda *a, **k: None)
    tm["estimate_s"] = time.perf_counter() - t0
    del est
    t0 = time.perf_counter()
    score = score_dir(tmp)
    tm["score_s"] = time.perf_counter() - t0
    # keep the small files: score.json, estimate/estimate.json (+ scenario.yaml, result.json below)
    for ln in links:
        ln.unlink()
    for f in sorted(tmp.rglob("*"), reverse=True):
        rel = f.relative_to(tmp).as_posix()
        if f.is_dir():
            if not any(f.iterdir()):
                f.rmdir()
        elif rel not in ("score.json", "estimate/estimate.json"):
            f.unlink()
    rel_spec = os.path.relpath(tfold / "pipeline" / "spec.yaml", final)
    scd = case_scenario(case, sensors, est_cfg, pipeline=rel_spec)
    scd["id"], scd["description"] = f"study-{rid}", f"generalisation study run {rid} ({case.shape})"
    write_text_atomic(tmp / "scenario.yaml", fm.dump_yaml(scd))
    tm["total_s"] = time.perf_counter() - t_all
    tm["cpu_s"] = time.process_time() - c_all
    res = {"format": FORMAT, "run_id": rid, "case": asdict(case), "preset": p["preset"], "survey": bool(p["survey"]),
           "sensors": sensors, "estimator": est_cfg, "twin": twin, "imu": clip, "timings": tm,
           "health": score.get("health", {}),
           "scores": {k: {m: score[k].get(m) for m in METRICS} for k in KINDS if k in score}}
    write_json_atomic(tmp / "result.json", res)
    ds.finalize(tmp, final, {"run_id": rid, "status": "ok", "timings": tm, "host": os.uname().nodename})
    return {"run_id": rid, "skipped": False, "timings": tm}


# ----------------------------------------------------------------------------- the study (client side)
def _load_or_init(out: Path, meta: dict) -> None:
    from navcore.schema import write_json_atomic

    p = out / "study.json"
    if p.exists():
        try:
            old = json.loads(p.read_text())
        except ValueError:
            raise InputError("unreadable study.json (not a study folder?)", path=p) from None
        keys = ("format", "seed", "cases", "presets", "surveys")
        if any(old.get(k) != meta.get(k) for k in keys):
            raise InputError(f"folder holds another study matrix (seed {old.get('seed')}, "
                             f"{len(old.get('cases') or [])} cases); refusing to mix: use another --out", path=out)
    write_json_atomic(p, meta)


def run_study(out, *, quick: bool = False, seed: int = DEFAULT_SEED, n_cases: int = DEFAULT_CASES,
              cases: list[Case] | None = None, presets=PRESETS, surveys=(False, True), workers: int | None = None,
              timeout_s: float | None = 3600.0, retries: int = 1, progress: bool = False, plots: bool = True,
              log=print) -> dict:
    """Run (or resume) the study into ``out``; returns {'rows', 'summary', 'timing', ...}."""
    from navcore.schema import write_json_atomic
    from scenarios import dataset as ds
    from scenarios.execution import run_tasks

    presets = tuple(presets)
    for pr in presets:
        from sensors.presets import PRESETS as KNOWN

        if pr not in KNOWN:
            raise InputError(f"unknown IMU preset (known: {', '.join(KNOWN)})", field=pr)
    if not presets or not surveys:
        raise InputError("empty matrix (no preset or no survey option)", field="presets")
    if workers is not None and workers < 0:
        raise InputError(f"must be >= 0, got {workers}", field="--workers")
    out = Path(out).resolve()
    if cases is None:
        cases = build_matrix(seed, n_cases, quick=quick)
    surveys = tuple(bool(s) for s in surveys)
    meta = {"format": FORMAT, "seed": int(seed), "quick": bool(quick), "cases": [asdict(c) for c in cases],
            "presets": list(presets), "surveys": list(surveys), "estimator": ESTIMATOR,
            "estimator_survey": ESTIMATOR_SURVEY, "survey_sigma_m": SURVEY_SIGMA_M}
    (out / "truths").mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(exist_ok=True)
    _load_or_init(out, meta)
    ds.clean_stale_tmp(out / "truths")
    ds.clean_stale_tmp(out / "runs")
    lengths = {}
    for c in cases:
        lengths[c.case_id] = spec_length_m(case_spec(c, int(seed)))
    exp = {c.case_id: expected_sim_s(c, lengths[c.case_id]) for c in cases}
    n_runs = len(cases) * len(presets) * len(surveys)
    log(f"study generalisation: {len(cases)} physics cases x {len(presets)} IMU presets x {len(surveys)} survey "
        f"options = {n_runs} runs; {sum(exp.values()):.0f} s of pig motion to simulate ({sum(lengths.values()) / 1000:.1f} km)")
    timing: dict = {"load_average_start": list(os.getloadavg()), "workers": workers}
    t_start = time.perf_counter()

    # phase 1: the truths (longest first, so the pool's tail is short)
    order = sorted(cases, key=lambda c: -exp[c.case_id])
    todo = [(c.case_id, {"out": str(out), "case": asdict(c), "seed": int(seed)}) for c in order
            if ds.verify_run(out / "truths" / c.case_id) is None]
    if len(todo) < len(cases):
        log(f"resuming: {len(cases) - len(todo)} of {len(cases)} truths already simulated (checksums verified)")
    failed: dict = {}

    def on_result(r):
        if not r.ok:
            failed[r.key] = r.error
            log(f"{r.key} FAILED after {r.attempts} attempt(s): {r.error}")

    t0 = time.perf_counter()
    if todo:
        run_tasks("scenarios.study_generalisation:simulate_case", todo, workers=workers, timeout_s=timeout_s,
                  retries=retries, progress=progress, desc="study truths", on_result=on_result,
                  on_retry=lambda k, n, e: log(f"{k}: attempt {n} failed ({e}); retrying"))
    timing["truths_s"] = time.perf_counter() - t0
    timing["truths_computed"] = len(todo)
    ds.clean_stale_tmp(out / "truths", everything=True)

    # phase 2: the scored runs
    items = []
    for c in order:
        if ds.verify_run(out / "truths" / c.case_id) is None:
            continue
        for rid, pr, sv in run_ids(c, presets, surveys):
            if ds.verify_run(out / "runs" / rid) is None:
                items.append((rid, {"out": str(out), "run_id": rid, "case": asdict(c), "preset": pr, "survey": sv}))
    n_done = sum(ds.verify_run(out / "runs" / rid) is not None for c in cases for rid, _, _ in run_ids(c, presets, surveys))
    if n_done:
        log(f"resuming: {n_done} of {n_runs} runs already scored (checksums verified)")
    t0 = time.perf_counter()
    if items:
        run_tasks("scenarios.study_generalisation:run_one", items, workers=workers, timeout_s=timeout_s,
                  retries=retries, progress=progress, desc="study runs", on_result=on_result,
                  on_retry=lambda k, n, e: log(f"{k}: attempt {n} failed ({e}); retrying"))
    timing["runs_s"] = time.perf_counter() - t0
    timing["runs_computed"] = len(items)
    ds.clean_stale_tmp(out / "runs", everything=True)
    timing["wall_s"] = time.perf_counter() - t_start
    timing["load_average_end"] = list(os.getloadavg())
    if failed:
        write_json_atomic(out / "failures.json", failed)
    rows = collect(out, cases, presets, surveys, lengths, failed)
    timing["cpu_truths_s"] = float(sum(json.loads((out / "truths" / c.case_id / ds.DONE).read_text())["twin"]["cpu_s"]
                                       for c in cases if (out / "truths" / c.case_id / ds.DONE).exists()))
    timing["cpu_runs_s"] = float(np.nansum([r.get("cpu_s", np.nan) for r in rows]))
    timing["sim_time_s"] = float(sum(exp.values()))
    sessions = []       # one record per session that worked on the folder (a resume appends one)
    try:
        sessions = list(json.loads((out / "timing.json").read_text()).get("sessions", []))
    except (OSError, ValueError, AttributeError):
        pass
    sessions.append(timing)
    write_json_atomic(out / "timing.json", {"sessions": sessions})
    text = write_summary(out, rows, meta, sessions)
    if plots:
        plot_study(out / "study.png", rows)
    return {"rows": rows, "summary": text, "timing": timing, "failed": failed, "n_runs": n_runs}


def _ratio(a, b):
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        return float("nan")
    return a / b if b > 0 and math.isfinite(a) and math.isfinite(b) else float("nan")


def _le(a, b) -> bool:
    try:
        return bool(math.isfinite(float(a)) and math.isfinite(float(b)) and float(a) <= float(b))
    except (TypeError, ValueError):
        return False


def collect(out: Path, cases, presets, surveys, lengths: dict, failed: dict | None = None) -> list[dict]:
    """One row per run of the matrix (missing / failed runs included, failing every criterion);
    writes DIR/study.parquet and DIR/study.csv."""
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    from navcore.schema import atomic_path
    from scenarios import dataset as ds

    failed = failed or {}
    rows = []
    for c in cases:
        for rid, pr, sv in run_ids(c, presets, surveys):
            row = {"run_id": rid, "case_id": c.case_id, "shape": c.shape, "lat_deg": c.lat_deg,
                   "heading_deg": c.heading_deg, "speed_mps": c.speed_mps, "case_seed": c.seed, "preset": pr,
                   "survey": sv, "pipeline_length_m": lengths.get(c.case_id), "status": "missing", "error": ""}
            folder = out / "runs" / rid
            if ds.verify_run(folder) is not None:
                res = json.loads((folder / "result.json").read_text())
                row["status"] = "ok"
                tw = res["twin"]
                row.update(twin_status=tw.get("status"), sim_time_s=tw.get("sim_time_s"),
                           distance_m=tw.get("final_arclength_m"), health=res.get("health", {}).get("verdict"),
                           health_reasons="; ".join(res.get("health", {}).get("reasons", []) or []),
                           **{k: res["imu"].get(k) for k in ("gyro_clipped_frac", "accel_clipped_frac", "gyro_peak_deg_s")},
                           estimate_s=res["timings"].get("estimate_s"), cpu_s=res["timings"].get("cpu_s"))
                for kind in KINDS:
                    for m in METRICS:
                        if kind == "uncorrected" and m == "consistency_position":
                            continue
                        v = res["scores"].get(kind, {}).get(m)
                        row[f"{kind if kind != 'uncorrected' else 'dr'}_{m}"] = float("nan") if v is None else float(v)
            else:
                err = failed.get(rid) or failed.get(c.case_id)
                if err:
                    row.update(status="failed", error=str(err))
            s = row.get
            row["ratio_filter_dr_h"] = _ratio(s("filter_horizontal_error_rms_m"), s("dr_horizontal_error_rms_m"))
            row["ratio_smoother_dr_h"] = _ratio(s("smoother_horizontal_error_rms_m"), s("dr_horizontal_error_rms_m"))
            row["ratio_smoother_dr_v"] = _ratio(s("smoother_vertical_error_rms_m"), s("dr_vertical_error_rms_m"))
            row["ok_filter_h"] = _le(s("filter_horizontal_error_rms_m"), s("dr_horizontal_error_rms_m"))
            row["ok_smoother_h"] = _le(s("smoother_horizontal_error_rms_m"), s("dr_horizontal_error_rms_m"))
            row["ok_filter_v"] = _le(s("filter_vertical_error_rms_m"), s("dr_vertical_error_rms_m"))
            row["ok_smoother_v"] = _le(s("smoother_vertical_error_rms_m"), s("dr_vertical_error_rms_m"))
            for kind in ("filter", "smoother"):
                cons = s(f"{kind}_consistency_position")
                row[f"ok_{kind}_consistency"] = _le(CONSISTENCY_RANGE[0], cons) and _le(cons, CONSISTENCY_RANGE[1])
            row["ok_all"] = all(row[k] for k in CRITERIA)
            rows.append(row)
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    def arr(k):
        vals = [r.get(k) for r in rows]
        if all(v is None or isinstance(v, bool) for v in vals) and any(isinstance(v, bool) for v in vals):
            return pa.array(vals, pa.bool_())
        if all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in vals):
            return pa.array([float("nan") if v is None else float(v) for v in vals], pa.float64()) \
                if any(isinstance(v, float) for v in vals) or any(v is None for v in vals) else pa.array(vals, pa.int64())
        return pa.array([None if v is None else str(v) for v in vals], pa.string())
    tab = pa.table({k: arr(k) for k in cols})
    with atomic_path(out / "study.parquet") as tmp:
        pq.write_table(tab, tmp)
    with atomic_path(out / "study.csv") as tmp:
        pcsv.write_csv(tab, tmp)
    return rows


def _fmt(x, nd=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return "inf" if math.isinf(x) else f"{x:.{nd}g}"


def write_summary(out: Path, rows: list[dict], meta: dict, sessions: list[dict]) -> str:
    from navcore.schema import write_text_atomic

    ok = [r for r in rows if r["status"] == "ok"]
    lines = [f"# Generalisation study (issue 13): {len(ok)} of {len(rows)} runs scored",
             "",
             f"Seed {meta['seed']}, {len(meta['cases'])} physics cases x {len(meta['presets'])} IMU presets x "
             f"{len(meta['surveys'])} survey options. Estimator: defaults + `{json.dumps(ESTIMATOR)}`, surveyed + "
             f"`{json.dumps(ESTIMATOR_SURVEY)}` (launcher and receiver markers, {SURVEY_SIGMA_M} m survey sigma). "
             "Dead reckoning (DR) = odometer + gyro (`solution_uncorrected`).",
             "",
             "## Smoother (and filter) horizontal RMS / dead-reckoning horizontal RMS",
             "",
             "| IMU preset | survey | runs | smoother median | smoother worst | filter median | filter worst | "
             "all criteria met |",
             "|---|---|---|---|---|---|---|---|"]
    for pr in meta["presets"]:
        for sv in meta["surveys"]:
            g = [r for r in rows if r["preset"] == pr and r["survey"] == sv]
            sm = np.array([r["ratio_smoother_dr_h"] for r in g], float)
            fi = np.array([r["ratio_filter_dr_h"] for r in g], float)
            def med(a):
                a = a[np.isfinite(a)]
                return float(np.median(a)) if a.size else float("nan")
            def worst(a):
                return float("inf") if np.any(~np.isfinite(a)) else (float(np.max(a)) if a.size else float("nan"))
            lines.append(f"| {pr} | {'yes' if sv else 'no'} | {len(g)} | {_fmt(med(sm))} | {_fmt(worst(sm))} | "
                         f"{_fmt(med(fi))} | {_fmt(worst(fi))} | {sum(r['ok_all'] for r in g)} / {len(g)} |")
    lines += ["", "(worst = inf: the group has a run without a finite score, i.e. failed or missing; "
              "its median is over the scored runs.)", "",
              "## Must-show criteria", "", "| criterion | runs meeting it | of |", "|---|---|---|"]
    for k in CRITERIA + ("ok_all",):
        lines.append(f"| {CRITERIA_TEXT[k]} (`{k}`) | {sum(r[k] for r in rows)} | {len(rows)} |")
    lines.append("")
    for kind in ("filter", "smoother"):
        nc = sum(r[f"ok_{kind}_consistency"] for r in rows)
        lines.append(f"Consistency target ({kind}): >= 95 % of runs in [0.5, 2]: {100.0 * nc / max(len(rows), 1):.0f} % "
                     f"({'met' if nc >= 0.95 * len(rows) else 'NOT met'}).  ")
    lines += [""] + _where_it_fails(rows)
    lines += ["## Runs failing each criterion", ""]
    for k in CRITERIA:
        bad = [r for r in rows if not r[k]]
        lines.append(f"### {CRITERIA_TEXT[k]}: {len(bad)} run(s)")
        lines.append("")
        if bad:
            lines.append("| run | shape | lat | heading | speed | preset | survey | DR h/v RMS [m] | filter h/v | "
                         "smoother h/v | filter / smoother err/sigma | gyro clipped | health |")
            lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
            for r in bad:
                g = r.get
                lines.append(f"| {r['run_id']} | {r['shape']} | {r['lat_deg']:g} | {r['heading_deg']:g} | "
                             f"{r['speed_mps']:g} | {r['preset']} | {'yes' if r['survey'] else 'no'} | "
                             f"{_fmt(g('dr_horizontal_error_rms_m'))} / {_fmt(g('dr_vertical_error_rms_m'))} | "
                             f"{_fmt(g('filter_horizontal_error_rms_m'))} / {_fmt(g('filter_vertical_error_rms_m'))} | "
                             f"{_fmt(g('smoother_horizontal_error_rms_m'))} / {_fmt(g('smoother_vertical_error_rms_m'))} | "
                             f"{_fmt(g('filter_consistency_position'))} / {_fmt(g('smoother_consistency_position'))} | "
                             f"{_fmt(100 * g('gyro_clipped_frac', float('nan')) if g('gyro_clipped_frac') is not None else None, 2)} % | "
                             f"{g('health') or r['status']} |")
            lines.append("")
    lines += ["## Cases", "", "| case | shape | length [m] | lat [deg] | heading [deg] | speed [m/s] | twin | seed |",
              "|---|---|---|---|---|---|---|---|"]
    seen = set()
    for r in rows:
        if r["case_id"] in seen:
            continue
        seen.add(r["case_id"])
        lines.append(f"| {r['case_id']} | {r['shape']} | {_fmt(r.get('pipeline_length_m'), 5)} | {r['lat_deg']:g} | "
                     f"{r['heading_deg']:g} | {r['speed_mps']:g} | {r.get('twin_status') or r['status']} | {r['case_seed']} |")
    lines += ["", "## Timing (each session that worked on this folder)", ""]
    for i, tm in enumerate(sessions):
        la0, la1 = tm.get("load_average_start"), tm.get("load_average_end")
        lines.append(f"- session {i + 1}: wall {tm.get('wall_s', 0):.0f} s (truths {tm.get('truths_s', 0):.0f} s for "
                     f"{tm.get('truths_computed')} case(s), runs {tm.get('runs_s', 0):.0f} s for "
                     f"{tm.get('runs_computed')} run(s)), workers {tm.get('workers') or 'all cores'}, load average "
                     f"{', '.join(f'{x:.2f}' for x in la0 or [])} at start, "
                     f"{', '.join(f'{x:.2f}' for x in la1 or [])} at end")
    if sessions:
        tm = sessions[-1]
        lines += ["", f"CPU in the folder's truths {tm.get('cpu_truths_s', 0):.0f} s, runs {tm.get('cpu_runs_s', 0):.0f} s; "
                      f"{tm.get('sim_time_s', 0):.0f} s of pig motion.", ""]
    text = "\n".join(lines)
    write_text_atomic(out / "summary.md", text)
    return text


def _bin(x, edges):
    for a, b in zip(edges[:-1], edges[1:]):
        if a <= x <= b:
            return f"{a:g}-{b:g}"
    return "?"


def _where_it_fails(rows: list[dict]) -> list[str]:
    """Runs meeting every criterion, by preset against speed, |latitude| and shape kind."""
    presets = list(dict.fromkeys(r["preset"] for r in rows))
    groups = (("speed [m/s]", lambda r: _bin(r["speed_mps"], (0.5, 1.0, 2.0, 3.0))),
              ("|latitude| [deg]", lambda r: _bin(abs(r["lat_deg"]), (0.0, 30.0, 50.0, 70.0))),
              ("shape", lambda r: "family line" if r["shape"].startswith("family:") else r["shape"]),
              ("survey", lambda r: "yes" if r["survey"] else "no"))
    out = ["## Where it fails: runs meeting every criterion / runs", ""]
    for name, key in groups:
        vals = sorted(dict.fromkeys(key(r) for r in rows))
        out.append(f"| preset \\ {name} | " + " | ".join(vals) + " |")
        out.append("|---" * (len(vals) + 1) + "|")
        for pr in presets:
            cells = []
            for v in vals:
                g = [r for r in rows if r["preset"] == pr and key(r) == v]
                cells.append(f"{sum(r['ok_all'] for r in g)} / {len(g)}" if g else "-")
            out.append(f"| {pr} | " + " | ".join(cells) + " |")
        out.append("")
    hv = sorted(dict.fromkeys(str(r.get("health") or r["status"]) for r in rows))
    out.append("| preset \\ estimator health | " + " | ".join(hv) + " |")
    out.append("|---" * (len(hv) + 1) + "|")
    for pr in presets:
        out.append(f"| {pr} | " + " | ".join(str(sum(1 for r in rows if r["preset"] == pr
                                                   and str(r.get("health") or r["status"]) == h)) for h in hv) + " |")
    out.append("")
    return out


def plot_study(path: Path, rows: list[dict]) -> None:
    """Each run's filter and smoother RMS against dead reckoning's (horizontal and vertical), log-log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from navcore.schema import atomic_path

    presets = list(dict.fromkeys(r["preset"] for r in rows))
    colour = {p: f"C{i}" for i, p in enumerate(presets)}
    fig, axes = plt.subplots(2, 2, figsize=(12, 10.5))
    for ax, (kind, comp) in zip(axes.ravel(), (("filter", "horizontal"), ("smoother", "horizontal"),
                                                ("filter", "vertical"), ("smoother", "vertical"))):
        xs, ys = [], []
        for r in rows:
            x, y = r.get(f"dr_{comp}_error_rms_m"), r.get(f"{kind}_{comp}_error_rms_m")
            if x is None or y is None or not (math.isfinite(x) and math.isfinite(y)) or x <= 0 or y <= 0:
                continue
            ax.scatter([x], [y], c=colour[r["preset"]], marker="^" if r["survey"] else "o",
                       s=42, alpha=0.8, edgecolors="k" if r["survey"] else "none", linewidths=0.5)
            xs.append(x)
            ys.append(y)
        if xs:
            lo = min(min(xs), min(ys)) / 2
            hi = max(max(xs), max(ys)) * 2
            ax.plot([lo, hi], [lo, hi], "k-", lw=1)
            ax.fill_between([lo, hi], [lo, hi], [hi, hi], color="C3", alpha=0.07)
            ax.set_xlim(lo, hi)
            ax.set_ylim(lo, hi)
            ax.set_xscale("log")
            ax.set_yscale("log")
        n_bad = sum(1 for x, y in zip(xs, ys) if y > x)
        ax.set(xlabel=f"dead reckoning {comp} RMS [m]", ylabel=f"{kind} {comp} RMS [m]",
               title=f"{kind}, {comp}: {n_bad} of {len(xs)} runs above y = x (shaded)")
        ax.grid(alpha=0.3, which="both")
    handles = [Line2D([], [], marker="o", ls="", color=colour[p], label=p) for p in presets]
    handles += [Line2D([], [], marker="o", ls="", color="grey", label="no survey"),
                Line2D([], [], marker="^", ls="", color="grey", markeredgecolor="k", label="launcher + receiver surveyed"),
                Line2D([], [], color="k", label="y = x")]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=9)
    fig.suptitle("Generalisation study: estimator against odometer + gyro dead reckoning (one point per run)")
    fig.tight_layout(rect=(0, 0.06, 1, 0.97))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)


# ----------------------------------------------------------------------------- CLI
def add_arguments(parser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="study folder (resumed when rerun)")
    parser.add_argument("--quick", action="store_true",
                        help=f"{len(QUICK_SHAPES)} short cases ({', '.join(QUICK_SHAPES)}) x 5 presets x survey/not")
    parser.add_argument("--cases", type=int, default=DEFAULT_CASES,
                        help=f"physics cases (x 5 presets x 2 = runs; default {DEFAULT_CASES})")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"matrix seed (default {DEFAULT_SEED})")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: number of cores)")
    parser.add_argument("--timeout", type=float, default=3600.0,
                        help="seconds before a hung task is killed and retried (default 3600)")
    parser.add_argument("--retries", type=int, default=1, help="retries of a failed task (default 1)")
    parser.add_argument("--no-plots", action="store_true", help="skip study.png")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from navcore.schema import check_out_dir
    from scenarios.simulate_cli import check_seed

    if args.workers is not None and args.workers < 0:
        raise InputError(f"must be >= 0, got {args.workers}", field="--workers")
    if args.retries < 0:
        raise InputError(f"must be >= 0, got {args.retries}", field="--retries")
    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        raise InputError(f"must be > 0, got {args.timeout}", field="--timeout")
    if not 1 <= args.cases <= 1000:
        raise InputError(f"must be in 1..1000, got {args.cases}", field="--cases")
    check_seed(args.seed)
    check_out_dir(args.out)
    res = run_study(args.out, quick=args.quick, seed=args.seed, n_cases=args.cases, workers=args.workers,
                    timeout_s=args.timeout, retries=args.retries, plots=not args.no_plots,
                    progress=(not args.no_progress) and sys.stderr.isatty(),
                    log=lambda m: print(m, file=sys.stderr, flush=True))
    rows = res["rows"]
    print(res["summary"].split("## Runs failing")[0].rstrip())
    print(f"wrote {args.out}/study.parquet, study.csv, summary.md" + ("" if args.no_plots else ", study.png"))
    return 0 if all(r["status"] == "ok" for r in rows) else 1
