"""Issue 16 (welds, joint lengths, slips): the weld tally and slip scores over simulated run folders, and
the joint_length ablation (on / off, same logs) with position scores.

    python benchmarks/bench_welds_joints.py RUN_DIR [RUN_DIR ...] [--spec-nominal | --nominal L]
    python benchmarks/bench_welds_joints.py RUN_DIR --ablation SCENARIO_ID [--nominal L]

RUN_DIR: a ``pigtwin simulate`` / ``pigtwin dataset`` run folder (logs/, truth.parquet, labels/).
Per run and pooled over the runs (counts summed): ``weld_tally`` (scenarios.score.score_weld_detection)
and ``joint_slips`` (score_joint_slips) of the joint slips alone and of slips.parquet's content (joint
slips + the filter's odometer-rejection slips where the joints do not tell; the aided filter is
EstimatorConfig() or the --ablation scenario's estimator section). ``--spec-nominal``: the nominal
joint length from RUN_DIR/pipeline/spec.yaml (a family run's pipeline spec), as ``pigtwin run`` does.
``--ablation``: estimate with use_joint_length off and on (same logs, same process) and print the
filter's and the smoother's position scores and the wall time of each estimate.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

KEYS = ("horizontal_error_rms_m", "horizontal_error_p95_m", "horizontal_error_max_m", "along_track_error_rms_m",
        "deviation_per_12m_max_m", "vertical_error_rms_m")


def _cfg(scenario):
    import yaml

    from estimator.config import EstimatorConfig
    from scenarios.estimator_cfg import config_from_dict

    if not scenario:
        return EstimatorConfig()
    return config_from_dict(yaml.safe_load((ROOT / "scenarios" / "library" / f"{scenario}.yaml").read_text())["estimator"])


def _nominal(d: Path, args):
    if args.nominal:
        return args.nominal
    if args.spec_nominal and (d / "pipeline" / "spec.yaml").exists():
        import yaml

        return float(yaml.safe_load((d / "pipeline" / "spec.yaml").read_text())["welds"]["spacing_m"])
    return None


def _add(tot, name, r, nt_key, nr_key, rec_key, prec_key):
    t = tot.setdefault(name, [0, 0, 0, 0])
    nt, nr = r.get(nt_key, 0), r.get(nr_key, 0)
    t[0] += nt
    t[1] += round(r[rec_key] * nt) if nt else 0
    t[2] += nr
    t[3] += round(r[prec_key] * nr) if nr else 0


def scores(dirs, args):
    import numpy as np

    from estimator.export import rejection_slips_of
    from estimator.init import initialize
    from estimator.io import load_logs
    from estimator.joints import joint_table, merge_slips, slips_table
    from estimator.runner import estimate
    from estimator.welds import detect_welds
    from navcore.schema import read_table
    from scenarios import score as sc

    cfg = _cfg(args.ablation)
    tot, loc = {}, []
    for d in dirs:
        logs = load_logs(d / "logs")
        truth = read_table(d / "truth.parquet", "truth")
        w = detect_welds(logs)
        found = {k: v[w["in_tally"]] for k, v in w.items() if k != "info"}
        ws = sc.score_weld_detection(read_table(d / "labels" / "welds.parquet", "welds"), found, truth)
        _add(tot, "weld_tally", ws, "welds_true", "welds_found", "weld_recall", "weld_precision")
        if ws.get("welds_matched"):
            loc.append((ws["weld_location_error_rms_m"], ws["welds_matched"]))
        j = joint_table(w, nominal_m=_nominal(d, args))
        js = slips_table(j)
        sol = estimate(logs, initialize(logs), cfg, unaided=False)
        both = merge_slips(js, rejection_slips_of(sol, logs, j))
        lab = read_table(d / "labels" / "odometer_slips.parquet", "slips")
        row = {"run": d.name, "weld_tally": ws, "nominal_m": j["info"]["nominal_m"]}
        for name, tab in (("joint slips", js), ("slips.parquet", both)):
            r = sc.score_joint_slips(lab, tab)
            _add(tot, name, r, "slips_true_over_min", "slips_reported", "slip_joint_recall", "slip_joint_precision")
            row[name] = r
        print(json.dumps(row, default=float), flush=True)
    lr = float(np.sqrt(sum(x * x * n for x, n in loc) / max(1, sum(n for _, n in loc))))
    for name, (nt, nrec, nr, nprec) in tot.items():
        print(f"TOTAL {name}: recall {nrec / max(nt, 1):.4f} ({nrec}/{nt}) precision {nprec / max(nr, 1):.4f} "
              f"({nprec}/{nr})" + (f" location RMS {lr:.4f} m" if name == "weld_tally" else ""))


def ablation(dirs, args):
    from estimator.init import initialize
    from estimator.io import load_logs
    from estimator.runner import estimate
    from navcore.schema import read_table
    from scenarios import score as sc

    base = _cfg(args.ablation)
    for d in dirs:
        logs = load_logs(d / "logs")
        init = initialize(logs)
        truth = read_table(d / "truth.parquet", "truth")
        mk = read_table(d / "logs" / "markers.parquet", "markers") if (d / "logs" / "markers.parquet").exists() else None
        estimate(logs, init, base)                                    # warm-up: compile outside the timing
        for on in (False, True):
            cfg = base.replace(use_joint_length=on, joint_length_m=_nominal(d, args))
            t0 = time.perf_counter()
            sol = estimate(logs, init, cfg)
            wall = time.perf_counter() - t0
            out = {"run": d.name, "config": args.ablation, "joint_length": on, "joint_length_m": cfg.joint_length_m,
                   "wall_s": round(wall, 2), "load": os.getloadavg()[0]}
            for kind, tab in (("filter", sol.filter_table), ("smoother", sol.table)):
                s = sc.score_solution(truth, tab, markers=mk)
                out[kind] = {k: round(s[k], 4) for k in KEYS if k in s}
            print(json.dumps(out), flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--spec-nominal", action="store_true", help="nominal joint length from RUN/pipeline/spec.yaml")
    ap.add_argument("--nominal", type=float, default=None, help="nominal joint length [m]")
    ap.add_argument("--ablation", default=None, metavar="SCENARIO_ID",
                    help="joint_length off / on with this library scenario's estimator section")
    args = ap.parse_args(argv)
    if args.ablation:
        ablation(args.runs, args)
    else:
        scores(args.runs, args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
