"""``import_pybullet()``: import pybullet without its "pybullet build time: ..." banner.

pybullet's C module prints the banner (on stderr) when it is first imported; it would land in the
middle of pigtwin's console output and progress bars. The import runs with file descriptors 1 and 2
pointed at /dev/null and C's stdio flushed before they are restored (an import error is still raised
as a Python exception).
"""
from __future__ import annotations

import os
import sys


def _fflush_c() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:       # no libc symbol table (exotic platforms): the banner may show, nothing worse
        pass


def import_pybullet():
    """The pybullet module, imported once with its banner suppressed."""
    mod = sys.modules.get("pybullet")
    if mod is not None:
        return mod
    for f in (sys.stdout, sys.stderr):
        try:
            f.flush()
        except Exception:
            pass
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:         # no fd 1/2 (embedded interpreters)
        import pybullet
        return pybullet
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            import pybullet
            _fflush_c()
        finally:
            os.close(devnull)
    finally:
        for fd, s in zip((1, 2), saved):
            os.dup2(s, fd)
            os.close(s)
    return pybullet
