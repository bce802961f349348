"""Reverse-time processing (the seed ran its logs in both directions) and the forward/reverse
combination.

Time reversal of the strapdown equations: with tau = T - t the pig runs the same path backwards,
so the reversed navigator sees v' = -v, dtheta' = -dtheta, dvel' = +dvel (the increments of the
reversed intervals), the same attitude and position, and an Earth that turns the other way
(omega_ie' = -omega_ie). The closed loop with ``w_sign = -1`` (``stages.reverse_earth_rate``) moves
that Earth-rate difference onto the body increments, and the error model uses the reversed Earth
rate; the gyro bias changes sign (eps' = -eps), the accelerometer bias does not. Each observation
declares how its data reverse (``Observation.reverse`` / ``reverse_sign``: the odometer speed is an
interval quantity and is negated, the body moving backwards; pendulums, ZUPT flags and markers
are instantaneous; the pendulums' gyro rates are odd).

The reverse filter starts from the forward filter's final state and covariance (the end of the
pipe is only known from the forward pass, or from a marker), so the two are not independent;
``combine`` then weights them by their own variances per component (a two-filter combination
that ignores the shared prior and the cross-covariances: its sigma is optimistic by up to
sqrt(2) near the end of the run, where both filters share the same information).
"""
from __future__ import annotations

import numpy as np

from navcore import rotations as rot

from .observations import reverse_data
from .smoother import combine

_FLIP = np.r_[np.ones(3), -np.ones(3), np.ones(3), -np.ones(3), np.ones(3)]


def reverse_inputs(imu, k0, dec, obs):
    """Reversed IMU (samples k0 .. k0 + (n_ep-1) dec, as a stages.ImuInput) and per-epoch
    observations (each observation's declared parity, ``observations.reverse_data``)."""
    from .stages import ImuInput
    t, dth, dvl = imu[:3]
    n_ep = len(obs["t_ep"])
    k1 = k0 + (n_ep - 1) * dec
    idx = np.arange(k1, k0 - 1, -1)               # original sample of reversed sample i
    tr = np.ascontiguousarray(t[k1] - t[idx])
    th = np.empty((len(idx), 3))
    dv = np.empty((len(idx), 3))
    th[1:] = -dth[idx[:-1]]                        # reversed interval i = original row idx[i-1]
    dv[1:] = dvl[idx[:-1]]
    th[0] = -dth[k1]
    dv[0] = dvl[k1]
    data = tuple(reverse_data(o, d) for o, d in zip(obs["layout"].observations, obs["data"]))
    robs = dict(obs, t_ep=tr[::dec].copy(), data=data)
    q_extra = None
    if imu.q_extra is not None:            # the epoch's extra noise covers the interval ending at it
        q_extra = np.zeros_like(imu.q_extra)
        q_extra[1:] = imu.q_extra[::-1][:-1]
    return ImuInput(tr, np.ascontiguousarray(th), np.ascontiguousarray(dv), q_extra), robs


def run_reverse(imu, k0, dec, obs, fw, cfg, P_end):
    """Run the closed-loop filter backwards from the forward filter's final epoch.

    Returns the reverse filter's per-epoch arrays mapped to FORWARD epoch order and sign
    conventions (velocity and gyro bias flipped back)."""
    from .runner import run_filter
    from .stages import InitState
    rimu, robs = reverse_inputs(imu, k0, dec, obs)
    nav_end = fw["nav"][-1]
    b_end = fw["bias"][-1]
    nx = P_end.shape[0]
    flip = np.ones(nx)
    flip[:15] = _FLIP
    P0 = P_end * np.outer(flip, flip)
    bias0 = np.concatenate([-b_end[0:3], b_end[3:6], b_end[6:7]])
    init = InitState(nav_end[0:4].copy(), -nav_end[4:7], nav_end[7:10].copy(), bias0, np.ascontiguousarray(P0))
    rv = run_filter(rimu, init, robs, cfg, 0, dec, w_sign=-1.0, smooth=False)
    nav = rv["nav"][::-1].copy()
    nav[:, 4:7] *= -1
    bias = rv["bias"][::-1].copy()
    bias[:, 0:3] *= -1
    return {"nav": nav, "bias": bias, "dP": rv["dP"][::-1].copy(), "nrm": rv["nrm"][::-1].copy(),
            "flag": rv["flag"][::-1].copy()}


def combine_solutions(nav_f, bias_f, var_f, nav_r, bias_r, var_r):
    """Per-component inverse-variance combination of two nav histories (error-state variances)."""
    nav = nav_f.copy()
    bias = bias_f.copy()
    # attitude: the reverse attitude relative to the forward one, as a rotation vector
    # (C_r = R(d) C_f), weighted towards the reverse by var_f / (var_f + var_r)
    d = rot.rotvec_from_quat(rot.quat_multiply(nav_r[:, 0:4], rot.quat_conj(nav_f[:, 0:4])))
    w = var_f[:, 0:3] / (var_f[:, 0:3] + var_r[:, 0:3])
    nav[:, 0:4] = rot.quat_normalize(rot.quat_multiply(rot.quat_from_rotvec(w * d), nav_f[:, 0:4]))
    nav[:, 4:10], var_v = combine(nav_f[:, 4:10], var_f[:, 3:9], nav_r[:, 4:10], var_r[:, 3:9])
    bias[:, 0:6], var_b = combine(bias_f[:, 0:6], var_f[:, 9:15], bias_r[:, 0:6], var_r[:, 9:15])
    var = var_f.copy()
    var[:, 0:3] = var_f[:, 0:3] * var_r[:, 0:3] / (var_f[:, 0:3] + var_r[:, 0:3])
    var[:, 3:9] = var_v
    var[:, 9:15] = var_b
    return nav, bias, var


def run_reverse_and_combine(imu, k0, dec, obs, fw, cfg):
    """(combined table, reverse table, note) for ``runner.estimate``."""
    from .runner import solution_table
    P_end = fw.get("P_end")
    if P_end is None:
        P_end = np.diag(fw["dP"][-1])
    rv = run_reverse(imu, k0, dec, obs, fw, cfg, P_end)
    rtab = solution_table(fw["t_ep"], rv["nav"], rv["bias"], rv["dP"])
    nav, bias, var = combine_solutions(fw["nav"], fw["bias"], fw["dP"], rv["nav"], rv["bias"], rv["dP"])
    ctab = solution_table(fw["t_ep"], nav, bias, var)
    note = ("forward and reverse filters combined per component by inverse variance (shared end state: "
            "combined sigma optimistic by up to sqrt(2))")
    return ctab, rtab, note
