"""Odometer speed: ``v_x^b + (omega x r)_x - v_odo / (1 + k)`` (the seed's first observation).

The wheel measures the body velocity at its contact point, ``v_b + omega_b x r`` (r: IMU ->
contact point lever arm, body axes; omega: the epoch's mean compensated rate). With the
optional 16th state (odometer scale error dk), ``v_odo = (1 + dk) v_x^b``. Robust: the gate is
asymmetric (``-odo_gate_sigma`` .. ``+odo_gate_slip_sigma``: a slipping wheel reads slow), and
after ``odo_max_reject_s`` of continuous rejection the filter, not the wheel, is taken to be off:
the odometer is then accepted again with its variance inflated ``odo_readmit_inflation`` times.

Data: speed over the interval ending at each epoch (from the cumulative distance) and its
validity; time reversal: an interval quantity, negated (the body moves backwards).
"""
from __future__ import annotations

from collections import namedtuple

import numba

from ._util import add_row, odometer_speed
from .base import Observation
from navcore.jit import jit

OdometerPar = namedtuple("OdometerPar", "var gate_lo gate_hi max_reject_s readmit_inflation lever_y lever_z")

MEM_REJECTED_S = 0       # w.mem[mem0]: seconds of rejection (reset when used; leaky while another observation is rejected)


def prepare(logs, ctx):
    return odometer_speed(ctx)


def params(cfg, ctx):
    lever = ctx.cache.get("lever_arm", (0.0, 0.0, 0.0))
    s = cfg.noise.odometer_mps
    return OdometerPar(s * s, -cfg.odo_gate_sigma, cfg.odo_gate_slip_sigma, cfg.odo_max_reject_s,
                       cfg.odo_readmit_inflation, float(lever[1]), float(lever[2]))


@jit
def candidates(ep, w, data, par, slot0, aux0, mem0, m):
    odo_v, odo_ok = data
    if not odo_ok[ep]:
        return m
    C, v, dt_ep = w.C_nb, w.sum_v_dt, w.sum_dt[0]
    vb0 = (C[0, 0] * v[0] + C[1, 0] * v[1] + C[2, 0] * v[2]) / dt_ep
    # wheel contact point: v_b + omega_b x r (in reverse time v and omega both change sign)
    wxr = (w.sum_dtheta_b[1] * par.lever_z - w.sum_dtheta_b[2] * par.lever_y) / dt_ep
    z = vb0 + wxr - odo_v[ep] / (1.0 + w.k_odo[0])
    if w.mem[mem0 + MEM_REJECTED_S] > par.max_reject_s:
        # rejected for too long: re-admit with inflated variance (divergence guard)
        return add_row(w, m, slot0, z, par.var * par.readmit_inflation, -1e300, 1e300)
    return add_row(w, m, slot0, z, par.var, par.gate_lo, par.gate_hi)


@jit
def predict(w, slot0, aux0):
    """v_x^b(C_nb, v_n) - (1 + dk) v_x^b(C_true, v_true)."""
    dk = w.xs[15] if w.xs.shape[0] > 15 else 0.0      # before the bindings: no refcount ops left (see stages)
    C, v, Ct, vt = w.C_nb, w.v_n, w.C_true, w.v_true
    bc0 = C[0, 0] * v[0] + C[1, 0] * v[1] + C[2, 0] * v[2]
    bt0 = Ct[0, 0] * vt[0] + Ct[1, 0] * vt[1] + Ct[2, 0] * vt[2]
    w.hv[slot0] = bc0 - (1.0 + dk) * bt0


@jit
def body_velocity_rows(w, slot0, axis0, n_axes):
    """Rows of v_b(computed) - v_b(true) for body axes axis0.. (shared with the NHC):
    v_b(true) = C^T (I - [psi x]) (v - dv)  ->  H = [C^T (-[v x]) | C^T] on (psi, dv)."""
    w_C_nb = w.C_nb
    w_H = w.H
    w_v_n = w.v_n
    C, v, H = w_C_nb, w_v_n, w_H
    vx, vy, vz = v[0], v[1], v[2]
    for k in range(n_axes):
        r = axis0 + k
        row = slot0 + k
        c0, c1, c2 = C[0, r], C[1, r], C[2, r]   # row r of C^T
        H[row, 0] = c1 * (-vz) + c2 * vy
        H[row, 1] = c0 * vz + c2 * (-vx)
        H[row, 2] = c0 * (-vy) + c1 * vx
        H[row, 3] = c0
        H[row, 4] = c1
        H[row, 5] = c2


@jit
def jacobian(w, slot0, aux0):
    body_velocity_rows(w, slot0, 0, 1)
    if w.H.shape[1] > 15:
        C, v = w.C_nb, w.v_n
        w.H[slot0, 15] = -(C[0, 0] * v[0] + C[1, 0] * v[1] + C[2, 0] * v[2])


@jit
def after_update(ep, w, out, par, slot0, mem0):
    f = out.flag[ep, slot0]
    if f == 2:
        w.mem[mem0 + MEM_REJECTED_S] += w.sum_dt[0]
    elif f == 1:
        # a used row resets the count, unless another observation is in a rejection spell too (the filter,
        # not the wheel, is then the suspect): then it only leaks, as stages.rejection_timers, so a wheel
        # rejected most of the time while the NHC is also rejected is re-admitted (bends-v1's 45 deg drop);
        # a slipping wheel alone keeps the reset (hilly-10km's friction zones are not followed)
        others = False
        for sl in range(w.rej_s.shape[0]):
            if sl != slot0 and w.rej_s[sl] > 0.0:
                others = True
        if others:
            w.mem[mem0 + MEM_REJECTED_S] = max(0.0, w.mem[mem0 + MEM_REJECTED_S] - w.sum_dt[0])
        else:
            w.mem[mem0 + MEM_REJECTED_S] = 0.0


OBSERVATION = Observation(
    name="odometer", slots=("odometer",), use_field="use_odometer",
    prepare=prepare, params=params, candidates=candidates, predict=predict, jacobian=jacobian,
    after_update=after_update, n_mem=1,
    reverse=("interval", "interval"), reverse_sign=(-1.0, 1.0),
    noise_fields=("odometer_mps",), tunable=("odometer_mps",),
    config_fields=("odo_gate_sigma", "odo_gate_slip_sigma", "odo_max_reject_s", "odo_readmit_inflation",
                   "odo_lever_arm_m", "estimate_odo_scale"),
    log_columns={"odometer": ("time_s", "odo_distance_m")},
    doc=__doc__.splitlines()[0])
