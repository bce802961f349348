"""Surveyed position fixes (above-ground markers, launcher, receiver): ``llh - llh_marker``.

Each fix is applied at the epoch nearest to the time the pig passed it, with the survey sigmas
(horizontal, vertical) as its noise; its gate is ``marker_gate_sigma`` (off by default: an
overconfident filter would reject the fix it needs). A fix also updates the Schmidt consider
states (heading, z-gyro bias) in its epoch (``releases_consider``). Not used in the filter when
``marker_adjust`` applies the fixes as a closure adjustment instead. Time reversal: instantaneous.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from navcore.nbgeo import radii_nb

from ._util import add_row, get
from .base import Observation
from navcore.jit import jit

MarkerPar = namedtuple("MarkerPar", "gate")


def prepare(logs, ctx):
    n_ep = ctx.n_ep
    t_ep = ctx.t_ep
    mark = np.zeros((n_ep, 3))
    msig = np.ones((n_ep, 3))
    mok = np.zeros(n_ep, bool)
    mk = get(logs, "markers")
    if mk is not None and len(mk["time_s"]):
        for i in range(len(mk["time_s"])):
            ts = float(mk["time_s"][i])
            if ts < t_ep[0] or ts > t_ep[-1]:
                continue
            j = int(np.clip(np.searchsorted(t_ep, ts), 1, n_ep - 1))
            if abs(t_ep[j - 1] - ts) < abs(t_ep[j] - ts) and j > 1:
                j -= 1
            mark[j] = [mk["lat_rad"][i], mk["lon_rad"][i], mk["height_m"][i]]
            msig[j] = [mk["sigma_h_m"][i], mk["sigma_h_m"][i], mk["sigma_v_m"][i]]
            mok[j] = True
    return mark, msig, mok


def params(cfg, ctx):
    return MarkerPar(cfg.marker_gate_sigma)


def enabled(cfg) -> bool:
    return bool(cfg.use_markers and not cfg.marker_adjust)


@jit
def candidates(ep, w, data, par, slot0, aux0, mem0, m):
    mark, sig, ok = data
    if not ok[ep]:
        return m
    llh = w.llh
    mr, nr = radii_nb(llh[0])
    r = ((sig[ep, 0] / (mr + llh[2])) ** 2, (sig[ep, 1] / ((nr + llh[2]) * math.cos(llh[0]))) ** 2, sig[ep, 2] ** 2)
    for i in range(3):
        m = add_row(w, m, slot0 + i, llh[i] - mark[ep, i], r[i], -par.gate, par.gate)
    return m


@jit
def predict(w, slot0, aux0):
    w_hv = w.hv
    w_xs = w.xs
    for i in range(3):
        w_hv[slot0 + i] = w_xs[6 + i]


@jit
def jacobian(w, slot0, aux0):
    w_H = w.H
    for i in range(3):
        w_H[slot0 + i, 6 + i] = 1.0


OBSERVATION = Observation(
    name="markers", slots=("marker_lat", "marker_lon", "marker_h"), use_field="use_markers",
    prepare=prepare, params=params, candidates=candidates, predict=predict, jacobian=jacobian,
    reverse=("instant", "instant", "instant"), reverse_sign=(1.0, 1.0, 1.0), releases_consider=True, enabled_fn=enabled,
    config_fields=("marker_gate_sigma", "marker_adjust"),
    log_columns={"markers": ("time_s", "lat_rad", "lon_rad", "height_m", "sigma_h_m", "sigma_v_m")},
    doc=__doc__.splitlines()[0])
