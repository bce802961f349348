"""The ``pigtwin`` command line.

Each subcommand lives in the package that owns it and is imported lazily (so ``pigtwin estimate``
never loads pybullet). A subcommand module provides ``add_arguments(parser)`` and ``run(args) -> int``.
Any ``navcore.errors.InputError`` becomes a one-line ``pigtwin: error: ...`` on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from navcore.errors import InputError

# (command words, module, one-line help)
SUBCOMMANDS: list[tuple[tuple[str, ...], str, str]] = [
    (("pipeline", "build"), "twin.pipeline_cli", "build mesh, URDF, centreline and labels from a centreline spec"),
    (("simulate",), "scenarios.simulate_cli", "run the physics twin and the sensor models for a scenario"),
    (("estimate",), "estimator.cli", "estimate the navigation solution from logs"),
    (("score",), "scenarios.score_cli", "score a run folder against its truth"),
    (("run",), "scenarios.run_cli", "simulate, estimate and score a scenario end to end"),
    (("scenarios",), "scenarios.list_cli", "list the built-in scenarios"),
    (("dataset",), "scenarios.dataset_cli", "generate a labelled dataset from a scenario family"),
    (("montecarlo",), "scenarios.montecarlo_cli", "Monte-Carlo accuracy study"),
    (("tune",), "scenarios.tune_cli", "tune the filter's noise parameters"),
    (("study", "generalisation"), "scenarios.study_generalisation",
     "generalisation study: estimator vs dead reckoning over latitude, heading, speed, IMU grade, pipeline"),
]


def _available():
    for words, mod, helptext in SUBCOMMANDS:
        spec = importlib.util.find_spec(mod.rsplit(".", 1)[0])
        if spec is None:
            continue
        try:
            if importlib.util.find_spec(mod) is None:
                continue
        except ModuleNotFoundError:
            continue
        yield words, mod, helptext


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse's own convention too)
        message = "".join(c if c.isprintable() else repr(c)[1:-1] for c in " ".join(str(message).split()))
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pigtwin", description="pigtwin: pipeline-pig digital twin and estimator")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    groups: dict[str, argparse._SubParsersAction] = {}
    for words, mod, helptext in _available():
        if len(words) == 1:
            p = sub.add_parser(words[0], help=helptext, description=helptext)
        else:
            if words[0] not in groups:
                g = sub.add_parser(words[0], help=f"{words[0]} commands")
                groups[words[0]] = g.add_subparsers(dest="subcommand", metavar="SUBCOMMAND", parser_class=_Parser)
            p = groups[words[0]].add_parser(words[1], help=helptext, description=helptext)
        p.set_defaults(_module=mod)
        importlib.import_module(mod).add_arguments(p)
    return parser


def _on_sigterm(signum, frame):
    raise SystemExit(128 + signum)       # unwinds: finally blocks remove temp files


def main(argv=None) -> int:
    import signal

    try:
        if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
            signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:                   # not the main thread
        pass
    parser = build_parser()
    args = parser.parse_args(argv)
    mod = getattr(args, "_module", None)
    if mod is None:
        parser.print_help()
        return 2
    try:
        rc = importlib.import_module(mod).run(args)
    except InputError as e:
        text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(e))
        print(f"pigtwin: error: {text}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `pigtwin scenarios | head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("pigtwin: interrupted", file=sys.stderr)
        return 130
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
