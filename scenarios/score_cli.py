"""``pigtwin score DIR``: score the solutions in a run folder against its truth -> DIR/score.json.

Reads DIR/truth.parquet, DIR/labels/*.parquet, DIR/logs/markers.parquet (if any) and the
solutions DIR/estimate/solution_{filter,smoother,unaided,uncorrected}.parquet (or the solution.parquet of
``pigtwin estimate --out DIR`` or ``--out DIR/estimate``, scored as ``smoother`` when its estimate.json
says it smoothed, else ``filter``), the bends.parquet next to them and DIR/estimate/odometer_flags.parquet
(times the filter rejected the odometer), and the weld tally / joint slips (welds.parquet, slips.parquet
next to the solution: ``weld_tally``, ``joint_slips``). score.json carries the estimate.json as its
``estimator`` section.
"""
from __future__ import annotations

import json
from pathlib import Path

KINDS = ("filter", "smoother", "unaided", "uncorrected")


def add_arguments(parser) -> None:
    parser.add_argument("dir", type=Path, help="run folder (from pigtwin run or pigtwin simulate + estimate)")


def _estimate_kind(folder: Path) -> str:
    """``smoother`` when the estimate.json of a ``pigtwin estimate`` folder says it smoothed, else ``filter``."""
    from navcore.schema import read_json_or_none

    info = read_json_or_none(folder / "estimate.json")
    mode = str(info.get("mode", "")) if isinstance(info, dict) else ""
    return "smoother" if "smoother" in mode else "filter"


def estimate_folder(d: Path) -> Path | None:
    """Where the solution of a ``pigtwin estimate`` run on this folder is: DIR itself (``--out DIR``) or
    DIR/estimate (``--out DIR/estimate``, the natural place next to logs/); None if neither."""
    for f in (d, d / "estimate"):
        if (f / "solution.parquet").exists():
            return f
    return None


def solutions_in(d: Path) -> dict[str, Path]:
    found = {k: d / "estimate" / f"solution_{k}.parquet" for k in KINDS}
    found = {k: p for k, p in found.items() if p.exists()}
    if not found:
        f = estimate_folder(d)
        if f is not None:
            found = {_estimate_kind(f): f / "solution.parquet"}
    return found


def score_dir(d: Path, base: Path | None = None) -> dict:
    """Score the solutions of run folder ``d`` -> d/score.json. ``base``: the folder holding the truth and the
    labels when ``d`` is one processing of another folder's run (``pigtwin run``'s DIR/processings/NAME;
    its own logs/markers.parquet, if any, are used for the marker scores)."""
    import numpy as np

    from navcore.errors import InputError
    from navcore.schema import read_json_or_none, read_table, write_json_atomic
    from scenarios import score as sc

    d = Path(d)
    if not d.is_dir():
        raise InputError("not a folder", path=d)
    base = d if base is None else Path(base)
    truth = read_table(base / "truth.parquet", "truth")
    sols = solutions_in(d)
    if not sols:
        raise InputError("no solution found (expected estimate/solution_filter.parquet, solution.parquet or "
                         "estimate/solution.parquet)", path=d)
    mk = next((f / "logs" / "markers.parquet" for f in (d, base) if (f / "logs" / "markers.parquet").exists()), None)
    markers = read_table(mk, "markers") if mk is not None else None
    out = {"run": str(d), "kinds": sorted(sols)}
    for kind, p in sols.items():
        out[kind] = sc.score_solution(truth, read_table(p, "solution"), markers=markers)
    labels = base / "labels"
    est_dir = estimate_folder(d) if not (d / "estimate" / "solution_filter.parquet").exists() else d / "estimate"
    est_dir = est_dir or d / "estimate"
    if (labels / "bends.parquet").exists() and (est_dir / "bends.parquet").exists():
        s_tr = np.asarray(truth["arclength_m"], float)
        out["bends"] = sc.score_bends(read_table(labels / "bends.parquet", "bends"),
                                      read_table(est_dir / "bends.parquet", "bends"),
                                      s_passed=(float(s_tr.min()), float(s_tr.max())))
    strain = score_strain(labels, est_dir)
    if strain:
        out["strain"] = strain
    best = next((k for k in ("smoother", "filter") if k in sols), None)
    if (labels / "welds.parquet").exists() and best is not None:
        out["welds"] = {"solution": best, **sc.score_welds(read_table(labels / "welds.parquet", "welds"), truth,
                                                            read_table(sols[best], "solution"))}
    flags = est_dir / "odometer_flags.parquet"
    if (labels / "slips.parquet").exists() and flags.exists():
        import pyarrow.parquet as pq

        ft = pq.read_table(flags).column("time_s").to_numpy()
        out["slips"] = sc.score_slips(read_table(labels / "slips.parquet", "slips"), ft,
                                      (truth["time_s"][0], truth["time_s"][-1]))
    out.update(score_pipeline_features(labels, est_dir, truth))
    est = read_json_or_none(est_dir / "estimate.json")
    if est is None:
        est = read_json_or_none(d / "estimate.json")          # a folder written by `pigtwin estimate`
    if est:
        out["estimator"] = est
        h = est.get("health") if isinstance(est, dict) else None
        if isinstance(h, dict):
            out["health"] = {"verdict": h.get("verdict"), "reasons": h.get("reasons", [])}
    write_json_atomic(d / "score.json", out)
    return out


def score_pipeline_features(labels: Path, est_dir: Path, truth: dict) -> dict:
    """score.json's ``weld_tally`` (est_dir/welds.parquet against labels/welds.parquet) and ``joint_slips``
    (est_dir/slips.parquet against labels/odometer_slips.parquet, else labels/slips.parquet); see
    scenarios.score.score_weld_detection / score_joint_slips and docs/estimator-io.md."""
    from navcore.schema import read_table
    from scenarios import score as sc

    out = {}
    if (labels / "welds.parquet").exists() and (est_dir / "welds.parquet").exists():
        out["weld_tally"] = sc.score_weld_detection(read_table(labels / "welds.parquet", "welds"),
                                                    read_table(est_dir / "welds.parquet", "weld_tally"), truth)
    lab = next((labels / n for n in ("odometer_slips.parquet", "slips.parquet") if (labels / n).exists()), None)
    if lab is not None and (est_dir / "slips.parquet").exists():
        out["joint_slips"] = sc.score_joint_slips(read_table(lab, "slips"),
                                                  read_table(est_dir / "slips.parquet", "joint_slips"))
    return out


SUMMARY_KEYS = [("horizontal_error_rms_m", "horiz RMS [m]"), ("horizontal_error_max_m", "horiz max [m]"),
                ("horizontal_error_p95_m", "horiz p95 [m]"), ("vertical_error_rms_m", "vert RMS [m]"),
                ("deviation_per_12m_max_m", "dev/12 m max [m]"), ("deviation_per_12m_rms_m", "dev/12 m RMS [m]"),
                ("endpoint_error_pct_of_distance", "end-point [% dist]"),
                ("attitude_error_rms_deg", "attitude RMS [deg]"), ("tilt_error_rms_deg", "tilt RMS [deg]"), ("velocity_error_rms_mps", "velocity RMS [m/s]"),
                ("consistency_position", "pos err/sigma RMS")]


def summary_table(score: dict) -> str:
    kinds = [k for k in ("unaided", "uncorrected", "filter", "smoother") if k in score]
    w = max(len(lab) for _, lab in SUMMARY_KEYS)
    lines = [f"{'':<{w}}  " + "  ".join(f"{k:>10}" for k in kinds)]
    for key, lab in SUMMARY_KEYS:
        vals = [score[k].get(key) for k in kinds]
        if all(v is None for v in vals):
            continue
        lines.append(f"{lab:<{w}}  " + "  ".join(f"{v:>10.4g}" if v is not None else f"{'-':>10}" for v in vals))
    return "\n".join(lines)


def run(args) -> int:
    out = score_dir(args.dir)
    print(summary_table(out))
    print(f"wrote {Path(args.dir) / 'score.json'}")
    return 0


def score_strain(labels: Path, est_dir: Path) -> dict:
    """score.json 'strain' (issue 16): the estimate's strain.parquet against the labelled bends' curvature x
    outer radius, with the outer diameter the estimate used (estimator.strain.strain_errors)."""
    import pyarrow.parquet as pq

    from estimator.strain import strain_errors
    from navcore.schema import read_table

    p = Path(est_dir) / "strain.parquet"
    if not ((Path(labels) / "bends.parquet").exists() and p.exists()):
        return {}
    md = pq.read_schema(p).metadata or {}
    extra = json.loads(md.get(b"pigtwin.meta", b"{}"))   # navcore.schema write_table(metadata=...)
    od = float(extra.get("outer_diameter_m", 0.0)) if isinstance(extra, dict) else 0.0
    if not od > 0:
        return {}
    fb = Path(est_dir) / "bends.parquet"
    found = read_table(fb, "bends") if fb.exists() else None
    return strain_errors(read_table(Path(labels) / "bends.parquet", "bends"), read_table(p, "strain"), od, found=found)
