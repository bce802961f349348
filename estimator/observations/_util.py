"""Small helpers shared by the observation modules' Python side."""
from __future__ import annotations

import numba
import numpy as np
from navcore.jit import jit


def get(obj, name):
    """``obj[name]`` or ``obj.name`` (logs may be a dict, a namespace or ``estimator.io.Logs``)."""
    if obj is None:
        return None
    if isinstance(obj, dict):
        return obj.get(name)
    return getattr(obj, name, None)


def interp_ok(t_src, y, t):
    """Linear interpolation of y(t_src) at t with a validity mask (inside the source span)."""
    if t_src is None or len(t_src) < 2:
        return np.zeros_like(t), np.zeros(len(t), bool)
    ok = (t >= t_src[0]) & (t <= t_src[-1])
    return np.interp(t, t_src, y), ok


def odometer_speed(ctx):
    """(speed over the interval ending at each epoch [m/s], valid) from the odometer distance."""
    if "odometer_speed" not in ctx.cache:
        odo = get(ctx.logs, "odometer")
        n_ep = ctx.n_ep
        if odo is not None and len(odo["time_s"]) >= 2:
            t_ep = ctx.t_ep
            d, ok = interp_ok(np.asarray(odo["time_s"], float), np.asarray(odo["odo_distance_m"], float), t_ep)
            v = np.zeros(n_ep)
            v[1:] = np.diff(d) / np.diff(t_ep)
            okv = np.zeros(n_ep, bool)
            okv[1:] = ok[1:] & ok[:-1]
        else:
            v, okv = np.zeros(n_ep), np.zeros(n_ep, bool)
        ctx.cache["odometer_speed"] = (v, okv)
    return ctx.cache["odometer_speed"]


@jit
def add_row(w, m, slot, z, r, lo, hi):
    """Append candidate row m of an epoch (slot, innovation reference z, variance r, gate [lo, hi]
    in normalised-innovation units); returns m + 1."""
    w.row_slot[m] = slot
    w.row_z[m] = z
    w.row_r[m] = r
    w.row_lo[m] = lo
    w.row_hi[m] = hi
    return m + 1
