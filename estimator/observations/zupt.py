"""Zero-velocity update while the pig stands still: ``v_n = 0`` (three rows, ENU).

Stationary epochs: the IMU quiet (gyro and accelerometer standard deviations over
``zupt_window_s`` below ``zupt_gyro_radps`` / ``zupt_accel_mps2``) and, when an odometer exists,
the wheel not moving over the window (``zupt_odo_mps``). While it applies it replaces the
odometer and the NHC (``suppresses``). Unlike the NHC and the pendulums it is never re-admitted
after a long rejection: standing still is the detector's hypothesis, and a frozen odometer on a
pig gliding at constant speed looks like it. Time reversal: an instantaneous flag.
"""
from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np

from ._util import add_row, get, odometer_speed
from .base import Observation
from navcore.jit import jit

ZuptPar = namedtuple("ZuptPar", "var gate")


def detect_stationary(logs, ctx) -> np.ndarray:
    """ZUPT flags per epoch (IMU quiet and, with an odometer, the wheel still)."""
    cfg, t = ctx.cfg, ctx.t
    imu = get(logs, "imu")
    g = np.stack([imu[f"gyro_{a}_radps"] for a in "xyz"], axis=1)
    f = np.stack([imu[f"accel_{a}_mps2"] for a in "xyz"], axis=1)
    rate = 1.0 / np.median(np.diff(t))
    win = max(3, int(round(cfg.zupt_window_s * rate)))

    def rolling_std(x):
        c1 = np.cumsum(np.vstack([np.zeros((1, 3)), x]), axis=0)
        c2 = np.cumsum(np.vstack([np.zeros((1, 3)), x * x]), axis=0)
        n = len(x)
        i1 = np.clip(np.arange(n) + win // 2 + 1, 0, n)
        i0 = np.clip(np.arange(n) - win // 2, 0, n)
        cnt = (i1 - i0)[:, None]
        m = (c1[i1] - c1[i0]) / cnt
        var = (c2[i1] - c2[i0]) / cnt - m * m
        return np.sqrt(np.maximum(var, 0).sum(axis=1))

    k = ctx.k0 + ctx.dec * np.arange(ctx.n_ep)
    quiet = (rolling_std(g)[k] < cfg.zupt_gyro_radps) & (rolling_std(f)[k] < cfg.zupt_accel_mps2)
    odo_v, odo_ok = odometer_speed(ctx)
    if np.any(odo_ok):
        nwin = max(1, int(round(cfg.zupt_window_s * cfg.update_rate_hz / 2)))
        sp = np.where(odo_ok, np.abs(odo_v), np.inf)
        pad = np.concatenate([np.full(nwin, np.inf), sp, np.full(nwin, np.inf)])
        mx = np.lib.stride_tricks.sliding_window_view(pad, 2 * nwin + 1).max(axis=1)
        quiet &= mx < cfg.zupt_odo_mps
    quiet[0] = False
    return quiet


def prepare(logs, ctx):
    return (detect_stationary(logs, ctx),)


def params(cfg, ctx):
    s = cfg.noise.zupt_mps
    return ZuptPar(s * s, cfg.gate_sigma)


@jit
def candidates(ep, w, data, par, slot0, aux0, mem0, m):
    (still,) = data
    if not still[ep]:
        return m
    v = w.v_n
    for i in range(3):
        m = add_row(w, m, slot0 + i, v[i], par.var, -par.gate, par.gate)
    return m


@jit
def predict(w, slot0, aux0):
    w_hv = w.hv
    w_xs = w.xs
    for i in range(3):
        w_hv[slot0 + i] = w_xs[3 + i]


@jit
def jacobian(w, slot0, aux0):
    w_H = w.H
    for i in range(3):
        w_H[slot0 + i, 3 + i] = 1.0


OBSERVATION = Observation(
    # never re-admitted: a standstill is a hypothesis of the detector; rejected for long, the hypothesis
    # (a frozen odometer, a quiet IMU at constant speed), not the filter, is wrong
    readmit=False,
    name="zupt", slots=("zupt_e", "zupt_n", "zupt_u"), use_field="use_zupt",
    prepare=prepare, params=params, candidates=candidates, predict=predict, jacobian=jacobian,
    reverse=("instant",), reverse_sign=(1.0,), suppresses=("odometer", "nhc"),
    noise_fields=("zupt_mps",),
    config_fields=("gate_sigma", "zupt_window_s", "zupt_gyro_radps", "zupt_accel_mps2", "zupt_odo_mps"),
    log_columns={"imu": ("gyro_x_radps", "gyro_y_radps", "gyro_z_radps", "accel_x_mps2", "accel_y_mps2",
                         "accel_z_mps2")},
    doc=__doc__.splitlines()[0])
