"""Adding an observation is one file: this one. A toy height pseudo-measurement ("the line's
profile is known to 5 cm": h - h_profile), declared here and nowhere else, reaches the filter
through the registry; no other module is edited (docs/adding-an-observation.md walks through it).
"""
from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np

from estimator import observations
from estimator.observations import Observation
from estimator.runner import estimate

from test_filters_common import matched_config, nav_errors, synth_logs

HeightPar = namedtuple("HeightPar", "var gate")
SIGMA_M = 0.05


def prepare(logs, ctx):
    """Per-epoch (profile height, valid) from the logs' 'profile' table (time_s, height_m)."""
    prof = logs.profile
    t_ep = ctx.t_ep
    ok = (t_ep >= prof["time_s"][0]) & (t_ep <= prof["time_s"][-1])
    return np.interp(t_ep, prof["time_s"], prof["height_m"]), ok


def params(cfg, ctx):
    return HeightPar(SIGMA_M ** 2, cfg.gate_sigma)


@numba.njit(cache=True)
def candidates(ep, w, data, par, slot0, aux0, mem0, m):
    h_ref, ok = data
    if not ok[ep]:
        return m
    w.row_slot[m] = slot0
    w.row_z[m] = w.llh[2] - h_ref[ep]          # computed minus measured
    w.row_r[m] = par.var
    w.row_lo[m] = -par.gate
    w.row_hi[m] = par.gate
    return m + 1


@numba.njit(cache=True)
def predict(w, slot0, aux0):
    w.hv[slot0] = w.xs[8]                       # the height error dh


@numba.njit(cache=True)
def jacobian(w, slot0, aux0):
    w.H[slot0, 8] = 1.0


HEIGHT = Observation(name="height_profile", slots=("height_profile",), prepare=prepare, params=params,
                     candidates=candidates, predict=predict, jacobian=jacobian,
                     reverse=("instant", "instant"), reverse_sign=(1.0, 1.0),
                     log_columns={"profile": ("time_s", "height_m")}, doc="known line profile")


def test_a_toy_observation_in_one_file_is_used_by_both_filters():
    logs, init, truth, _ = synth_logs(21)
    # a surveyed profile at every IMU sample (the truth plus its 5 cm survey error), as a table of the
    # logs that only this module reads
    rng = np.random.default_rng(3)
    logs.profile = {"time_s": truth["time_s"], "height_m": truth["height_m"] + rng.normal(0, SIGMA_M, len(truth["time_s"]))}
    # make the height channel matter: no NHC (its vertical row holds the height), loose pendulums
    cfg = matched_config(smooth=False, use_nhc=False, use_pendulum=False)
    with_toy = observations.registry() + (HEIGHT,)
    for filt in ("ukf", "ekf"):
        c = cfg.replace(filter=filt)
        base = estimate(logs, init, c, unaided=False)
        toy = estimate(logs, init, c, unaided=False, observations=with_toy)
        inn = toy.innovations["height_profile"]
        assert "height_profile" not in base.innovations
        n_used = int(inn["used"].sum())
        assert n_used > 0.9 * len(inn["time_s"]) - 10
        nis = inn["nis"][inn["used"][:, 0], 0]
        assert 0.3 < float(np.mean(nis.astype(float) ** 2)) < 3.0        # consistent innovations
        e0, s0 = nav_errors(base.filter_table, truth)
        e1, s1 = nav_errors(toy.filter_table, truth)
        up0, up1 = np.sqrt(np.mean(e0[:, 2] ** 2)), np.sqrt(np.mean(e1[:, 2] ** 2))
        print(f"{filt}: vertical RMS {up0:.3f} m without, {up1:.3f} m with the toy observation "
              f"({n_used} updates); sigma_u {np.median(s0[:, 2]):.3f} -> {np.median(s1[:, 2]):.3f} m")
        assert up1 < 0.6 * up0 and up1 < 3 * SIGMA_M
        assert np.median(s1[:, 2]) < np.median(s0[:, 2])


def test_register_adds_it_everywhere():
    observations.register(HEIGHT)
    try:
        from estimator.runner import observation_groups
        assert "height_profile" in observation_groups()
        assert observations.layout().slot_names[-1] == "height_profile"
    finally:
        observations.unregister("height_profile")
    assert "height_profile" not in observations.layout().names
