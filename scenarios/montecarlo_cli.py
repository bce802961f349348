"""``pigtwin montecarlo SCENARIO --runs N --out DIR [--vary noise|pipeline|all] [--seed S]
[--workers K | --scheduler ADDRESS]``: Monte-Carlo accuracy study (see scenarios/montecarlo.py).

SCENARIO is a library scenario id or YAML path; with ``--vary pipeline|all`` it may also be a
scenario family (each run then draws its own pipeline). Writes DIR/scores.parquet,
DIR/error_vs_distance.parquet, DIR/statistics.json, DIR/summary.md, DIR/plots/*.png and prints the
summary table. Rerunning resumes (finished runs are skipped). Exit 0 when every run completed,
1 when some failed (listed in DIR/failures.json and statistics.json).
"""
from __future__ import annotations

import sys
from pathlib import Path


def add_arguments(parser) -> None:
    parser.add_argument("scenario", help="scenario id / YAML path (or a family for --vary pipeline|all)")
    parser.add_argument("--runs", type=int, required=True, help="number of runs")
    parser.add_argument("--out", type=Path, required=True, help="study folder")
    parser.add_argument("--vary", choices=("noise", "pipeline", "all"), default="noise",
                        help="noise: one physics truth, sensor errors re-drawn (default); pipeline: physics "
                             "re-simulated per run, sensor draw fixed; all: both")
    parser.add_argument("--seed", type=int, default=None, help="study seed (default: the scenario's seed)")
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, help="local worker processes (default: number of cores)")
    g.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:8786)")
    parser.add_argument("--timeout", type=float, default=1800.0,
                        help="seconds before a hung run is killed and retried (local pool; default 1800)")
    parser.add_argument("--retries", type=int, default=1, help="retries of a failed run (default 1)")
    parser.add_argument("--keep-logs", action="store_true", help="keep each run's Parquet logs (large)")
    parser.add_argument("--no-plots", action="store_true", help="skip the plots")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from navcore.errors import InputError
    from scenarios.montecarlo import run_montecarlo, summary_table

    if args.workers is not None and args.workers < 0:
        raise InputError(f"must be >= 0, got {args.workers}", field="--workers")
    if args.retries < 0:
        raise InputError(f"must be >= 0, got {args.retries}", field="--retries")
    if args.seed is not None and args.seed < 0:
        raise InputError(f"must be >= 0, got {args.seed}", field="--seed")
    if not (args.timeout > 0 and args.timeout < float("inf")):
        raise InputError(f"must be > 0, got {args.timeout}", field="--timeout")
    from navcore.schema import check_out_dir
    from scenarios.simulate_cli import check_seed

    check_seed(args.seed)
    if not 1 <= args.runs <= 1_000_000:
        raise InputError(f"must be in 1..1000000, got {args.runs}", field="--runs")
    check_out_dir(args.out)
    from scenarios.execution import run_with_scheduler

    return run_with_scheduler(args.scheduler, lambda scheduler: _run(args, scheduler))


def _run(args, scheduler) -> int:
    from scenarios.montecarlo import run_montecarlo, summary_table

    st = run_montecarlo(args.scenario, args.runs, args.out, vary=args.vary, seed=args.seed, workers=args.workers,
                        scheduler=scheduler, timeout_s=args.timeout, retries=args.retries,
                        progress=(not args.no_progress) and sys.stderr.isatty(), keep_logs=args.keep_logs,
                        plots=not args.no_plots)
    print(summary_table(st))
    print(f"wrote {args.out}/statistics.json, scores.parquet, error_vs_distance.parquet, summary.md"
          + ("" if args.no_plots else ", plots/"))
    return 0 if not st.get("failed") and not st.get("n_missing") else 1
