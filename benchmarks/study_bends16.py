"""Issue 16 bends and bending strain on simulated runs: one process, the `pigtwin run` code path.

    python benchmarks/study_bends16.py RUN [RUN ...] --out DIR [--processing pigtwin|scenario] [--json FILE]

Each RUN is a folder from `pigtwin simulate` or one of `pigtwin dataset`'s runs/* (truth.parquet, labels/,
logs/). For each, DIR/<name>/ gets estimate/* from scenarios.run_cli.estimate_run with pigtwin's processing
(EKF + smoother + heading consider, noise from the IMU datasheet, no markers: study_generalisation.ESTIMATOR)
or the scenario's own estimator section, and score.json from scenarios.score_cli.score_dir against RUN's
truth and labels. Prints per run and pooled: bends >= 3 deg recall / precision / angle error RMS /
midpoint location error RMS, how many bends the gyro clipped in, and the strain errors of the 3 deg field
bends (30-40 D) and 5D elbows (strain_error_rms_aligned: with the estimate on the matched detection).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def process(run: Path, out: Path, processing: str) -> dict:
    from navcore.schema import read_json_or_none
    from scenarios import study_generalisation as study
    from scenarios.run_cli import estimate_run
    from scenarios.score_cli import score_dir
    from scenarios.spec import load_scenario

    out.mkdir(parents=True, exist_ok=True)
    if processing == "pigtwin":
        cfg = {**study.run_estimator(False), "use_markers": False}
    else:
        cfg = dict(load_scenario(run / "scenario.yaml").estimator or {})
    from scenarios.run_cli import spec_joint_length

    # the nominal joint length from the run's pipeline spec, as `pigtwin run` gives it (construction record)
    try:
        nominal = spec_joint_length(load_scenario(run / "scenario.yaml"))
    except Exception:             # a run folder without a readable scenario: learned from the run
        nominal = None
    estimate_run(out, cfg, log=lambda *a: None, logs_dir=run / "logs", joint_length_m=nominal)
    sc = score_dir(out, base=run)
    est = read_json_or_none(out / "estimate" / "estimate.json") or {}
    return {"run": str(run), "bends": sc.get("bends", {}), "strain": sc.get("strain", {}),
            "clipped": len([n for n in est.get("bend_notes", []) if "clipped" in n])}


def pooled(rows: list) -> dict:
    keys = ("bends_true", "bends_found", "bends_matched")
    tot = {k: sum(int(r["bends"].get(k, 0)) for r in rows) for k in keys}
    ae = [x for r in rows for x in r["bends"].get("angle_errors_deg", [])]
    le = [x for r in rows for x in r["bends"].get("location_errors_m", [])]
    out = dict(tot, recall=tot["bends_matched"] / max(tot["bends_true"], 1),
               precision=tot["bends_matched"] / max(tot["bends_found"], 1),
               angle_error_rms_deg=float(np.sqrt(np.mean(np.square(ae)))) if ae else float("nan"),
               location_error_rms_m=float(np.sqrt(np.mean(np.square(le)))) if le else float("nan"),
               clipped=sum(r["clipped"] for r in rows))
    for name, sel in (("field_3deg", lambda b: abs(b["angle_deg"] - 3.0) <= 0.5 and b["radius_m"] / 0.3 >= 30),
                      ("elbow_5D", lambda b: abs(b["radius_m"] - 1.5) < 1e-6)):
        vals = [b["strain_error_rms_aligned"] for r in rows for b in r["strain"].get("bends", [])
                if sel(b) and "strain_error_rms_aligned" in b]
        raw = [b["strain_error_rms"] for r in rows for b in r["strain"].get("bends", []) if sel(b)]
        out[f"strain_{name}_n"] = len(raw)
        out[f"strain_{name}_rms_pct"] = 100 * float(np.sqrt(np.mean(np.square(raw)))) if raw else float("nan")
        out[f"strain_{name}_aligned_n"] = len(vals)
        out[f"strain_{name}_aligned_rms_pct"] = 100 * float(np.sqrt(np.mean(np.square(vals)))) if vals else float("nan")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--processing", choices=("pigtwin", "scenario"), default="pigtwin")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    rows = []
    for run in args.runs:
        r = process(run, args.out / run.name, args.processing)
        rows.append(r)
        b = r["bends"]
        print(f"{run.name}: true {b.get('bends_true')} found {b.get('bends_found')} matched {b.get('bends_matched')} "
              f"angle RMS {b.get('bend_angle_error_rms_deg', math.nan):.3f} deg loc RMS "
              f"{b.get('bend_location_error_rms_m', math.nan):.3f} m clipped {r['clipped']}", flush=True)
    p = pooled(rows)
    print(json.dumps(p, indent=1))
    if args.json is not None:
        from navcore.schema import write_json_atomic

        write_json_atomic(args.json, {"processing": args.processing, "pooled": p, "runs": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
