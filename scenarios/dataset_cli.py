"""``pigtwin dataset FAMILY --runs N --out DIR [--seed S] [--workers K | --scheduler ADDRESS]``.

Draws N runs from a scenario family (scenarios/families/<name>.yaml or a path), simulates each
(twin + sensor models) into DIR/runs/<id>/ with its labels, and writes DIR/manifest.parquet and
the dataset card DIR/README.md (see scenarios/dataset.py). Rerunning the same command resumes:
finished runs whose checksums verify are skipped. Exit 0 when every run completed, 1 when some
failed (they are listed in the manifest with their error), 130 on Ctrl-C (the folder is resumable).
"""
from __future__ import annotations

import sys
from pathlib import Path


MAX_RUNS = 1_000_000


def add_arguments(parser) -> None:
    parser.add_argument("family", help="family id (scenarios/families) or a family YAML path")
    parser.add_argument("--runs", type=int, required=True, help="number of runs")
    parser.add_argument("--out", type=Path, required=True, help="dataset folder")
    parser.add_argument("--seed", type=int, default=0, help="study seed S (run i is the same for the same S)")
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, help="local worker processes (default: number of cores)")
    g.add_argument("--scheduler", default=None,
                   help="Dask scheduler address (tcp://host:8786): run the tasks on a dask.distributed cluster")
    parser.add_argument("--timeout", type=float, default=1800.0,
                        help="seconds before a hung run is killed and retried (local pool; default 1800)")
    parser.add_argument("--retries", type=int, default=1, help="retries of a failed run (default 1)")
    parser.add_argument("--max-time", type=float, default=None, dest="max_time",
                        help="cap each run's simulated time [s] (quick looks)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from navcore.errors import InputError
    from scenarios.dataset import build_dataset

    if args.workers is not None and args.workers < 0:
        raise InputError(f"must be >= 0, got {args.workers}", field="--workers")
    if args.retries < 0:
        raise InputError(f"must be >= 0, got {args.retries}", field="--retries")
    if args.seed < 0:
        raise InputError(f"must be >= 0, got {args.seed}", field="--seed")
    if not (args.timeout > 0 and args.timeout < float("inf")):
        raise InputError(f"must be > 0, got {args.timeout}", field="--timeout")
    from navcore.schema import check_out_dir
    from scenarios.simulate_cli import check_max_time, check_seed

    check_seed(args.seed)
    check_max_time(args.max_time)
    if not 1 <= args.runs <= MAX_RUNS:
        raise InputError(f"must be in 1..{MAX_RUNS}, got {args.runs}", field="--runs")
    check_out_dir(args.out)
    from scenarios.execution import run_with_scheduler

    return run_with_scheduler(args.scheduler, lambda scheduler: _run(args, scheduler))


def _run(args, scheduler) -> int:
    from scenarios.dataset import build_dataset
    res = build_dataset(args.family, args.runs, args.out, seed=args.seed, workers=args.workers,
                        scheduler=scheduler, timeout_s=args.timeout, retries=args.retries,
                        progress=(not args.no_progress) and sys.stderr.isatty(), max_time_s=args.max_time)
    print(f"{args.out}: {res['ok']} of {res['runs']} runs complete ({res['skipped']} already done, "
          f"{res['computed']} computed in {res['wall_s']:.0f} s), {res['failed']} failed, "
          f"{res['labels_ok']} with verified labels; wrote {res['manifest']} and {args.out}/README.md")
    return 0 if res["failed"] == 0 and res["missing"] == 0 else 1
