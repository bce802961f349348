"""Joint lengths (issue 16): the odometer speed rescaled per pipe joint so that every joint measures its
reference length (pipe tally, given nominal or the run's learned nominal; ``estimator.joints``).

A girth weld is a fixed point of the line; the odometer distance between consecutive welds against the
joint's reference gives the odometer scale and, joint by joint, the distance the wheel lost in a slip
(or gained in an over-read). The row is the odometer's (``v_x^b + (omega x r)_x - v_odo' / (1 + k)``,
same variance, asymmetric gate and re-admission: ``estimator.observations.odometer``) with the
odometer speed of ``estimator.joints.corrected_speed``: divided by 1 + scale (the odometer scale from
the joints, 0 with a learned nominal) and, in a slip joint, the joint's deficit put back where the
wheel read slower than the joint's mean speed: the distance across every joint is its reference. Where it has
rows (every moving epoch between the first and the last tally weld) it replaces the odometer
(``suppresses``); standing still, before the first and after the last weld it has none and the
odometer applies. Without welds it has no rows at all (the run is then the odometer's).

Data: the rescaled speed over the interval ending at each epoch and its validity (time reversal: an
interval quantity, negated, as the odometer's).
"""
from __future__ import annotations

import numpy as np

from . import odometer
from ._util import get, odometer_speed
from .base import Observation

__all__ = ["OBSERVATION", "joint_analysis"]


def joint_analysis(logs, cfg) -> tuple:
    """(weld tally, joint table) of the logs with the configuration's reference (``pipe_tally_m`` /
    ``joint_length_m``, else learned); memoised for the last logs object (the CLI writes the same tables)."""
    from .. import joints, welds

    key = (cfg.pipe_tally_m, cfg.pipe_tally_sigma_m, cfg.joint_length_m)
    memo = getattr(joint_analysis, "_memo", None)
    if memo is not None and memo[0] is logs and memo[1] == key:
        return memo[2]
    w = welds.detect_welds(logs)
    tally = None
    if cfg.pipe_tally_m is not None:
        L = np.asarray(cfg.pipe_tally_m, float)
        s = (np.asarray(cfg.pipe_tally_sigma_m, float) if cfg.pipe_tally_sigma_m is not None
             else np.full(L.shape, joints.TALLY_SIGMA_M))
        tally = {"length_m": L, "sigma_m": s}
    j = joints.joint_table(w, tally=tally, nominal_m=cfg.joint_length_m)
    joint_analysis._memo = (logs, key, (w, j))
    return w, j


def prepare(logs, ctx):
    v, ok = odometer_speed(ctx)
    if get(logs, "odometer") is None or not ok.any():
        return np.zeros(ctx.n_ep), np.zeros(ctx.n_ep, bool)
    _w, jt = joint_analysis(logs, ctx.cfg)
    from ..joints import corrected_speed

    vc, inside = corrected_speed(jt, ctx.t_ep, v)
    # moving epochs only: standing still the odometer (and the ZUPT that replaces it) stay as they are
    moving = np.abs(v) > ctx.cfg.zupt_odo_mps
    return np.ascontiguousarray(vc), ok & inside & moving


OBSERVATION = Observation(
    name="joint_length", slots=("joint_length",), use_field="use_joint_length",
    prepare=prepare, params=odometer.params, candidates=odometer.candidates, predict=odometer.predict,
    jacobian=odometer.jacobian, after_update=odometer.after_update, n_mem=1,
    reverse=("interval", "interval"), reverse_sign=(-1.0, 1.0), suppresses=("odometer",), health_group="odometer",
    noise_fields=("odometer_mps",),
    config_fields=("use_joint_length", "joint_length_m", "pipe_tally_m", "pipe_tally_sigma_m",
                   "odo_gate_sigma", "odo_gate_slip_sigma", "odo_max_reject_s", "odo_readmit_inflation"),
    log_columns={"imu": ("time_s", "dvel_y_mps", "dvel_z_mps", "dtheta_y_rad", "dtheta_z_rad"),
                 "odometer": ("time_s", "odo_distance_m")},
    doc=__doc__.splitlines()[0])
