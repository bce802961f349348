"""``pigtwin tune SCENARIO|FAMILY [...] --budget N --out FILE``: CMA-ES tuning of the filter noise model.

Trains on whole-run episodes of ``pigtwin/NoiseTuning-v0`` (the runs SCENARIO/FAMILY x ``--seeds``),
prints progress per CMA-ES generation, writes the tuned noise model (a NoiseModel YAML/JSON file
that ``pigtwin estimate LOGS --noise FILE`` reads) and ``FILE.report.json`` (training history, start,
tuned model and, with ``--holdout``, the held-out evaluation). With ``--holdout`` it evaluates the
start, matched and tuned models on runs the tuner never saw and prints a before/matched/tuned table.

The estimator options used while tuning must be the ones used afterwards: ``--filter`` and
``--smooth`` mean what they mean for ``pigtwin estimate``.

The held-out table flags runs that are invalid for their IMU (a gyro or accelerometer held at its range
limit in the logs, ``scenarios.tune.SATURATION_RULE``); the report's ``heldout.criterion`` is the issue-8
comparison: tuned / matched geometric-mean horizontal RMS over all held-out runs, holding when <= 1.10.

``pigtwin tune --study tune-handmade-v1 --out DIR`` runs issue 18's study instead (``scenarios.tune_study``:
tuned vs the best hand-made noise file per IMU grade, trained on one family of lines and evaluated on
held-out runs of other lines, plus an adaptive PPO policy); it exits 1 when the study's criterion fails.

Example (the README's table)::

    pigtwin tune gym-bends-1mps-v1 --seeds 1..4 --start matched --mis-set 10 --budget 100 --popsize 10 \\
        --holdout gym-bends-1mps-v1,gym-yang-1mps-v1,bend-slip-family-v1 --holdout-seeds 101,102,103 \\
        --out tuned-noise.yaml
"""
from __future__ import annotations

from pathlib import Path

from navcore.errors import InputError


def _ints(text, what):
    try:
        out = []
        for part in str(text).split(","):
            part = part.strip()
            if ".." in part:
                a, b = part.split("..")
                out += list(range(int(a), int(b) + 1))
            elif part:
                out.append(int(part))
    except ValueError:
        raise InputError(f"expected comma-separated integers (or a..b), got {text!r}", field=what) from None
    if not out:
        raise InputError("no values given", field=what)
    return out


def add_arguments(parser) -> None:
    parser.add_argument("source", nargs="*", metavar="SCENARIO|FAMILY",
                        help="training scenario ids / YAML paths or scenario family ids (REF[imu=PRESET]: the same "
                             "runs with another IMU grade)")
    parser.add_argument("--study", default=None, metavar="ID|FILE",
                        help="run a versioned tuning study (scenarios/studies/ID.yaml, e.g. tune-handmade-v1: tuned "
                             "vs the hand-made noise file on held-out lines, and an adaptive PPO policy); --out is "
                             "then a folder (tuned noise files, report.json, report.md, heldout.png)")
    parser.add_argument("--no-adaptive", action="store_true", dest="no_adaptive",
                        help="with --study: skip the adaptive (PPO) stage")
    parser.add_argument("--study-estimator", action="append", default=None, dest="study_estimator", metavar="NAME",
                        help="with --study: compute only this estimator configuration's stages (repeatable; run "
                             "configurations in parallel processes on one --out, then once without it for the report)")
    parser.add_argument("--budget", type=int, default=None, help="objective evaluations (each runs the estimator "
                                                                 "once per training run); required without --study")
    parser.add_argument("--out", type=Path, required=True, help="tuned noise file (.yaml or .json); with --study a folder")
    parser.add_argument("--seeds", default="1", help="training run indices: sensor seeds of a scenario, run "
                                                     "indices of a family (default 1; e.g. 1,2 or 1..4)")
    parser.add_argument("--params", default=None, help="comma-separated NoiseModel fields to tune "
                                                       "(default: the environment's DEFAULT_PARAMS)")
    parser.add_argument("--start", default="matched",
                        help="start model: 'matched' (from the first training run's true sensor models), "
                             "'default' (NoiseModel defaults) or a noise file")
    parser.add_argument("--mis-set", type=float, default=1.0, dest="mis_set",
                        help="mis-set the start by this factor (study of issue 8: 10)")
    parser.add_argument("--mis-set-pattern", default="imu-down", dest="mis_set_pattern",
                        help="imu-down (IMU noises / factor, aiding x factor), imu-up, up, down")
    parser.add_argument("--log10-range", type=float, default=2.0, dest="log10_range",
                        help="search range: multipliers 10**(+-range) of the start (default 2)")
    parser.add_argument("--filter", choices=("ukf", "ekf"), default="ukf")
    parser.add_argument("--smooth", action="store_true", help="tune the smoothed solution (pigtwin estimate --smooth)")
    parser.add_argument("--heading-consider", action="store_true", dest="heading_consider",
                        help="estimator option heading_consider=True (heading and z-gyro bias as Schmidt consider "
                             "states) while tuning and in the held-out evaluation; default off, as pigtwin estimate")
    parser.add_argument("--segment-s", type=float, default=None, dest="segment_s",
                        help="train on segment episodes of this length instead of whole runs")
    parser.add_argument("--popsize", type=int, default=None, help="CMA-ES population (default 4 + 3 ln d)")
    parser.add_argument("--sigma0", type=float, default=0.3, help="CMA-ES initial step in action units")
    parser.add_argument("--seed", type=int, default=1, help="CMA-ES seed")
    parser.add_argument("--family-seed", type=int, default=1, dest="family_seed", help="study seed of a family")
    parser.add_argument("--holdout", default=None, help="comma-separated held-out scenarios / families")
    parser.add_argument("--holdout-seeds", default="101,102,103", dest="holdout_seeds",
                        help="held-out run indices (default 101,102,103)")
    parser.add_argument("--cache-dir", type=Path, default=None, dest="cache_dir", help="run cache folder")


def run(args) -> int:
    from estimator.config import NoiseModel
    from navcore.schema import write_json_atomic
    from scenarios.gym_env import DEFAULT_PARAMS, NoiseTuningEnv
    from scenarios.matched import MIS_SET_PATTERNS, matched_noise_from_meta, mis_set
    from scenarios.tune import (SATURATION_RULE, evaluate_noise, heldout_aggregates, heldout_table, imu_range_check,
                                tune)

    if args.study is not None:
        if args.source:
            raise InputError("give either training sources or --study, not both", field="--study")
        from scenarios.tune_study import load_study, run_study
        load_study(args.study)                       # checked (and every run reference resolved) before any work
        if args.out.exists() and not args.out.is_dir():
            raise InputError("expected a folder for the study's outputs", path=args.out, field="--out")
        rep = run_study(args.study, args.out, adaptive=not args.no_adaptive, cache_dir=args.cache_dir,
                        only=args.study_estimator)
        return 0 if all(e["tuned_vs_handmade"]["all_hold"] for e in rep["estimators"].values()) else 1
    if not args.source:
        raise InputError("give training scenarios / families, or --study", field="source")
    if args.budget is None:
        raise InputError("required without --study", field="--budget")
    if args.budget < 1:
        raise InputError(f"must be >= 1, got {args.budget}", field="--budget")
    if not args.mis_set > 0:
        raise InputError(f"must be > 0, got {args.mis_set}", field="--mis-set")
    if args.mis_set_pattern not in MIS_SET_PATTERNS:
        raise InputError(f"expected one of {', '.join(MIS_SET_PATTERNS)}", field="--mis-set-pattern")
    if args.out.suffix.lower() not in (".yaml", ".yml", ".json"):
        raise InputError("expected a .yaml or .json file name", path=args.out, field="--out")
    seeds = _ints(args.seeds, "--seeds")
    params = tuple(p.strip() for p in args.params.split(",")) if args.params else DEFAULT_PARAMS
    est = {"filter": args.filter, "smooth": bool(args.smooth)}
    if args.heading_consider:
        est["heading_consider"] = True
    common = dict(params=params, log10_range=args.log10_range, estimator=est, family_seed=args.family_seed,
                  cache_dir=args.cache_dir)
    log = print

    # ---- the start model
    probe = NoiseTuningEnv(scenarios=args.source, seeds=seeds, segment_s=None, **common)
    if args.start == "matched":
        log(f"tune: loading {args.source[0]} run {seeds[0]} (simulated on a cache miss)")
        start = matched_noise_from_meta(probe.get_run(0, seeds[0]).logs.meta, update_rate_hz=probe.cfg.update_rate_hz)
    elif args.start == "default":
        start = NoiseModel()
    else:
        start = NoiseModel.from_file(args.start)
    if args.mis_set != 1.0:
        start = mis_set(start, args.mis_set, args.mis_set_pattern, params)
    env = NoiseTuningEnv(scenarios=args.source, seeds=seeds, segment_s=args.segment_s, base_noise=start, **common)
    env._runs = probe._runs
    runs = [(s, i) for s in range(len(env.sources)) for i in seeds]
    for s, i in runs:
        env.get_run(s, i)
    log(f"tune: {len(runs)} training run(s), {len(params)} parameters, start "
        f"{args.start}{f' mis-set x{args.mis_set:g} ({args.mis_set_pattern})' if args.mis_set != 1 else ''}")
    res = tune(env, runs, args.budget, sigma0=args.sigma0, popsize=args.popsize, seed=args.seed, log=log)
    res.noise.to_file(args.out)
    log(f"tune: best objective {res.objective:.4f} (start {res.start_objective:.4f}) after {res.n_evals} "
        f"evaluations in {res.wall_s:.1f} s; wrote {args.out}")
    report = {"sources": list(args.source), "seeds": seeds, "params": list(params), "estimator": est,
              "start": {"kind": args.start, "mis_set": args.mis_set, "pattern": args.mis_set_pattern,
                        "noise": res.start_noise.to_dict()},
              "tuned": {"noise": res.noise.to_dict(), "action": list(res.action),
                        "multipliers_vs_start": {p: getattr(res.noise, p) / getattr(res.start_noise, p)
                                                 for p in params}},
              "objective": res.objective, "start_objective": res.start_objective, "n_evals": res.n_evals,
              "wall_s": res.wall_s, "history": list(res.history)}
    if args.holdout:
        hsrc = [h.strip() for h in args.holdout.split(",") if h.strip()]
        hseeds = _ints(args.holdout_seeds, "--holdout-seeds")
        overlap = [(h, i) for h in hsrc for i in hseeds if h in args.source and i in seeds]
        if overlap:
            raise InputError(f"held-out runs overlap the training runs: {overlap}", field="--holdout")
        henv = NoiseTuningEnv(scenarios=hsrc, seeds=hseeds, segment_s=None,
                              **{**common, "params": DEFAULT_PARAMS})
        hruns = [(s, i) for s in range(len(hsrc)) for i in hseeds]
        log(f"tune: held-out evaluation on {len(hruns)} run(s) (simulated on a cache miss)")
        results = {"before": evaluate_noise(henv, start, hruns), "matched": evaluate_noise(henv, "matched", hruns),
                   "tuned": evaluate_noise(henv, res.noise, hruns)}
        # validity of each held-out run for its IMU, from the logs only (scenarios.tune: SATURATION_RULE)
        checks = [imu_range_check(henv.get_run(s, i).logs) for s, i in hruns]
        valid = [c["valid"] for c in checks]
        table = heldout_table(results, valid)
        agg = heldout_aggregates(results, valid)
        gm = {k: v["geometric_mean_m"] for k, v in agg.items()}
        ratio = gm["tuned"] / gm["matched"]
        worse = sum(t["horizontal_rms_m"] > m["horizontal_rms_m"] for t, m in zip(results["tuned"], results["matched"]))
        report["heldout"] = {"runs": [list(henv.get_run(s, i).label) for s, i in hruns], "results": results,
                             "validity": {"rule": SATURATION_RULE, "valid": valid, "checks": checks},
                             "aggregates": agg, "geometric_mean_m": gm, "table_md": table,
                             "tuned_vs_matched": ratio,
                             "criterion": {"metric": "geometric mean over all held-out runs of the horizontal RMS "
                                                     "error; holds when tuned <= 1.10 x matched",
                                           "tuned_vs_matched": ratio, "holds": bool(ratio <= 1.10),
                                           "median_ratio": agg["tuned"]["median_m"] / agg["matched"]["median_m"],
                                           "mean_valid_ratio": agg["tuned"]["mean_valid_m"] / agg["matched"]["mean_valid_m"],
                                           "tuned_worse_than_matched_runs": int(worse)}}
        log(table)
        if any(v is False for v in valid):
            log("tune: " + ", ".join(f"{r[0]} #{r[1]}" for r, v in zip(report["heldout"]["runs"], valid) if v is False)
                + f": {SATURATION_RULE}; excluded from the arithmetic mean only")
        log(f"tune: held-out geometric-mean RMS: before {gm['before']:.3f} m, matched {gm['matched']:.3f} m, "
            f"tuned {gm['tuned']:.3f} m (tuned/matched {ratio:.3f}; criterion <= 1.10 "
            f"{'holds' if ratio <= 1.10 else 'FAILS'}); tuned worse than matched on {worse} of {len(hruns)} runs")
    rp = args.out.with_name(args.out.stem + ".report.json")
    write_json_atomic(rp, report)
    log(f"tune: wrote {rp}")
    return 0
