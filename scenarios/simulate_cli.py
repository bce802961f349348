"""``pigtwin simulate SCENARIO --out DIR [--seed N]``: run the physics twin for a scenario.

Writes (all atomically; same scenario + seed -> byte-identical files):
    DIR/truth.parquet        navcore 'truth' table at the sensor rate
    DIR/truth_hf.parquet     navcore 'truth_hf' (only with twin.imu_hf_rate_hz > 0 and the weld / vibration model on)
    DIR/events.parquet       navcore 'events' (bend entry/exit, welds, slip/lift-off, stops, stuck, ...)
    DIR/labels/slips.parquet navcore 'slips' (slip and lift-off intervals, wheel arclength)
    DIR/labels/bends.parquet, welds.parquet, friction_zones.parquet (the pipeline's labels)
    DIR/twin.json            run status (end / stuck / left_bore / max_time), counts, settings
    DIR/scenario.yaml        the fully resolved scenario
and, if the sensors package provides ``sensors.logs.write_logs``, DIR/logs/*.
Exit codes: 0 the run reached the end of the pipe (or --max-time / twin.max_time_s); 3 the files were
written but the run did not complete: the pig got stuck (including "no progress" from t = 0 within
twin.idle_timeout_s) or left the bore (numerical failure) -- reported in one line on stderr and in
twin.json; 2 bad input (found before the physics runs).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def add_arguments(parser) -> None:
    parser.add_argument("scenario", help="library scenario id (pigtwin scenarios) or a scenario YAML path")
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    parser.add_argument("--max-time", type=float, default=None, dest="max_time",
                        help="stop after this many simulated seconds (quick looks)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def simulate_scenario(sc, out: Path, *, progress: bool = False, log=print, sensor_logs: bool = True) -> dict:
    """Run scenario ``sc`` (scenarios.spec.Scenario) and write DIR; returns the twin.json summary."""
    from navcore.schema import write_json_atomic, write_table, write_text_atomic
    from scenarios.spec import scenario_yaml
    from twin.run import open_pipeline, simulate
    from twin.truth import events_table

    pipe = open_pipeline(sc.pipeline)
    bar = None
    cb = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(pipe.cl.length_m), unit="m", desc=f"simulate {sc.id}", file=sys.stderr)

        def cb(s, t):
            bar.n = min(round(s), bar.total)
            bar.set_postfix_str(f"t={t:.0f}s", refresh=False)
            bar.refresh()
    try:
        res, truth, events, slips, diag = simulate(pipe, sc.pig, sc.twin, sc.drive, sc.seed, progress=cb)
    finally:
        if bar is not None:
            bar.close()
    out = Path(out)
    meta = {"scenario": sc.id, "seed": sc.seed, "pipeline": pipe.name, "pig": sc.pig.name, "status": res.status,
            "physics_dt_s": sc.twin.physics_dt_s, "sensor_rate_hz": sc.twin.sensor_rate_hz,
            "imu_point": "pig axis centre + pig.imu_offset_m (body axes)"}
    write_table(out / "truth.parquet", "truth", truth, metadata=meta)
    write_table(out / "events.parquet", "events", events_table(events), metadata=meta)
    write_table(out / "labels" / "slips.parquet", "slips", slips, metadata=meta)
    write_table(out / "labels" / "bends.parquet", "bends", pipe.cl.bends, metadata={"pipeline": pipe.name})
    write_table(out / "labels" / "welds.parquet", "welds", pipe.cl.welds, metadata={"pipeline": pipe.name})
    write_table(out / "labels" / "friction_zones.parquet", "friction_zones", pipe.cl.friction_zones,
                metadata={"pipeline": pipe.name})
    wc = diag.get("weld_crossings") or empty_weld_crossings()
    write_table(out / "labels" / "weld_crossings.parquet", "weld_crossings", wc, metadata=meta)
    hf = diag.get("truth_hf")
    if hf is not None:
        write_table(out / "truth_hf.parquet", "truth_hf", hf, metadata={**meta, "rate_hz": sc.twin.imu_hf_rate_hz})
    stuck = [e for e in events if e["event"] in ("stuck", "left_bore")]
    summary = {**meta, "steps": res.steps, "sim_time_s": float(truth["time_s"][-1]),
               "final_arclength_m": float(truth["arclength_m"][-1]), "pipeline_length_m": float(pipe.cl.length_m),
               "n_events": len(events), "n_slips": int(len(slips["slip_id"])),
               "n_weld_crossings": int(len(wc["time_s"])),
               "weld_response": int(sc.twin.weld_response), "vibration": int(sc.twin.vibration),
               "failure": stuck[0] if stuck else None}
    write_json_atomic(out / "twin.json", summary)
    write_text_atomic(out / "scenario.yaml", scenario_yaml(sc))
    logs = _write_logs(truth, sc, out, meta, hf) if sensor_logs else False
    sps = res.steps * sc.twin.physics_dt_s / max(res.wall_s, 1e-9)
    msg = {"end": "reached the end", "max_time": "stopped at --max-time / twin.max_time_s",
           "stuck": "STUCK", "left_bore": "LEFT THE BORE (numerical failure)"}[res.status]
    log(f"{sc.id}: {msg} at s={summary['final_arclength_m']:.1f} m of {pipe.cl.length_m:.1f} m, "
        f"t={summary['sim_time_s']:.1f} s ({res.steps} steps, real-time factor {sps:.1f}); wrote {out}"
        + ("" if logs else " (no sensors.logs.write_logs: truth only)"))
    if stuck:
        e = stuck[0]
        log(f"  {e['event']} at t={e['time_s']:.1f} s, s={e['arclength_m']:.1f} m: {e['detail']}")
    return summary


def empty_weld_crossings() -> dict:
    z = np.zeros(0)
    return {"time_s": z, "weld_id": np.zeros(0, np.int64), "cup": np.array([], dtype=object), "arclength_m": z,
            "imu_arclength_m": z, "speed_mps": z, "bead_height_m": z, "peak_f_mps2": z, "peak_f_raw_mps2": z}


def _write_logs(truth, sc, out, meta, hf=None) -> bool:
    try:
        import sensors.logs as sl
    except ImportError:
        return False
    fn = getattr(sl, "write_logs", None)
    if fn is None:
        return False
    fn(truth, sensor_section(sc), sc.seed, Path(out), dict(meta), hf=hf)
    return True


def sensor_section(sc) -> dict:
    """The sensors section the logs are made from: the scenario's, with its static segment."""
    cfg = dict(sc.sensors)
    cfg.setdefault("static_s", float(sc.drive.static_s))   # the scenario knows its static segment
    return cfg


EXIT_INCOMPLETE = 3      # files written, but the pig got stuck or left the bore


def check_seed(seed, field="--seed") -> None:
    from navcore.errors import InputError

    if seed is not None and not 0 <= seed < 2 ** 63:
        raise InputError(f"must be an integer in [0, 2**63), got {seed}", field=field)


def check_max_time(v, field="--max-time") -> None:
    import math

    from navcore.errors import InputError
    from scenarios.spec import MAX_SIM_TIME_S

    if v is not None and not (math.isfinite(v) and 0 < v <= MAX_SIM_TIME_S):
        raise InputError(f"must be > 0 and <= {MAX_SIM_TIME_S:g} s, got {v}", field=field)


def preflight(sc) -> None:
    """Everything of scenario ``sc`` that can be checked without the physics: the pipeline, the
    sensors and estimator sections (errors name the scenario file)."""
    from navcore.errors import InputError, with_path
    from scenarios.estimator_cfg import config_from_dict
    from sensors.logs import check_config

    try:
        check_config(sc.sensors, float(sc.twin.sensor_rate_hz))
    except InputError as e:
        raise with_path(e, sc.source) from None
    config_from_dict(sc.estimator, where=f"{sc.source}: estimator")


def run(args) -> int:
    from dataclasses import replace

    from navcore.schema import check_out_dir
    from scenarios.spec import resolve_scenario

    check_seed(args.seed)
    check_max_time(args.max_time)
    check_out_dir(args.out)
    sc = resolve_scenario(args.scenario, seed=args.seed)
    if args.max_time is not None:
        sc = replace(sc, twin=replace(sc.twin, max_time_s=float(args.max_time)))
    preflight(sc)
    from twin.run import open_pipeline

    open_pipeline(sc.pipeline)          # unknown / unbuildable pipeline: before any file is written
    summary = simulate_scenario(sc, args.out, progress=(not args.no_progress) and sys.stderr.isatty())
    if summary["status"] in ("stuck", "left_bore"):
        f = summary.get("failure") or {}
        print(f"pigtwin: simulate: run did not complete: {summary['status']} at t={f.get('time_s', float('nan')):.1f} s, "
              f"s={f.get('arclength_m', float('nan')):.1f} m: {f.get('detail', '')} (files written to {args.out}; "
              f"exit {EXIT_INCOMPLETE})", file=sys.stderr)
        return EXIT_INCOMPLETE
    return 0
