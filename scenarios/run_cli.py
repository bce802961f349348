"""``pigtwin run [SCENARIO] [--out DIR] [--seed N]``: twin -> sensors -> estimator -> score -> report.

One simulated run, processed several ways on the same logs (``processings``; ``--single``: only the first):
    scenario        the scenario's own estimator section (for the default yang2012-track-v1: the seed's
                    method, forward UKF)
    pigtwin         pigtwin's processing: EKF + smoother + heading_consider with the noise derived from the
                    IMU datasheet (estimator.datasheet), as the generalisation study runs it
                    (scenarios.study_generalisation.ESTIMATOR)
    pigtwin-survey  the same with the surveyed launcher and receiver: marker fixes at the start and the end
                    (study_generalisation.survey_markers, logs regenerated from the same truth with the same
                    sensor seed: the same IMU/odometer/pendulum samples plus markers.parquet) + marker_adjust
The console ends with a three-line verdict (``verdict_lines``): which processing wins, by how much, and
whether it is consistent (position error / sigma RMS in study_generalisation.CONSISTENCY_RANGE).

Folder layout written (each file atomically):
    DIR/truth.parquet, events.parquet, labels/, logs/, scenario.yaml, twin.json   (pigtwin simulate)
    DIR/estimate/solution_filter.parquet      forward filter, closed loop
    DIR/estimate/solution_smoother.parquet    fixed-interval smoother (when the scenario smooths)
    DIR/estimate/solution_unaided.parquet     "unaided": the same strapdown navigator from the same initial
                                              state (static levelling, launcher heading, gyro biases from the
                                              static segment) with no aiding at all (free inertial)
    DIR/estimate/solution_uncorrected.parquet "uncorrected" (seed Fig. 6 dashed line): odometer dead reckoning,
                                              gyro-only attitude from the same initial state, odometer distance
                                              along body x, no filter (estimator.deadreckoning)
    DIR/estimate/bends.parquet, welds.parquet, slips.parquet, odometer_flags.parquet, estimate.json
    DIR/solution.parquet (+ .geojson/.kml/.csv)  the best solution (smoother if present)
    DIR/score.json, DIR/plots/*.png, DIR/report.html
    DIR/processings/<name>/estimate/*, solution.*, score.json   (the other processings; pigtwin-survey also
                                              has its logs/ with the markers)
    DIR/comparison.json                       each processing's settings and scores, the verdict, the run times
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DEFAULT_SCENARIO = "yang2012-track-v1"


def add_arguments(parser) -> None:
    parser.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                        help=f"scenario id or YAML path (default {DEFAULT_SCENARIO})")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default out/<scenario id>)")
    parser.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    parser.add_argument("--no-plots", action="store_true", help="skip plots and the HTML report")
    parser.add_argument("--reuse-sim", action="store_true",
                        help="reuse DIR's truth and logs if they were made from the same scenario and seed")
    parser.add_argument("--single", action="store_true",
                        help="process the logs only with the scenario's own estimator settings (no comparison)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars (also off when not a terminal)")


def _step(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def _outer_diameter(logs) -> float:
    """The pipe outer diameter as `pigtwin estimate` takes it without --pipe-od-m (estimator.strain)."""
    from estimator.io import meta_value
    from estimator.strain import DEFAULT_OD_M

    return float(meta_value(logs.meta, "pipe_outer_diameter", "m", None) or DEFAULT_OD_M)


def _write_strain(est: Path, prof: dict, chainage0: float, logs) -> None:
    """est/strain.parquet (issue 16): the bending strain along the line, outer diameter as `pigtwin estimate`."""
    from estimator.strain import strain_profile
    from navcore.schema import write_table

    od = _outer_diameter(logs)
    st = strain_profile(dict(prof, s_m=prof["s_m"] + chainage0), od)
    write_table(est / "strain.parquet", "strain", st, metadata={"outer_diameter_m": float(od)})


def spec_joint_length(sc) -> float | None:
    """The scenario's pipeline spec girth-weld spacing (its nominal joint length) [m], or None: what
    ``pigtwin run`` gives the weld tally / slip outputs as the nominal when the estimator settings name
    neither ``joint_length_m`` nor ``pipe_tally_m`` (docs/estimator-io.md)."""
    from twin.pipeline import load_spec

    p = Path(str(getattr(sc, "pipeline", "")))
    root = Path(__file__).resolve().parents[1]
    for c in ([p] if p.suffix in (".yaml", ".yml") else [root / "pipelines" / p.name / "spec.yaml"]):
        try:
            if c.is_file():
                w = load_spec(c).welds
                return float(w.spacing_m) if w is not None else None
        except Exception:           # an unreadable spec: no nominal, the outputs learn it
            return None
    return None


def estimate_run(out: Path, est_cfg: dict, *, log=_step, logs_dir: Path | None = None, progress: bool = False,
                 joint_length_m: float | None = None) -> dict:
    """Run the estimator on ``logs_dir`` (default DIR/logs) and write DIR/estimate/* and DIR/solution.*
    (GeoJSON/KML with the bend points); returns a summary. Bend arclengths are pipeline chainage when the
    log's meta.json gives the launch chainage (as ``pigtwin estimate`` does)."""
    import numpy as np

    from estimator.bends import bends_from_logs
    from estimator.export import write_solution
    from estimator.init import initialize
    from estimator.io import load_logs, meta_value
    from estimator.runner import estimate
    from navcore.schema import write_json_atomic, write_table
    from scenarios.estimator_cfg import config_from_dict
    from scenarios.progress import Steps

    cfg = config_from_dict(est_cfg, where=f"{out}/scenario.yaml: estimator")
    names = ["load logs", "initialise", f"{cfg.filter} filter" + (" + smoother" if cfg.smooth else ""),
             "dead reckoning", "bends", "write"]
    with Steps(names, f"estimate {Path(out).name}", progress) as st:
        st.step(names[0])
        logs = load_logs(Path(logs_dir) if logs_dir is not None else out / "logs")
        st.step(names[1])
        init = initialize(logs)
        st.step(names[2])
        t0 = time.perf_counter()
        sol = estimate(logs, init, cfg)
        wall = time.perf_counter() - t0
        est = out / "estimate"
        write_table(est / "solution_filter.parquet", "solution", sol.filter_table)
        if cfg.smooth:
            write_table(est / "solution_smoother.parquet", "solution", sol.table)
        if sol.unaided is not None:
            write_table(est / "solution_unaided.parquet", "solution", _nav_table(sol.unaided))
        st.step(names[3])
        if logs.odometer is not None:
            from estimator.deadreckoning import dead_reckon

            k0 = int(getattr(init, "start_index", 0))
            dth = np.stack([logs.imu[f"dtheta_{a}_rad"][k0:] for a in "xyz"], -1)
            dr = dead_reckon(logs.imu["time_s"][k0:], dth, logs.odometer["time_s"], logs.odometer["odo_distance_m"],
                             init.state, gyro_bias=init.gyro_bias)
            write_table(est / "solution_uncorrected.parquet", "solution", _nav_table(dr))
        st.step(names[4])
        best = sol.table
        from estimator.export import write_pipeline_outputs

        pipe_cfg = cfg if (cfg.joint_length_m or cfg.pipe_tally_m or not joint_length_m) else cfg.replace(
            joint_length_m=joint_length_m)
        keep = {}
        pipe_info = write_pipeline_outputs(est, logs, pipe_cfg, sol, keep=keep)   # welds.parquet, slips.parquet
        bend_notes = []
        # with the joint-length observation on, the bends' line distance is the same joint-corrected one
        # (family, 20 runs: location RMS 0.570 -> 0.445 m but recall 0.944 -> 0.930; off by default with it)
        bends, prof = bends_from_logs(best, logs, notes=bend_notes, outer_diameter_m=_outer_diameter(logs),
                                      joints=keep.get("joints") if cfg.use_joint_length else None)
        chainage0 = meta_value(logs.meta, "launch_chainage", "m", 0.0) or 0.0
        if chainage0:                      # solution arclength 0 = launch: shift to pipeline chainage
            bends = {**bends, **{c: np.asarray(bends[c], float) + chainage0 for c in ("s_start_m", "s_end_m")}}
        write_table(est / "bends.parquet", "bends", bends)
        _write_strain(est, prof, chainage0, logs)
        odo = sol.innovations.get("odometer") if sol.innovations else None
        flags = np.zeros(0)
        if odo is not None and len(odo["time_s"]):
            rej = np.asarray(odo["rejected"]).reshape(len(odo["time_s"]), -1).any(axis=1)
            flags = np.asarray(odo["time_s"])[rej]
        st.step(names[5])
        _write_flags(est / "odometer_flags.parquet", flags)
        write_solution(out, best, bends=bends)
        (out / "bends.parquet").unlink(missing_ok=True)   # the bends live in estimate/bends.parquet
    n_imu = len(logs.imu["time_s"])
    summary = {"filter": cfg.filter, "smooth": cfg.smooth, "update_rate_hz": cfg.update_rate_hz,
               "observations": {k: getattr(cfg, f"use_{k}") for k in ("odometer", "nhc", "pendulum", "zupt", "markers")},
               "settings": dict(est_cfg), "heading_consider": cfg.heading_consider, "marker_adjust": cfg.marker_adjust,
               "auto_noise": cfg.auto_noise, "launch_chainage_m": float(chainage0),
               "imu_samples": n_imu, "wall_s": wall, "imu_samples_per_s": n_imu / max(wall, 1e-9),
               "init": {"notes": list(getattr(init, "notes", []))}, "notes": list(sol.notes), "bend_notes": bend_notes,
               "welds": pipe_info["welds"], "joints": pipe_info["joints"]}
    from estimator.health import health_report, one_line

    summary["health"] = health_report(sol)
    if summary["health"]["verdict"] != "ok":
        log("warning: " + one_line(summary["health"]))
    write_json_atomic(est / "estimate.json", summary)
    log(f"estimated {n_imu} IMU samples in {wall:.1f} s ({cfg.filter}{' + smoother' if cfg.smooth else ''})")
    return {"solution": sol, "bends": bends, "summary": summary, "logs": logs}


def _nav_table(u: dict) -> dict:
    """Unfiltered navigator output (integrate / dead_reckon) -> navcore 'solution' table (sigmas 0: no filter)."""
    import numpy as np

    from navcore import rotations as rot

    n = len(u["time_s"])
    v = np.asarray(u["vel_n"])
    if "roll_rad" in u:
        r, p, h = u["roll_rad"], u["pitch_rad"], u["heading_rad"]
    else:
        r, p, h = rot.euler_from_dcm(rot.dcm_from_quat(u["q_nb"]))
    step = max(1, n // 200000)  # keep the file modest for multi-hour logs
    sl = slice(None, None, step)
    pos = np.stack([u["lat_rad"], u["lon_rad"], u["height_m"]], 1)
    dt = np.diff(np.asarray(u["time_s"]), prepend=u["time_s"][0])
    d = np.cumsum(np.linalg.norm(v, axis=1) * dt)
    z = np.zeros(n)
    tab = {"time_s": u["time_s"], "arclength_m": d, "lat_rad": pos[:, 0], "lon_rad": pos[:, 1], "height_m": pos[:, 2],
           "vel_e_mps": v[:, 0], "vel_n_mps": v[:, 1], "vel_u_mps": v[:, 2], "roll_rad": r, "pitch_rad": p,
           "heading_rad": h}
    for k in ("sigma_e_m", "sigma_n_m", "sigma_u_m", "sigma_vel_e_mps", "sigma_vel_n_mps", "sigma_vel_u_mps",
              "sigma_roll_rad", "sigma_pitch_rad", "sigma_heading_rad", "gyro_bias_x_radps", "gyro_bias_y_radps",
              "gyro_bias_z_radps", "accel_bias_x_mps2", "accel_bias_y_mps2", "accel_bias_z_mps2"):
        tab[k] = z
    # the unaided navigator has no covariance: its sigmas are 0 and scoring skips consistency for it
    return {k: np.asarray(val)[sl] for k, val in tab.items()}


def _write_flags(path, times):
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from navcore.schema import atomic_path

    with atomic_path(path) as tmp:
        pq.write_table(pa.table({"time_s": np.asarray(times, float)}), tmp)


@dataclass(frozen=True)
class Processing:
    """One way of processing the run: ``estimator`` is a scenario estimator section; ``sensors`` None means
    the run's own logs, else logs regenerated from the same truth with this sensors section and seed."""
    name: str
    label: str
    estimator: dict
    sensors: dict | None = None
    what: str = ""


SEED_METHOD = {"filter": "ukf", "smooth": False}


def processings(sc, truth: dict, status: str) -> list[Processing]:
    """The scenario's own processing, pigtwin's, and pigtwin's with the surveyed launcher and receiver,
    built as the generalisation study builds its runs (study_generalisation.run_estimator / survey_markers)."""
    from scenarios import study_generalisation as study
    from scenarios.simulate_cli import sensor_section

    own = dict(sc.estimator)
    seed_like = {k: v for k, v in own.items()} == SEED_METHOD
    label = "the seed's method" if seed_like else "the scenario's settings"
    what = ("forward UKF with the seed's observations (odometer, NHC, pendulums), noise from the IMU datasheet"
            if seed_like else f"{sc.id}'s estimator section")
    out = [Processing("scenario", label, own, None, what)]
    out.append(Processing("pigtwin", "pigtwin's processing", {**study.run_estimator(False), "use_markers": False},
                          None, "EKF + smoother, heading and z-gyro bias as consider states, noise from the IMU "
                                "datasheet, no survey data"))
    rec = study.receiver_s_m(truth, status)
    sens = {**sensor_section(sc), "markers": study.survey_markers(rec)}
    out.append(Processing("pigtwin-survey", "pigtwin + launcher/receiver", study.run_estimator(True), sens,
                          f"pigtwin's processing + surveyed launcher (s = {study.LAUNCHER_S_M} m)"
                          + (f" and receiver (s = {rec:.1f} m)" if rec else " (the pig did not reach the receiver)")
                          + f", {study.SURVEY_SIGMA_M} m survey sigma, closure adjustment (marker_adjust)"))
    return out


def best_kind(score: dict) -> str | None:
    return next((k for k in ("smoother", "filter") if k in score), None)


def verdict_lines(rows: list[dict]) -> list[str]:
    """Three lines: which processing wins (horizontal error RMS of its best solution), by how much, and
    whether it is consistent. ``rows``: dicts with label, kind, h_rms, h_max, consistency, uncorrected."""
    from scenarios.study_generalisation import CONSISTENCY_RANGE

    rows = [r for r in rows if r.get("h_rms") is not None]
    if not rows:
        return ["Verdict: no processing produced a score.", "", ""]
    rows = sorted(rows, key=lambda r: r["h_rms"])
    w = rows[0]
    l1 = (f"Verdict: {w['label']} wins: horizontal error RMS {w['h_rms']:.2f} m (max {w['h_max']:.2f} m, "
          f"{w['kind']}).")
    def cmp(r):
        q = r["h_rms"] / max(w["h_rms"], 1e-12)
        return (f"within {100 * (q - 1):.0f} % of {r['label']} ({r['h_rms']:.2f} m)" if q < 1.1 else
                f"{q:.1f}x better than {r['label']} ({r['h_rms']:.2f} m)")
    others = [cmp(r) for r in rows[1:]]
    dr = w.get("uncorrected")
    l2 = "By how much: " + ("; ".join(others) if others else "the only processing") + (
        f"; uncorrected dead reckoning {dr:.2f} m." if dr is not None else ".")
    lo, hi = CONSISTENCY_RANGE
    c = w.get("consistency")
    if c is None or not np.isfinite(c):
        l3 = "Consistency: no filter sigma to check."
    else:
        word = ("consistent" if lo <= c <= hi else
                "overconfident (its sigma is smaller than its error)" if c > hi else
                "conservative (its sigma is larger than its error)")
        l3 = (f"Consistency: position error / sigma RMS {c:.2f}: {word} (consistent: {lo:g} to {hi:g}); "
              + ", ".join(f"{r['label']} {r['consistency']:.2f}" for r in rows[1:]
                          if r.get("consistency") is not None and np.isfinite(r["consistency"])) + ".")
    return [l1, l2, l3]


def comparison_row(p: Processing, score: dict) -> dict:
    k = best_kind(score)
    b = score.get(k, {}) if k else {}
    return {"name": p.name, "label": p.label, "what": p.what, "estimator": p.estimator, "kind": k,
            "h_rms": b.get("horizontal_error_rms_m"), "h_max": b.get("horizontal_error_max_m"),
            "consistency": b.get("consistency_position"),
            "uncorrected": score.get("uncorrected", {}).get("horizontal_error_rms_m")}


def run_scenario(sc, out: Path, *, plots=True, reuse_sim=False, log=_step, single=False, progress=None) -> dict:
    """Simulate (or reuse), process the logs every way (``processings``; ``single``: the scenario's own
    only), score, plot and report. Returns the scenario processing's score (DIR/score.json) with the
    comparison under ``"comparison"`` (also DIR/comparison.json)."""
    from navcore.schema import read_json_or_none, read_table, write_json_atomic
    from scenarios.score_cli import score_dir, summary_table
    from scenarios.simulate_cli import simulate_scenario

    out = Path(out)
    progress = sys.stderr.isatty() if progress is None else bool(progress)
    times = {}
    t_all = time.perf_counter()
    prev = read_json_or_none(out / "twin.json")
    t0 = time.perf_counter()
    if reuse_sim and prev and prev.get("scenario") == sc.id and prev.get("seed") == sc.seed \
            and (out / "logs" / "imu.parquet").exists():
        log(f"reusing the simulation in {out}")
    else:
        log(f"simulating {sc.id} (seed {sc.seed})")
        simulate_scenario(sc, out, progress=progress, log=log)
    times["simulate_s"] = time.perf_counter() - t0
    twin = read_json_or_none(out / "twin.json") or {}
    truth = read_table(out / "truth.parquet", "truth")
    procs = processings(sc, truth, twin.get("status", "end"))
    if single:
        procs = procs[:1]
    rows, results, scores = [], {}, {}
    for p in procs:
        folder = out if p.name == "scenario" else out / "processings" / p.name
        log(f"estimating: {p.label} ({p.what})")
        t0 = time.perf_counter()
        logs_dir = None
        if p.sensors is not None:
            import shutil

            from sensors.logs import write_logs

            (folder / "labels").mkdir(parents=True, exist_ok=True)
            if (out / "labels" / "slips.parquet").exists():    # the twin's slips, merged into the odometer labels
                shutil.copyfile(out / "labels" / "slips.parquet", folder / "labels" / "slips.parquet")
            meta = {**(read_json_or_none(out / "logs" / "meta.json") or {}), "processing": p.name}
            meta = {k: meta[k] for k in ("scenario", "seed", "pipeline", "status", "processing") if k in meta}
            from sensors.imu_hf import read_truth_hf
            write_logs(truth, p.sensors, sc.seed, folder, meta, hf=read_truth_hf(out / "truth.parquet"))
            logs_dir = folder / "logs"
        elif folder != out:
            logs_dir = out / "logs"
        res = estimate_run(folder, p.estimator, log=log, logs_dir=logs_dir, progress=progress,
                           joint_length_m=spec_joint_length(sc))
        sc_p = score_dir(folder, base=out if folder != out else None)
        times[f"estimate_{p.name}_s"] = time.perf_counter() - t0
        results[p.name], scores[p.name] = res, sc_p
        rows.append(comparison_row(p, sc_p))
    verdict = verdict_lines(rows) if len(rows) > 1 else []
    score = scores["scenario"]
    comp = {"processings": rows, "verdict": verdict, "times_s": times}
    write_json_atomic(out / "comparison.json", comp)
    if plots:
        log("plotting")
        t0 = time.perf_counter()
        from scenarios.report import write_report

        times["report_s"] = None
        times["total_s_before_report"] = time.perf_counter() - t_all
        write_report(out, results["scenario"], score, sc, comparison={**comp, "scores": scores, "results": results})
        times["report_s"] = time.perf_counter() - t0
    times["total_s"] = time.perf_counter() - t_all
    write_json_atomic(out / "comparison.json", comp)
    print(summary_table(score))
    if len(rows) > 1:
        print()
        print(comparison_table(rows))
    score = dict(score, comparison=comp)
    return score


def comparison_table(rows: list[dict]) -> str:
    w = max(len(r["label"]) for r in rows)
    lines = [f"{'processing (best solution)':<{w + 12}}  {'horiz RMS [m]':>13}  {'horiz max [m]':>13}  "
             f"{'err/sigma':>9}"]
    for r in rows:
        f = (lambda v, n=13: f"{v:>{n}.3g}" if v is not None else f"{'-':>{n}}")
        lines.append(f"{r['label'] + ' (' + str(r['kind']) + ')':<{w + 12}}  {f(r['h_rms'])}  {f(r['h_max'])}  "
                     f"{f(r['consistency'], 9)}")
    return "\n".join(lines)


def run(args) -> int:
    from scenarios.progress import enabled
    from scenarios.spec import resolve_scenario

    sc = resolve_scenario(args.scenario, seed=args.seed)
    out = args.out if args.out is not None else Path("out") / sc.id
    score = run_scenario(sc, out, plots=not args.no_plots, reuse_sim=args.reuse_sim, single=args.single,
                         progress=enabled(args.no_progress))
    print(f"wrote {out}/score.json, {out}/comparison.json" + ("" if args.no_plots else f" and {out}/report.html"))
    verdict = score.get("comparison", {}).get("verdict") or []
    if verdict:
        print()
        print("\n".join(verdict))
    return 0
