"""Monte-Carlo accuracy studies: ``run_montecarlo(scenario, runs, out, vary=...)``.

``vary``:
- ``noise``: one physics truth (``DIR/base``, simulated once with the scenario's seed) and N
  re-draws of the sensor errors only (``sensors.logs.write_logs`` with the run seed
  ``family.run_seed(S, i)``): cheap, isolates the sensor-error effect.
- ``pipeline``: each run re-simulates the physics with the run seed (the twin's pressure noise,
  initial roll, ...; for a *family* each run draws a new pipeline, drive and pig) and keeps the
  sensor-error draw of the study seed fixed.
- ``all``: both change per run.

Every run is estimated (``estimator.runner.estimate`` with the scenario's estimator section) and
scored in memory against its truth (``scenarios.score``); per run the folder ``DIR/runs/<id>/``
holds ``result.json`` (scores, timings) and ``curves.parquet`` (errors and the filter's sigmas on a
common grid of true distance), plus ``done.json`` (checksums; the folder appears atomically). The
large per-run Parquet logs are deleted after scoring unless ``keep_logs``; noise runs do not write
them at all (``in_memory``, default): the sensor tables go straight to the estimator (bitwise the
same result as the Parquet round trip; tests/test_montecarlo.py checks it).

Study outputs (``DIR``): ``scores.parquet`` (one row per run), ``error_vs_distance.parquet`` (the
statistics per distance), ``statistics.json``, ``summary.md`` (the summary table),
``plots/error_envelope.png``, ``plots/endpoint_error.png``, ``study.json``.

Statistics (per solution kind: ``filter``, and ``smoother`` when the scenario smooths):
- horizontal error vs true distance d over runs: mean, RMS, 50th and 95th percentile;
- the filter's predicted horizontal sigma at d (RMS over runs of sqrt(sigma_e^2 + sigma_n^2)) and
  the consistency of that sigma against the spread: ``spread_over_sigma`` = RMS horizontal error /
  RMS predicted sigma (1 for a consistent filter) and ``nees_h`` = sqrt(mean over runs of
  (e_E^2/sigma_E^2 + e_N^2/sigma_N^2)/2) (1 for a consistent filter);
- end point: CEP50 (median radial end-point error: half the runs end inside this circle around the
  truth), CEP95, RMS, mean end-point vector (bias), and the distribution (plot);
- per-run scalar scores (horizontal RMS / max / p95, 12 m deviation, attitude, consistency)
  summarised by mean, RMS, p50, p95.
"""
from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import numpy as np

from navcore.errors import InputError

FORMAT = "pigtwin.montecarlo/1"
VARY = ("noise", "pipeline", "all")
GRID_POINTS = 201
SCORE_KEYS = ("horizontal_error_rms_m", "horizontal_error_max_m", "horizontal_error_p95_m", "vertical_error_rms_m",
              "endpoint_error_m", "endpoint_error_pct_of_distance", "deviation_per_12m_max_m",
              "deviation_per_12m_rms_m", "attitude_error_rms_deg", "heading_error_rms_deg", "velocity_error_rms_mps",
              "consistency_position", "horizontal_within_3sigma_fraction", "distance_travelled_m")

_TRUTH_CACHE: dict = {}


def _truth(path: Path):
    from navcore.schema import read_table

    key = (str(path), path.stat().st_mtime_ns)
    if key not in _TRUTH_CACHE:
        _TRUTH_CACHE.clear()
        _TRUTH_CACHE[key] = read_table(path, "truth")
    return _TRUTH_CACHE[key]


def _with_static(sc):
    """The sensors need the static segment; it is known from the drive (workaround: the truth's
    own static detection finds ~1 sample on twin truths, so write_logs refuses the raw-ADC path)."""
    from dataclasses import replace

    if "static_s" in sc.sensors or not sc.drive.static_s:
        return sc
    return replace(sc, sensors={**sc.sensors, "static_s": float(sc.drive.static_s)})


# ----------------------------------------------------------------------------- evaluation of one run
def evaluate(folder: Path, truth: dict, est_cfg: dict, grid: np.ndarray, logs=None) -> tuple[dict, dict, dict]:
    """Estimate DIR/logs (or the in-memory ``logs``) and score against ``truth``:
    (scores by kind, curves arrays, timings)."""
    from estimator.init import initialize
    from estimator.io import load_logs
    from estimator.runner import estimate
    from scenarios import score as scm
    from scenarios.estimator_cfg import config_from_dict

    tm = {}
    t0 = time.perf_counter()
    cfg = config_from_dict(est_cfg, where=f"{folder}/scenario.yaml: estimator")
    if logs is None:
        logs = load_logs(Path(folder) / "logs")
    tm["load_logs_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = estimate(logs, initialize(logs), cfg)
    tm["estimate_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    kinds = {"filter": sol.filter_table}
    if cfg.smooth:
        kinds["smoother"] = sol.table
    scores, curves = {}, {}
    for kind, tab in kinds.items():
        scores[kind] = {k: v for k, v in scm.score_solution(truth, tab).items() if k in SCORE_KEYS}
        ev = scm.error_vs_distance(truth, tab)
        d = np.asarray(ev["distance_m"], float)
        du, iu = np.unique(d, return_index=True)       # the last sample of a stationary span
        err = ev["est_enu"] - ev["true_enu"]
        for name, y in (("e", err[:, 0]), ("n", err[:, 1]), ("u", err[:, 2])):
            curves[f"{kind}_{name}"] = np.interp(grid, du, y[iu])
        ts, tt = np.asarray(tab["time_s"], float), np.asarray(truth["time_s"], float)
        m = (ts >= tt[0]) & (ts <= tt[-1])            # the samples scm.align keeps
        for ax in ("e", "n"):
            sg = np.asarray(tab[f"sigma_{ax}_m"], float)[m]
            curves[f"{kind}_sigma_{ax}"] = np.interp(grid, du, sg[iu])
        # end point: the last solution sample (not the grid end, which is clipped to the run)
        scores[kind]["endpoint_e_m"] = float(err[-1, 0])
        scores[kind]["endpoint_n_m"] = float(err[-1, 1])
        scores[kind]["endpoint_sigma_h_m"] = float(np.hypot(tab["sigma_e_m"][m][-1], tab["sigma_n_m"][m][-1]))
    tm["score_s"] = time.perf_counter() - t0
    return scores, curves, tm


def _logs_in_memory(sl, truth, cfg, seed, meta, base: Path, folder: Path):
    """The sensor logs of one noise run as the estimator's ``Logs`` without the Parquet round trip:
    ``sensors.logs.simulate_logs`` (what write_logs writes) -> the tables ``estimator.io.load_logs``
    would read back (float64 Parquet round trips exactly; meta.json through JSON as on disk).
    Uses estimator.io's IMU cleaning (``_clean_imu``: there is no public in-memory loader yet)."""
    from estimator import io as eio
    from navcore import schema

    twin_slips = None
    if (base / "labels" / "slips.parquet").exists():
        twin_slips = schema.read_table(base / "labels" / "slips.parquet", "slips")
    from sensors.imu_hf import read_truth_hf
    tables, m = sl.simulate_logs(truth, cfg, seed, twin_slips=twin_slips, hf=read_truth_hf(base / "truth.parquet"))
    m = {**{k: v for k, v in (meta or {}).items() if k not in m}, **m}
    m = json.loads(json.dumps(m, default=schema._json_default))
    for name in ("imu", "odometer", "pendulum", "markers"):
        if name in tables:
            schema.validate(name, tables[name], path=f"{folder}/logs/{name}.parquet (in memory)")
    warnings: list = []
    imu = eio._clean_imu({k: np.asarray(v) for k, v in tables["imu"].items()}, folder / "logs" / "imu.parquet",
                         eio.DEFAULT_MAX_GAP_S, warnings)
    return eio.Logs(imu, tables.get("odometer"), tables.get("pendulum"), tables.get("markers"), m,
                    folder / "logs", "schema", tuple(warnings))


def _grid(length_m: float) -> np.ndarray:
    return np.linspace(0.0, float(length_m), GRID_POINTS)


# ----------------------------------------------------------------------------- one run (worker side)
def mc_one(p: dict) -> dict:
    """Task: one Monte-Carlo run into ``p['out']/runs/<id>``; returns a small summary."""
    from navcore.schema import read_json_or_none, write_json_atomic
    from scenarios import dataset as ds
    from scenarios import family as fm
    from scenarios.spec import load_scenario, scenario_to_dict

    out = Path(p["out"])
    runs = out / "runs"
    i = int(p["index"])
    rid = fm.run_id(i)
    final = runs / rid
    done = ds.verify_run(final)
    if done is not None:
        return {"run_id": rid, "skipped": True, **done.get("summary", {})}
    t_all = time.perf_counter()
    c_all = time.process_time()
    tmp = ds.tmp_folder(runs, rid)
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    mode, S = p["vary"], int(p["seed"])
    rseed = fm.run_seed(S, i)
    tm: dict = {}
    grid = np.asarray(p["grid"], float) if p.get("grid") else None
    logs_mem = None
    if mode == "noise":
        import sensors.logs as sl

        base = out / "base"
        sc = load_scenario(base / "scenario.yaml")
        t0 = time.perf_counter()
        truth = _truth(base / "truth.parquet")
        tm["read_truth_s"] = time.perf_counter() - t0
        twin = read_json_or_none(base / "twin.json") or {}
        meta = {k: twin.get(k) for k in ("scenario", "pipeline", "pig", "status", "physics_dt_s", "sensor_rate_hz",
                                         "imu_point")}
        meta["seed"] = rseed
        t0 = time.perf_counter()
        if p.get("keep_logs") or not p.get("in_memory", True):
            from sensors.imu_hf import read_truth_hf
            sl.write_logs(truth, sc.sensors, rseed, tmp, meta, hf=read_truth_hf(base / "truth.parquet"))
        else:
            logs_mem = _logs_in_memory(sl, truth, sc.sensors, rseed, meta, base, tmp)
        tm["sensors_s"] = time.perf_counter() - t0
        sens_seed, twin_seed = rseed, int(sc.seed)
    else:
        from dataclasses import replace

        from scenarios.simulate_cli import simulate_scenario

        if p.get("family"):
            fam = fm.load_family(p["family"])
            sc_d, spec = fm.draw_run(fam, S, i)
            sc = load_scenario(fm.write_run_files(tmp, sc_d, spec))
        else:
            sc = replace(load_scenario(p["scenario"]), seed=rseed)
        sc = _with_static(sc)
        t0 = time.perf_counter()
        summ = simulate_scenario(sc, tmp, progress=False, log=lambda *a, **k: None)
        tm["simulate_s"] = time.perf_counter() - t0
        truth = _truth(tmp / "truth.parquet")
        sens_seed, twin_seed = rseed, rseed
        if mode == "pipeline":    # same sensor-error draw in every run: the study seed's
            import sensors.logs as sl

            t0 = time.perf_counter()
            shutil.rmtree(tmp / "logs", ignore_errors=True)
            sl.write_logs(truth, sc.sensors, S, tmp, {"scenario": sc.id, "seed": S, "status": summ["status"]})
            tm["sensors_s"] = time.perf_counter() - t0
            sens_seed = S
        if grid is None:
            grid = _grid(float(truth["arclength_m"][-1] - truth["arclength_m"][0]))
        d = scenario_to_dict(sc)
        if p.get("family"):
            d["pipeline"] = "pipeline/spec.yaml"
        from navcore.schema import write_text_atomic

        write_text_atomic(tmp / "scenario.yaml", fm.dump_yaml(d))
    if grid is None:
        grid = _grid(float(truth["arclength_m"][-1] - truth["arclength_m"][0]))
    scores, curves, tm2 = evaluate(tmp, truth, sc.estimator, grid, logs=logs_mem)
    tm.update(tm2)
    t0 = time.perf_counter()
    if not p.get("keep_logs"):
        for sub in ("logs", "labels"):
            shutil.rmtree(tmp / sub, ignore_errors=True)
        for f in ("truth.parquet", "truth_hf.parquet", "events.parquet"):
            (tmp / f).unlink(missing_ok=True)
    from navcore.schema import atomic_path

    import pyarrow as pa
    import pyarrow.parquet as pq

    with atomic_path(tmp / "curves.parquet") as tpath:   # Parquet, not npz: zip entries carry wall-clock dates
        pq.write_table(pa.table({"distance_m": grid, **{k: np.asarray(v, float) for k, v in curves.items()}}), tpath)
    res = {"format": FORMAT, "run_id": rid, "index": i, "vary": mode, "seed": rseed, "sensor_seed": sens_seed,
           "twin_seed": twin_seed, "scores": scores}
    write_json_atomic(tmp / "result.json", res)
    tm["write_s"] = time.perf_counter() - t0
    tm["total_s"] = time.perf_counter() - t_all
    tm["cpu_s"] = time.process_time() - c_all      # CPU time of this run (load-independent cost)
    best = "smoother" if "smoother" in scores else "filter"
    summary = {"run_id": rid, "horizontal_error_rms_m": scores[best]["horizontal_error_rms_m"],
               "endpoint_error_m": scores[best]["endpoint_error_m"], "kind": best}
    ds.finalize(tmp, final, {"run_id": rid, "index": i, "summary": summary, "timings": tm, "status": "ok",
                             "host": os.uname().nodename})
    return {**summary, "timings": tm, "skipped": False}


# ----------------------------------------------------------------------------- the study (client side)
def summary_heading(ident: dict, vary: str, seed: int, runs: int) -> str:
    """summary.md's heading in words (not a Python dict): what was varied, over what, how many runs."""
    what = f"scenario {ident['scenario']}" if "scenario" in ident else f"family {ident.get('family')}"
    return f"Monte-Carlo study of {what}: {runs} runs, vary {vary}, seed {seed}"


def _prepare_base(out: Path, sc, log, progress: bool = False) -> dict:
    """DIR/base: the one physics truth of a noise study (simulated once; reused when it verifies)."""
    from scenarios import dataset as ds
    from scenarios.simulate_cli import simulate_scenario

    base = out / "base"
    done = ds.verify_run(base)
    if done is not None:
        return done
    tmp = ds.tmp_folder(out, "base")
    if tmp.exists():
        shutil.rmtree(tmp)
    log(f"simulating the physics truth of {sc.id} (seed {sc.seed}) once")

    def log_final(msg):                 # name the folder the files end up in, not the temporary one
        log(str(msg).replace(str(tmp), str(base)))
    summ = simulate_scenario(sc, tmp, progress=progress, log=log_final)
    return ds.finalize(tmp, base, {"run_id": "base", "status": summ["status"], "twin": summ})


def _is_family_file(s: str) -> bool:
    p = Path(s)
    if p.suffix not in (".yaml", ".yml") or not p.is_file():
        return False
    from navcore.errors import InputError
    from navcore.yamlio import read_yaml_file

    try:
        d = read_yaml_file(p)
    except InputError:
        return False
    return isinstance(d, dict) and "family" in d and "id" not in d


def run_montecarlo(scenario, runs: int, out, *, vary: str = "noise", seed: int | None = None,
                   workers: int | None = None, scheduler=None, timeout_s: float | None = None, retries: int = 1,
                   progress: bool = False, keep_logs: bool = False, plots: bool = True, in_memory: bool = True,
                   log=print) -> dict:
    from navcore.schema import write_json_atomic, write_text_atomic
    from scenarios import dataset as ds
    from scenarios import family as fm
    from scenarios.execution import run_tasks
    from scenarios.spec import resolve_scenario

    if vary not in VARY:
        raise InputError(f"expected one of {', '.join(VARY)}, got {vary!r}", field="--vary")
    if runs < 1:
        raise InputError(f"must be >= 1, got {runs}", field="--runs")
    out = Path(out).resolve()          # task payloads carry absolute paths (Dask workers have another cwd)
    fam = None
    s = str(scenario)
    if s in fm.family_ids() or _is_family_file(s):
        if vary == "noise":
            raise InputError("a family draws a new pipeline per run: use --vary pipeline or all (or give a scenario)",
                             field="--vary")
        fam = fm.load_family(s)
        sc = None
        S = 0 if seed is None else int(seed)
        ident = {"family": fam.name, "family_sha256": fam.sha256}
    else:
        sc = _with_static(resolve_scenario(s))
        S = int(sc.seed if seed is None else seed)
        from scenarios.spec import scenario_yaml

        ident = {"scenario": sc.id, "scenario_sha256": __import__("hashlib").sha256(scenario_yaml(sc).encode()).hexdigest()}
    study = {"format": FORMAT, "vary": vary, "seed": S, "runs": int(runs), **ident}
    (out / "runs").mkdir(parents=True, exist_ok=True)
    sp = out / "study.json"
    if sp.exists():
        old = json.loads(sp.read_text())
        if any(old.get(k) != study[k] for k in ("vary", "seed", *ident)):
            raise InputError(f"folder holds another study ({old.get('scenario') or old.get('family')}, vary "
                             f"{old.get('vary')}, seed {old.get('seed')}): use another --out", path=out)
        study["runs"] = max(int(runs), int(old.get("runs", 0)))
    write_json_atomic(sp, study)
    cleaned = ds.clean_stale_tmp(out / "runs") + ds.clean_stale_tmp(out)
    if cleaned:
        log(f"removed {cleaned} unfinished temp folder(s) from an interrupted run")
    t0 = time.perf_counter()
    grid = None
    scen_path = None
    if vary == "noise":
        bd = _prepare_base(out, sc, log, progress=progress)
        if bd["status"] != "end":
            log(f"warning: the base run ended with status {bd['status']}")
        from navcore.schema import read_table

        tr = read_table(out / "base" / "truth.parquet", "truth")
        grid = _grid(float(tr["arclength_m"][-1] - tr["arclength_m"][0])).tolist()
    elif sc is not None:
        scen_path = out / "scenario.yaml"
        from scenarios.spec import scenario_yaml

        write_text_atomic(scen_path, scenario_yaml(sc))
    t_base = time.perf_counter() - t0
    todo, skipped = [], 0
    for i in range(runs):
        rid = fm.run_id(i)
        if ds.verify_run(out / "runs" / rid) is not None:
            skipped += 1
            continue
        todo.append((rid, {"out": str(out), "vary": vary, "seed": S, "index": i, "grid": grid,
                           "scenario": None if scen_path is None else str(scen_path),
                           "family": None if fam is None else str(Path(fam.source).resolve()), "keep_logs": keep_logs,
                           "in_memory": in_memory}))
    if skipped:
        log(f"resuming: {skipped} of {runs} runs already complete (checksums verified)")
    failures = {}

    def on_result(r):
        if not r.ok:
            failures[r.key] = {"error": r.error, "attempts": r.attempts}
            log(f"{r.key} FAILED after {r.attempts} attempt(s): {r.error}")
        elif r.attempts > 1:
            log(f"{r.key} succeeded on attempt {r.attempts} after: {r.errors[-1]}")

    t1 = time.perf_counter()
    results = run_tasks("scenarios.montecarlo:mc_one", todo, workers=workers, scheduler=scheduler,
                        timeout_s=timeout_s, retries=retries, progress=progress,
                        desc=f"montecarlo {vary}", on_result=on_result,
                        on_retry=lambda k, n, e: log(f"{k}: attempt {n} failed ({e}); retrying"))
    t_runs = time.perf_counter() - t1
    ds.clean_stale_tmp(out / "runs", everything=True)   # temp folders of workers killed mid-run (their runs were retried)
    if failures:
        write_json_atomic(out / "failures.json", failures)
    stats = collect(out, study["runs"], plots=plots)
    stats["wall"] = {"base_s": t_base, "runs_s": t_runs, "computed": len(todo), "skipped": skipped,
                     "runs_per_hour": (len(todo) / t_runs * 3600.0) if todo and t_runs > 0 else None,
                     "workers": workers, "scheduler": None if scheduler is None else str(scheduler)}
    tms = [r.value.get("timings", {}) for r in results.values() if r.ok and r.value and not r.value.get("skipped")]
    if tms:
        stats["wall"]["mean_timings_s"] = {k: float(np.mean([t.get(k, 0.0) for t in tms])) for k in tms[0]}
    stats["n_failed"] = len(failures)
    stats["failed"] = failures
    write_json_atomic(out / "statistics.json", stats)
    text = summary_table(stats)
    write_text_atomic(out / "summary.md", f"# {summary_heading(ident, vary, S, study['runs'])}\n\n```\n{text}\n```\n")
    return stats


def collect(out: Path, runs: int, *, plots: bool = True) -> dict:
    """Read the finished runs and write scores.parquet, error_vs_distance.parquet, plots; return stats."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from navcore.schema import atomic_path
    from scenarios import dataset as ds
    from scenarios import family as fm

    out = Path(out)
    rows, curves, missing = [], [], []
    for i in range(runs):
        rid = fm.run_id(i)
        if ds.verify_run(out / "runs" / rid) is None:
            missing.append(rid)
            continue
        res = json.loads((out / "runs" / rid / "result.json").read_text())
        ct = pq.read_table(out / "runs" / rid / "curves.parquet")
        curves.append({k: ct.column(k).to_numpy() for k in ct.column_names})
        row = {"run_id": rid, "index": i, "seed": res["seed"], "sensor_seed": res["sensor_seed"],
               "twin_seed": res["twin_seed"]}
        for kind, sc in res["scores"].items():
            for k, v in sc.items():
                row[f"{kind}_{k}"] = v
        rows.append(row)
    stats: dict = {"runs": runs, "n_ok": len(rows), "n_missing": len(missing), "missing": missing}
    if not rows:
        return stats
    cols = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("run_id", "index", "seed"), k))
    tab = {c: [r.get(c) for r in rows] for c in cols}
    with atomic_path(out / "scores.parquet") as tmp:
        pq.write_table(pa.table(tab), tmp)
    kinds = [k for k in ("filter", "smoother") if f"{k}_e" in curves[0]]
    # pipeline studies of a family have run-specific lengths: use the common fraction of the shortest
    dmin = min(float(c["distance_m"][-1]) for c in curves)
    grid = np.linspace(0.0, dmin, GRID_POINTS)
    evd = {"distance_m": grid}
    for kind in kinds:
        def g(name):
            return np.stack([np.interp(grid, c["distance_m"], c[f"{kind}_{name}"]) for c in curves])
        e, n, se, sn = g("e"), g("n"), g("sigma_e"), g("sigma_n")
        h = np.hypot(e, n)
        sh = np.hypot(se, sn)
        evd[f"{kind}_mean_m"] = h.mean(0)
        evd[f"{kind}_rms_m"] = np.sqrt((h**2).mean(0))
        evd[f"{kind}_p50_m"] = np.percentile(h, 50, axis=0)
        evd[f"{kind}_p95_m"] = np.percentile(h, 95, axis=0)
        evd[f"{kind}_sigma_rms_m"] = np.sqrt((sh**2).mean(0))
        evd[f"{kind}_bias_e_m"] = e.mean(0)
        evd[f"{kind}_bias_n_m"] = n.mean(0)
        with np.errstate(divide="ignore", invalid="ignore"):
            evd[f"{kind}_spread_over_sigma"] = evd[f"{kind}_rms_m"] / evd[f"{kind}_sigma_rms_m"]
            evd[f"{kind}_nees_h"] = np.sqrt(np.mean(0.5 * ((e / np.maximum(se, 1e-12))**2
                                                           + (n / np.maximum(sn, 1e-12))**2), axis=0))
        # end point
        ee = np.array([r[f"{kind}_endpoint_e_m"] for r in rows])
        en = np.array([r[f"{kind}_endpoint_n_m"] for r in rows])
        rad = np.hypot(ee, en)
        esig = np.array([r[f"{kind}_endpoint_sigma_h_m"] for r in rows])
        dist = np.array([r[f"{kind}_distance_travelled_m"] for r in rows])
        st = {"endpoint_cep50_m": float(np.percentile(rad, 50)), "endpoint_cep95_m": float(np.percentile(rad, 95)),
              "endpoint_rms_m": float(np.sqrt(np.mean(rad**2))), "endpoint_mean_m": float(rad.mean()),
              "endpoint_bias_e_m": float(ee.mean()), "endpoint_bias_n_m": float(en.mean()),
              "endpoint_sigma_rms_m": float(np.sqrt(np.mean(esig**2))),
              "endpoint_spread_over_sigma": float(np.sqrt(np.mean(rad**2)) / max(np.sqrt(np.mean(esig**2)), 1e-12)),
              "endpoint_cep50_pct_of_distance": float(np.percentile(100 * rad / np.maximum(dist, 1e-9), 50)),
              "distance_m": float(dmin),
              "curve_spread_over_sigma_median": float(np.nanmedian(evd[f"{kind}_spread_over_sigma"][1:])),
              "curve_nees_h_median": float(np.nanmedian(evd[f"{kind}_nees_h"][1:])),
              "p95_at_end_m": float(evd[f"{kind}_p95_m"][-1]), "p50_at_end_m": float(evd[f"{kind}_p50_m"][-1])}
        per_run = {}
        for k in SCORE_KEYS:
            v = np.array([r.get(f"{kind}_{k}") for r in rows if r.get(f"{kind}_{k}") is not None], float)
            v = v[np.isfinite(v)]
            if v.size:
                per_run[k] = {"mean": float(v.mean()), "rms": float(np.sqrt(np.mean(v**2))),
                              "p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95))}
        st["per_run"] = per_run
        stats[kind] = st
        stats.setdefault("_radial", {})[kind] = (ee, en)
    with atomic_path(out / "error_vs_distance.parquet") as tmp:
        pq.write_table(pa.table({k: np.asarray(v, float) for k, v in evd.items()}), tmp)
    radial = stats.pop("_radial")
    if plots:
        plot_study(out, evd, radial, stats, kinds)
    return stats


def plot_study(out: Path, evd: dict, radial: dict, stats: dict, kinds) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from navcore.schema import atomic_path

    (out / "plots").mkdir(exist_ok=True)
    fig, axes = plt.subplots(1, len(kinds), figsize=(6.5 * len(kinds), 4.2), squeeze=False)
    d = evd["distance_m"]
    for ax, kind in zip(axes[0], kinds):
        ax.fill_between(d, 0, evd[f"{kind}_p95_m"], color="C0", alpha=0.2, label="95th percentile")
        ax.plot(d, evd[f"{kind}_p50_m"], "C0", label="median")
        ax.plot(d, evd[f"{kind}_rms_m"], "C1", label="RMS over runs")
        ax.plot(d, evd[f"{kind}_sigma_rms_m"], "k--", label="filter 1-sigma (RMS)")
        ax.set(xlabel="true distance [m]", ylabel="horizontal error [m]",
               title=f"{kind}: error envelope ({stats['n_ok']} runs)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(out / "plots" / "error_envelope.png") as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(len(kinds), 2, figsize=(10, 4 * len(kinds)), squeeze=False)
    for row, kind in zip(axes, kinds):
        ee, en = radial[kind]
        rad = np.hypot(ee, en)
        cep = stats[kind]["endpoint_cep50_m"]
        row[0].hist(rad, bins=max(5, min(50, len(rad) // 4)), color="C0", alpha=0.8)
        row[0].axvline(cep, color="k", ls="--", label=f"CEP50 {cep:.3g} m")
        row[0].axvline(stats[kind]["endpoint_cep95_m"], color="C3", ls=":", label=f"CEP95 {stats[kind]['endpoint_cep95_m']:.3g} m")
        row[0].set(xlabel="end-point horizontal error [m]", ylabel="runs", title=f"{kind}: end-point error")
        from matplotlib.ticker import MaxNLocator

        row[0].yaxis.set_major_locator(MaxNLocator(integer=True))      # run counts are whole numbers
        row[0].legend(fontsize=8)
        row[1].plot(ee, en, ".", ms=4)
        t = np.linspace(0, 2 * np.pi, 200)
        row[1].plot(cep * np.cos(t), cep * np.sin(t), "k--", label="CEP50")
        row[1].set(xlabel="end-point error east [m]", ylabel="north [m]", aspect="equal", title="end-point scatter")
        row[1].legend(fontsize=8)
        row[1].grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(out / "plots" / "endpoint_error.png") as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def summary_table(stats: dict) -> str:
    kinds = [k for k in ("filter", "smoother") if k in stats]
    lines = [f"runs: {stats.get('n_ok', 0)} ok of {stats.get('runs')}, {len(stats.get('failed', {}))} failed, "
             f"{stats.get('n_missing', 0)} missing"]
    if not kinds:
        return "\n".join(lines)
    w = 34
    lines.append(f"{'':<{w}}" + "".join(f"{k:>12}" for k in kinds))
    def row(label, f):
        vals = []
        for k in kinds:
            try:
                vals.append(f"{f(stats[k]):>12.4g}")
            except (KeyError, TypeError):
                vals.append(f"{'-':>12}")
        lines.append(f"{label:<{w}}" + "".join(vals))
    row("end-point CEP50 [m]", lambda s: s["endpoint_cep50_m"])
    row("end-point CEP95 [m]", lambda s: s["endpoint_cep95_m"])
    row("end-point RMS [m]", lambda s: s["endpoint_rms_m"])
    row("end-point CEP50 [% distance]", lambda s: s["endpoint_cep50_pct_of_distance"])
    row("horiz. error at end: p50 [m]", lambda s: s["p50_at_end_m"])
    row("horiz. error at end: p95 [m]", lambda s: s["p95_at_end_m"])
    row("horiz RMS per run: mean [m]", lambda s: s["per_run"]["horizontal_error_rms_m"]["mean"])
    row("horiz RMS per run: p95 [m]", lambda s: s["per_run"]["horizontal_error_rms_m"]["p95"])
    row("dev/12 m max per run: mean [m]", lambda s: s["per_run"]["deviation_per_12m_max_m"]["mean"])
    row("attitude RMS per run: mean [deg]", lambda s: s["per_run"]["attitude_error_rms_deg"]["mean"])
    row("spread / sigma at end", lambda s: s["endpoint_spread_over_sigma"])
    row("spread / sigma (median over d)", lambda s: s["curve_spread_over_sigma_median"])
    row("NEES_h^0.5 (median over d)", lambda s: s["curve_nees_h_median"])
    wall = stats.get("wall", {})
    if wall.get("runs_per_hour"):
        lines.append(f"throughput: {wall['runs_per_hour']:.0f} runs/hour ({wall['computed']} runs in "
                     f"{wall['runs_s']:.0f} s)")
    return "\n".join(lines)
