"""Labelled datasets from a scenario family: ``build_dataset(family, runs, out, seed=...)``.

Folder layout (``DIR``)::

    DIR/dataset.json            family name + sha256, study seed, run count, format version
    DIR/family.yaml             the family spec the runs were drawn from
    DIR/README.md               the dataset card (columns, units, labels, family, how to load)
    DIR/manifest.parquet        one row per run (rebuilt from the run folders at the end)
    DIR/runs/run-00000/         one folder per run:
        scenario.yaml, pipeline/spec.yaml   the drawn scenario (plain, reproducible: pigtwin simulate it)
        truth.parquet, events.parquet, twin.json
        labels/{bends,welds,friction_zones,slips,odometer_slips,stuck}.parquet
        logs/{imu,odometer,pendulum,markers,raw_adc}.parquet, logs/meta.json
        done.json                           written last: sha256 + size of every other file, checks
    DIR/failures/run-00007.json  runs that failed for good (error text), removed when a rerun succeeds
    DIR/failures/run-00007.attempts.json  every failed attempt's error, written as it happens (kept)

Each run is produced in ``DIR/runs/.tmp-<id>@<host>.<pid>`` and renamed to ``DIR/runs/<id>`` when complete
(atomic on one filesystem), so a run folder either is complete or does not exist; a rerun of the
same command skips runs whose ``done.json`` checksums verify, deletes stale temp folders and
recomputes the rest. Run i of seed S is ``family.draw_run(family, S, i)`` (seed ``run_seed(S, i)``)
wherever it runs, so the checksums are those of a fresh run on the same machine/build (pybullet is
bitwise deterministic on one build).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import time
from pathlib import Path

import numpy as np

from navcore.errors import InputError

FORMAT = "pigtwin.dataset/1"
DONE = "done.json"


# ----------------------------------------------------------------------------- run folders (shared)
def sha256_file(p: Path) -> str:
    h = hashlib.sha256()
    with open(p, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def file_checksums(folder: Path) -> dict:
    folder = Path(folder)
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.name != DONE:
            rel = p.relative_to(folder).as_posix()
            out[rel] = {"sha256": sha256_file(p), "bytes": p.stat().st_size}
    return out


def run_checksum(files: dict) -> str:
    """One sha256 for a run: over the sorted 'path sha256' lines of its files."""
    text = "\n".join(f"{k} {v['sha256']}" for k, v in sorted(files.items()))
    return hashlib.sha256(text.encode()).hexdigest()


def verify_run(folder: Path) -> dict | None:
    """The run's done.json if every listed file exists with its sha256, else None."""
    folder = Path(folder)
    try:
        done = json.loads((folder / DONE).read_text())
        files = done["files"]
        for rel, meta in files.items():
            p = folder / rel
            if p.stat().st_size != meta["bytes"] or sha256_file(p) != meta["sha256"]:
                return None
        if run_checksum(files) != done.get("checksum"):
            return None
        return done
    except (OSError, ValueError, KeyError, TypeError):
        return None


def tmp_folder(runs_dir: Path, rid: str) -> Path:
    """``.tmp-<id>@<host>.<pid>``: the writer is known, so a stale folder can be told from a live one."""
    return Path(runs_dir) / f".tmp-{rid}@{os.uname().nodename}.{os.getpid()}"


def finalize(tmp: Path, final: Path, info: dict) -> dict:
    """Checksum ``tmp``, write its done.json last, and rename it to ``final`` (replacing a broken one)."""
    from navcore.schema import write_json_atomic

    files = file_checksums(tmp)
    done = {**info, "files": files, "checksum": run_checksum(files),
            "bytes": int(sum(v["bytes"] for v in files.values())), "n_files": len(files)}
    write_json_atomic(tmp / DONE, done)
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return done


def clean_stale_tmp(runs_dir: Path, *, everything: bool = False) -> int:
    """Remove temp run folders whose writer is gone: on this host, a dead pid; ``everything=True``
    (no task of this study is running any more) removes them all, whatever host wrote them."""
    n = 0
    here = os.uname().nodename
    for p in Path(runs_dir).glob(".tmp-*"):
        name = p.name[5:]
        host, _, tail = name.partition("@")[2].rpartition(".") if "@" in name else (here, "", name.rsplit("-", 1)[-1])
        try:
            pid = int(tail)
        except ValueError:
            pid = -1
        stale = everything
        if not stale and host == here and pid != os.getpid():
            try:
                os.kill(pid, 0) if pid > 0 else None
                stale = pid <= 0
            except OSError:
                stale = True
        if stale:
            shutil.rmtree(p, ignore_errors=True)
            n += 1
    return n


def code_sha256() -> str:
    """sha256 of the simulation code (navcore, twin, sensors, pig configs): checksums compare only
    between runs made by the same code on the same pybullet build."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for sub in ("navcore", "twin", "sensors", "pipelines/pigs"):
        for p in sorted((root / sub).rglob("*")):
            if p.suffix in (".py", ".yaml") and p.is_file():
                h.update(p.relative_to(root).as_posix().encode())
                h.update(p.read_bytes())
    try:
        from twin.pybullet_import import import_pybullet

        pybullet = import_pybullet()
        h.update(str(getattr(pybullet, "__version__", "")).encode())
    except ImportError:
        pass
    return h.hexdigest()


# ----------------------------------------------------------------------------- label checks
def expected_bends(spec: dict) -> list[dict]:
    """Bends of a pipeline spec mapping computed directly from its segment list (independent of twin)."""
    D = float(spec["inner_diameter_m"])
    s = 0.0
    out = []
    for sg in spec["segments"]:
        if sg["type"] == "straight":
            s += float(sg["length_m"])
            continue
        r = float(sg["radius_m"]) if "radius_m" in sg else float(sg["radius_D"]) * D
        a = math.radians(float(sg["angle_deg"]))
        out.append({"s_start_m": s, "s_end_m": s + r * a, "angle_rad": a, "radius_m": r,
                    "direction": sg.get("direction", "roll")})
        s += r * a
    return out


def check_labels(folder: Path, spec: dict) -> dict:
    """Labels of a run folder against the drawn pipeline spec (bends, zones, welds) and the twin's events."""
    from navcore.schema import read_table

    folder = Path(folder)
    lab = folder / "labels"
    res: dict = {}
    b = read_table(lab / "bends.parquet", "bends")
    exp = expected_bends(spec)
    ok = len(b["bend_id"]) == len(exp)
    if ok and exp:
        ok = all(np.allclose(b[k], [e[k] for e in exp], rtol=0, atol=1e-6)
                 for k in ("s_start_m", "s_end_m", "angle_rad", "radius_m"))
        ok = ok and all(str(x) == e["direction"] or e["direction"] == "roll" for x, e in zip(b["direction"], exp))
    res["bends_match_spec"] = bool(ok)
    res["n_bends"] = len(exp)
    fz = read_table(lab / "friction_zones.parquet", "friction_zones")
    zs = spec.get("friction_zones", [])
    res["friction_zones_match_spec"] = bool(len(fz["zone_id"]) == len(zs) and (not zs or (
        np.allclose(fz["s_start_m"], [z["start_m"] for z in zs], atol=1e-6)
        and np.allclose(fz["s_end_m"], [z["start_m"] + z["length_m"] for z in zs], atol=1e-6)
        and np.allclose(fz["friction"], [z["friction"] for z in zs], atol=1e-9))))
    w = read_table(lab / "welds.parquet", "welds")
    if spec.get("welds"):
        sp = float(spec["welds"]["spacing_m"])
        off = float(spec["welds"].get("offset_m", sp))
        L = sum(e["s_end_m"] - e["s_start_m"] for e in exp) + sum(
            float(sg["length_m"]) for sg in spec["segments"] if sg["type"] == "straight")
        n_exp = int(math.floor((L - off) / sp + 1e-9)) + 1 if L >= off else 0
        s_exp = off + sp * np.arange(n_exp)
        s_exp = s_exp[s_exp < L - 1e-9]
        res["welds_match_spec"] = bool(len(w["s_m"]) == len(s_exp) and np.allclose(w["s_m"], s_exp, atol=1e-6))
    else:
        res["welds_match_spec"] = bool(len(w["s_m"]) == 0)
    res["n_welds"] = int(len(w["s_m"]))
    # slips / lift-offs: every labelled interval has its start and end event at the same times
    sl = read_table(lab / "slips.parquet", "slips")
    ev = read_table(folder / "events.parquet", "events")
    okc = True
    for kind, t0, t1 in zip(sl["kind"], sl["t_start_s"], sl["t_end_s"]):
        st = ev["time_s"][ev["event"] == f"{kind}_start"]
        en = ev["time_s"][ev["event"] == f"{kind}_end"]
        if not (np.any(np.abs(st - t0) < 1e-9) and np.any(np.abs(en - t1) < 1e-9)):
            okc = False
            break
    n_ev = int(np.sum(np.char.endswith(ev["event"].astype(str), "_start")
                      & np.isin(ev["event"].astype(str), ["slip_start", "liftoff_start", "overread_start"])))
    res["slips_match_events"] = bool(okc and n_ev == len(sl["slip_id"]))
    res["n_slips"] = int(np.sum(sl["kind"] == "slip"))
    res["n_liftoffs"] = int(np.sum(sl["kind"] == "liftoff"))
    res["labels_ok"] = all(res[k] for k in ("bends_match_spec", "friction_zones_match_spec", "welds_match_spec",
                                             "slips_match_events"))
    return res


def _write_stuck(folder: Path) -> int:
    """labels/stuck.parquet: stuck / left-bore events of the twin (time, arclength, kind, detail)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from navcore.schema import atomic_path, read_table

    ev = read_table(folder / "events.parquet", "events")
    m = np.isin(ev["event"].astype(str), ["stuck", "left_bore"])
    tab = pa.table({"time_s": np.asarray(ev["time_s"][m], float), "arclength_m": np.asarray(ev["arclength_m"][m], float),
                    "kind": pa.array([str(x) for x in ev["event"][m]], pa.string()),
                    "detail": pa.array([str(x) for x in ev["detail"][m]], pa.string())})
    with atomic_path(folder / "labels" / "stuck.parquet") as tmp:
        pq.write_table(tab, tmp)
    return int(m.sum())


# ----------------------------------------------------------------------------- one run (worker side)
def run_one(p: dict) -> dict:
    """Task: draw, simulate and label run ``p['index']`` into ``p['out']/runs/<id>``; small summary back."""
    from navcore.schema import write_text_atomic
    from scenarios import family as fm
    from scenarios.simulate_cli import simulate_scenario
    from scenarios.spec import load_scenario, scenario_to_dict

    out = Path(p["out"])
    runs = out / "runs"
    i = int(p["index"])
    rid = fm.run_id(i)
    final = runs / rid
    done = verify_run(final)
    if done is not None:
        return _summary(done, skipped=True)
    fam = fm.load_family(p["family"])
    if fam.sha256 != p["family_sha256"]:
        raise RuntimeError(f"family changed on disk (sha {fam.sha256[:12]} != {p['family_sha256'][:12]})")
    t0 = time.perf_counter()
    sc_d, spec = fm.draw_run(fam, int(p["seed"]), i)
    tmp = tmp_folder(runs, rid)
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    path = fm.write_run_files(tmp, sc_d, spec)
    sc = load_scenario(path)
    if p.get("max_time_s"):
        from dataclasses import replace

        sc = replace(sc, twin=replace(sc.twin, max_time_s=float(p["max_time_s"])))
    summ = simulate_scenario(sc, tmp, progress=False, log=lambda *a, **k: None)
    # the resolved scenario, naming its pipeline by the relative path (the folder is movable)
    resolved = scenario_to_dict(sc)
    resolved["pipeline"] = "pipeline/spec.yaml"
    write_text_atomic(tmp / "scenario.yaml", fm.dump_yaml(resolved))
    n_stuck = _write_stuck(tmp)
    checks = check_labels(tmp, spec)
    info = {"format": FORMAT, "run_id": rid, "index": i, "seed": int(sc_d["seed"]), "study_seed": int(p["seed"]),
            "family": fam.name, "family_sha256": fam.sha256, "scenario_sha256": fm.scenario_hash(sc_d, spec),
            "status": summ["status"], "n_stuck": n_stuck, "code_sha256": code_sha256(), "checks": checks,
            "twin": {k: summ.get(k) for k in ("sim_time_s", "final_arclength_m", "pipeline_length_m", "n_events",
                                              "n_slips", "steps")},
            "attempt": int(p.get("attempt", 1)), "wall_s": time.perf_counter() - t0, "host": os.uname().nodename}
    done = finalize(tmp, final, info)
    return _summary(done, skipped=False)


def _summary(done: dict, skipped: bool) -> dict:
    return {"run_id": done["run_id"], "status": done["status"], "checksum": done["checksum"], "bytes": done["bytes"],
            "labels_ok": done.get("checks", {}).get("labels_ok"), "wall_s": done.get("wall_s"), "skipped": skipped}


# ----------------------------------------------------------------------------- the study (client side)
def _load_or_init(out: Path, fam, seed: int, runs: int):
    from navcore.schema import write_json_atomic, write_text_atomic
    from scenarios.family import dump_yaml

    meta_p = out / "dataset.json"
    if meta_p.exists():
        try:
            meta = json.loads(meta_p.read_text())
        except ValueError:
            raise InputError("unreadable dataset.json (not a pigtwin dataset folder?)", path=meta_p) from None
        if meta.get("family_sha256") != fam.sha256 or int(meta.get("seed", -1)) != seed:
            raise InputError(f"folder holds family {meta.get('family')} seed {meta.get('seed')} (sha "
                             f"{str(meta.get('family_sha256'))[:12]}); refusing to mix with {fam.name} seed {seed} "
                             f"(sha {fam.sha256[:12]}): use another --out", path=out)
        runs = max(runs, int(meta.get("runs", 0)))
    meta = {"format": FORMAT, "family": fam.name, "family_sha256": fam.sha256, "seed": int(seed), "runs": int(runs),
            "description": fam.description}
    write_json_atomic(meta_p, meta)
    write_text_atomic(out / "family.yaml", dump_yaml(fam.spec))
    return meta


def build_dataset(family, runs: int, out, *, seed: int = 0, workers: int | None = None, scheduler=None,
                  timeout_s: float | None = None, retries: int = 1, progress: bool = False,
                  max_time_s: float | None = None, log=print) -> dict:
    """Generate (or resume) a dataset; returns {'manifest': path, 'ok', 'failed', 'skipped', ...}."""
    from navcore.schema import write_json_atomic
    from scenarios import family as fm
    from scenarios.execution import run_tasks

    fam = family if isinstance(family, fm.Family) else fm.load_family(family)
    if runs < 1:
        raise InputError(f"must be >= 1, got {runs}", field="--runs")
    out = Path(out).resolve()          # task payloads carry absolute paths (Dask workers have another cwd)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    (out / "failures").mkdir(exist_ok=True)
    meta = _load_or_init(out, fam, int(seed), int(runs))
    fam_path = out / "family.yaml"   # workers read this copy (the family the folder was made from)
    cleaned = clean_stale_tmp(out / "runs")
    copy_sha = fm.load_family(fam_path).sha256
    if copy_sha != fam.sha256:   # cannot happen (same mapping) unless the copy was edited
        raise InputError(f"family copy hashes to {copy_sha[:12]}, not {fam.sha256[:12]}", path=fam_path)
    todo, skipped = [], 0
    for i in range(runs):
        rid = fm.run_id(i)
        if verify_run(out / "runs" / rid) is not None:
            skipped += 1
            continue
        todo.append((rid, {"out": str(out), "family": str(fam_path), "family_sha256": fam.sha256,
                           "seed": int(seed), "index": i, "max_time_s": max_time_s}))
    if cleaned:
        log(f"removed {cleaned} unfinished temp run folder(s) from an interrupted run")
    if skipped:
        log(f"resuming: {skipped} of {runs} runs already complete (checksums verified)")

    def _attempts_file(rid):
        return out / "failures" / f"{rid}.attempts.json"

    def on_retry(rid, attempt, error):   # recorded at once: survives a later kill of the whole study
        fp = _attempts_file(rid)
        rec = json.loads(fp.read_text()) if fp.exists() else {"run_id": rid, "errors": []}
        rec["errors"].append(error)
        write_json_atomic(fp, rec)
        log(f"{rid}: attempt {attempt} failed ({error}); retrying")

    def on_result(r):
        fp = out / "failures" / f"{r.key}.json"
        if r.ok:
            fp.unlink(missing_ok=True)
            if r.attempts > 1:
                log(f"{r.key} succeeded on attempt {r.attempts} after: {r.errors[-1]}")
        else:
            on_retry(r.key, r.attempts, r.error)
            write_json_atomic(fp, {"run_id": r.key, "error": r.error, "attempts": r.attempts, "errors": list(r.errors)})
            log(f"{r.key} FAILED after {r.attempts} attempt(s): {r.error}")

    t0 = time.perf_counter()
    interrupted = False
    try:
        run_tasks("scenarios.dataset:run_one", todo, workers=workers, scheduler=scheduler, timeout_s=timeout_s,
                  retries=retries, progress=progress, desc=f"dataset {fam.name}", on_result=on_result,
                  on_retry=on_retry)
    except KeyboardInterrupt:
        interrupted = True
    ds_clean = 0 if interrupted else clean_stale_tmp(out / "runs", everything=True)   # temp folders of workers killed mid-run (their runs were retried)
    if ds_clean:
        log(f"removed {ds_clean} temp folder(s) of killed workers")
    man = write_manifest(out, meta["runs"])
    wall = time.perf_counter() - t0
    write_card(out, fam, meta, man)
    res = {"manifest": str(out / "manifest.parquet"), "runs": meta["runs"], "ok": man["n_ok"],
           "failed": man["n_failed"], "missing": man["n_missing"], "skipped": skipped, "computed": len(todo),
           "wall_s": wall, "labels_ok": man["n_labels_ok"], "interrupted": interrupted}
    if interrupted:
        raise KeyboardInterrupt
    return res


MANIFEST_COLUMNS = [
    ("run_id", "string", "run folder name under runs/"), ("index", "int64", "run number i"),
    ("seed", "int64", "run seed = family.run_seed(study seed, i) (scenario seed)"),
    ("scenario_sha256", "string", "sha256 of the drawn scenario + pipeline spec"),
    ("status", "string", "end | stuck | left_bore | max_time (twin outcome) | failed | missing"),
    ("error", "string", "error of the last failed attempt (failed runs, and runs that succeeded on a retry)"),
    ("attempts", "int64", "attempts used, over all sessions (1 = first time; 2 = retried once)"),
    ("n_files", "int64", "files in the run folder (without done.json)"), ("bytes", "int64", "their total size"),
    ("checksum", "string", "sha256 over the sorted 'path sha256' lines of the run's files"),
    ("labels_ok", "bool", "labels match the pipeline spec and the twin's events"),
    ("sim_time_s", "float64", "simulated duration [s]"), ("final_arclength_m", "float64", "where the pig ended [m]"),
    ("pipeline_length_m", "float64", "line length [m]"), ("n_bends", "int64", "bends"), ("n_welds", "int64", "welds"),
    ("n_slips", "int64", "odometer slip intervals (twin)"), ("n_liftoffs", "int64", "wheel lift-offs (twin)"),
    ("n_stuck", "int64", "stuck / left-bore events"),
    ("code_sha256", "string", "sha256 of the simulation code that made the run (navcore, twin, sensors, pigs)"),
    ("wall_s", "float64", "wall time of the run in its worker [s]"),
    ("path", "string", "run folder relative to the dataset"),
]


def write_manifest(out: Path, runs: int) -> dict:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from navcore.schema import atomic_path
    from scenarios import family as fm

    out = Path(out)
    meta = json.loads((out / "dataset.json").read_text())
    rows = []
    for i in range(runs):
        rid = fm.run_id(i)
        done = verify_run(out / "runs" / rid)
        base = {c: None for c, _, _ in MANIFEST_COLUMNS}
        base.update(run_id=rid, index=i, seed=fm.run_seed(meta["seed"], i), path=f"runs/{rid}")
        if done is not None:
            ch = done.get("checks", {})
            tw = done.get("twin", {})
            rp = out / "failures" / f"{rid}.attempts.json"
            errs = json.loads(rp.read_text()).get("errors", []) if rp.exists() else []
            base.update(scenario_sha256=done["scenario_sha256"], status=done["status"],
                        error=(errs or [""])[-1], attempts=len(errs) + 1, n_files=done["n_files"], bytes=done["bytes"],
                        checksum=done["checksum"], labels_ok=bool(ch.get("labels_ok")),
                        sim_time_s=tw.get("sim_time_s"), final_arclength_m=tw.get("final_arclength_m"),
                        pipeline_length_m=tw.get("pipeline_length_m"), n_bends=ch.get("n_bends"),
                        n_welds=ch.get("n_welds"), n_slips=ch.get("n_slips"), n_liftoffs=ch.get("n_liftoffs"),
                        n_stuck=done.get("n_stuck"), code_sha256=done.get("code_sha256"),
                        wall_s=done.get("wall_s"))
        else:
            fp = out / "failures" / f"{rid}.json"
            if fp.exists():
                f = json.loads(fp.read_text())
                base.update(status="failed", error=f.get("error", ""), attempts=int(f.get("attempts", 0)))
            else:
                base.update(status="missing", error="not run yet (interrupted?)", attempts=0)
            base["path"] = ""
        rows.append(base)
    types = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_()}
    tab = pa.table({c: pa.array([r[c] for r in rows], types[t]) for c, t, _ in MANIFEST_COLUMNS})
    with atomic_path(out / "manifest.parquet") as tmp:
        pq.write_table(tab, tmp)
    st = [r["status"] for r in rows]
    return {"rows": rows, "n_ok": sum(s not in ("failed", "missing") for s in st), "n_failed": st.count("failed"),
            "n_missing": st.count("missing"), "n_labels_ok": sum(bool(r["labels_ok"]) for r in rows),
            "n_stuck_runs": st.count("stuck")}


def write_card(out: Path, fam, meta: dict, man: dict) -> None:
    """DIR/README.md: the dataset card."""
    from navcore import schema
    from navcore.schema import write_text_atomic
    from scenarios.family import describe

    ok_runs = [r for r in man["rows"] if r.get("status") not in ("failed", "missing") and r.get("run_id")]
    first = out / "runs" / ok_runs[0]["run_id"] if ok_runs else None
    where = {"truth": "truth.parquet", "events": "events.parquet", "imu": "logs/imu.parquet",
             "odometer": "logs/odometer.parquet", "pendulum": "logs/pendulum.parquet"}

    def present_columns(name):
        """Column names in the first complete run's file of this table (None: no such file to look at)."""
        if first is None:
            return None
        f = first / where.get(name, f"labels/{name}.parquet")
        if not f.exists():
            return None
        import pyarrow.parquet as pq

        return set(pq.read_schema(f).names)

    def table_md(name, cols_note=""):
        t = schema.TABLES[name] if hasattr(schema, "TABLES") else None
        if t is None:
            return ""
        have = present_columns(name)
        lines = [f"| column | dtype | unit | meaning |", "|---|---|---|---|"]
        for c in t.columns + tuple(o for o in t.optional if have is None or o.name in have):
            lines.append(f"| `{c.name}` | {c.dtype} | {c.unit} | {c.description} |")
        return "\n".join(lines) + "\n"

    n = meta["runs"]
    example_id = ok_runs[-1]["run_id"] if ok_runs else "run-00000"
    txt = f"""# Dataset: {fam.name}, seed {meta['seed']}, {n} runs

Generated by `pigtwin dataset {fam.name} --runs {n} --seed {meta['seed']} --out <DIR>` (format
{FORMAT}). {man['n_ok']} runs complete, {man['n_failed']} failed, {man['n_missing']} missing;
{man['n_labels_ok']} runs with labels verified against their pipeline spec and twin events;
{man['n_stuck_runs']} runs ended with the pig stuck (a result, labelled).

## Load it (pandas / pyarrow, by glob)

```python
import glob, pandas as pd
man = pd.read_parquet("DIR/manifest.parquet")                      # one row per run
run_id = lambda p: p.split("/runs/")[1].split("/")[0]                 # DIR/runs/<run id>/...
imu = pd.concat({{run_id(p): pd.read_parquet(p) for p in sorted(glob.glob("DIR/runs/*/logs/imu.parquet"))}})
truth = pd.concat({{run_id(p): pd.read_parquet(p) for p in sorted(glob.glob("DIR/runs/*/truth.parquet"))}})
```
(`imu.loc["{example_id}"]` is one run; the same pattern works for `labels/slips.parquet`, `events.parquet`, ...;
`pyarrow.dataset.dataset(sorted(glob.glob("DIR/runs/*/labels/bends.parquet")))` reads them as one table.)

## Layout

- `manifest.parquet`: run id, seed, scenario hash, status, sizes, checksums (columns below).
- `runs/<run id>/`: `scenario.yaml` + `pipeline/spec.yaml` (the drawn scenario: `pigtwin simulate
  runs/<id>/scenario.yaml` reproduces the run), `truth.parquet` (+ `truth_hf.parquet` when the family sets
  `twin.imu_hf_rate_hz`: the weld / vibration motion above the truth's band), `events.parquet`, `twin.json`,
  `labels/`, `logs/` (+ `logs/meta.json`: rates, the true sensor model and its per-run draws),
  `done.json` (sha256 and size of every file; written last).
- `failures/<run id>.json`: runs that failed twice, with their error.
- `family.yaml`, `dataset.json`: what the runs were drawn from.

Units are SI and radians; time `time_s` is seconds since the start of the run's log (t = 0 at the
first sample; the pig is static for `drive.static_s` first); frames ENU / body forward-left-up,
quaternions scalar-last `[x, y, z, w]` (docs/conventions.md). Arclengths `s_*_m` are along the
pipe centreline from the launch point.

## Labels

- **bends** (`labels/bends.parquet`): one row per bend of the pipeline spec: arclength interval
  `[s_start_m, s_end_m]`, angle, radius, direction (left/right/up/down; `roll` = a bend in a rolled
  plane, `plane_roll_rad`), start/end positions in the launch ENU frame.
- **welds** (`labels/welds.parquet`): girth weld arclengths and bead heights (families with weld
  doglegs also `dogleg_rad` / `dogleg_plane_roll_rad`: the misalignment built into the centreline).
- **weld crossings** (`labels/weld_crossings.parquet`): one row per weld and cup (`front` / `rear`): the
  time the cup's lip reaches the bead, the weld's and the IMU point's arclength, the speed, and the peak
  specific force at the IMU that crossing added to the truth (`peak_f_mps2`, 0 when the family's
  `twin.weld_response` is off) and the model's full-bandwidth peak (`peak_f_raw_mps2`, twin/weldshock.py).
- **friction zones** (`labels/friction_zones.parquet`): low-friction stretches (wall friction).
- **slips and lift-offs** (`labels/slips.parquet`): intervals where the twin's odometer wheel
  slipped (`kind = slip`: true contact-path distance exceeds the rolled distance by more than the
  twin's slip threshold) or lost contact with the wall (`kind = liftoff`), from the physics
  (times, arclengths, slip distance and ratio). Their arclengths are the **wheel's**: the odometer wheel
  trails the IMU point on its arm (`arm_pivot_x_m` + the arm's reach, 0.19 m for the default pig), so
  `s_start_m` sits that far behind the truth's `arclength_m` (the IMU point) at `t_start_s`.
  `labels/odometer_slips.parquet`: the slip/lift-off
  labels of the odometer log (the twin's own plus any injected by the sensor model).
- **stuck** (`labels/stuck.parquet`): time/arclength where the pig got stuck (commanded motion but
  speed below the twin's stuck speed for `stuck_timeout_s`) or left the bore; empty otherwise.
  `twin.json` has the run's status.
- `events.parquet`: every twin event in time order (bend entry/exit, weld passes, slip/lift-off
  start/end, stops, stuck).

## Manifest columns

| column | type | meaning |
|---|---|---|
""" + "".join(f"| `{c}` | {t} | {d.replace('|', '/')} |\n" for c, t, d in MANIFEST_COLUMNS) + """
## Log and label columns

""" + "".join(f"### {name}\n\n{table_md(name)}\n" for name in ("truth", "imu", "odometer", "pendulum", "events",
                                                                 "bends", "welds", "weld_crossings", "friction_zones",
                                                                 "slips")) + f"""
## The family

{fam.description}

Every run draws from these distributions (scenarios/family.py defines the syntax) with the run seed
`family.run_seed({meta['seed']}, i)`:

{describe(fam)}"""
    write_text_atomic(out / "README.md", txt)
