"""Progress bars for the long steps (tqdm on stderr): shown only on a terminal and without ``--no-progress``.

``enabled(no_progress)`` is the one rule; ``Steps`` is a bar over the named stages of one job (for a step
that runs as one compiled call, such as the filter loop, the bar says which stage is running).
"""
from __future__ import annotations

import sys


def enabled(no_progress: bool = False, stream=None) -> bool:
    """Whether to draw progress bars: not with ``--no-progress`` and not when stderr is not a terminal."""
    stream = stream if stream is not None else sys.stderr
    if no_progress:
        return False
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Steps:
    """``with Steps(["load", "filter"], "estimate", show) as st: st.step("load") ...``."""

    def __init__(self, names, desc: str, show: bool):
        self.names = list(names)
        self.desc = desc
        self.bar = None
        if show:
            from tqdm import tqdm

            self.bar = tqdm(total=len(self.names), desc=desc, unit="step", file=sys.stderr, leave=False,
                            bar_format="{desc}: {n_fmt}/{total_fmt} |{bar}| {elapsed} {postfix}")
        self.done = 0

    def step(self, name: str) -> None:
        """Stage ``name`` starts (the previous one is counted as done)."""
        if self.bar is None:
            return
        if self.done:
            self.bar.update(1)
        self.done += 1
        self.bar.set_postfix_str(name, refresh=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            if self.done:
                self.bar.update(1)
            self.bar.close()
        return False
