"""The closed loop's compiled stages, shared by every observation set (numba, no allocation).

The epoch loop itself is ``estimator/loop_template.py`` (one readable function, instantiated per
observation set and filter by ``estimator.kernels``). Per IMU sample it calls ``imu_sample``
(bias compensation, time reversal, mechanization, epoch sums); every ``dec`` samples (an *epoch*,
100 Hz by default) it runs, in order:

    epoch_model       F, G at the navigator's state, Phi, Gam, process noise
    predict_ukf / predict_ekf
    smoother_propagate, smoother_open_node        (when smoothing)
    build_rows        the candidate rows of every observation      (generated dispatch)
    ukf_update / ekf_update (+ smoother sums)     UKF: observations at sigma points (generated)
    after_update      per-observation bookkeeping (odometer rejection timer)   (generated)
    smoother_close_node, feedback, store

All stages read and write one work record (``Work``, a numba structref of arrays allocated once
by ``make_work``, passed by reference); settings come as named records (``LoopPar``, and one
parameter record per observation). Frames (docs/conventions.md): ``C_nb`` with ``v_n = C_nb @ v_b``, ENU; ``f_b``,
``dtheta_b``, ``dvel_b`` body-frame (x forward, y left, z up); ``q_nb`` scalar-last.

Reference counts (speed). Reading a record field (``w.P``) takes a reference to its array: numba
emits an out-of-line atomic NRT_incref / NRT_decref pair, and removes the pair only when it can
see both ends, i.e. when the local does not live across a call to another compiled function (the
call's error-return path leaves without the decref) or a branch it cannot follow. So: a stage that
runs once an epoch binds the fields its loops use to locals at its top (one pair per field per
call, then plain loads in the loops); a function called many times an epoch (``ukf_sigma_point``,
``imu_sample``, the observations' ``predict``) reads fields where it uses them, and makes its calls
before it binds anything. ``tests/test_architecture.py`` counts what is left on the hot path.

Smoother bookkeeping (exact RTS at *nodes*, low memory). Nodes are every ``node_every`` epochs.
Over a chunk from node j to node j+M the forward pass accumulates
  C = cov(e_j^+, e_k)  (C <- C Phi^T at each prediction, C <- C - L K^T at each update,
                        L = cov(e_j^+, nu_k) = C H^T (EKF) or C P^-^-1 Pxz (UKF)),
  a = sum L S^-1 nu    (fixed-point smoothing of node j by the measurements inside the chunk),
  D = sum L S^-1 L^T,
and at node j+M, with J = C (P^-_{j+M})^-1 (the multi-step RTS gain), stores
  a' = a + J dx_{j+M},  W = P_j^+ - D - J C^T.
Because future measurements depend on e_j only through e_{j+M} (Markov), the smoothed error of
the corrected node state is then exactly s_j = a'_j + J_j s_{j+M}, P^s_j = W_j + J_j P^s_{j+M} J_j^T
(the backward pass in ``smoother.py``). Storage: one (a', J, W) per node instead of Phi and two
covariances per epoch.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np
from numba.core import types as _nbtypes
from numba.experimental import structref

from navcore.nbgeo import OMEGA_IE, dcm_into_nb, earth_rate_nb, quat_rotvec_left_nb, rotvec_dcm_into_nb

from .ekf import ekf_predict_csr, ekf_update_scalar
from .errormodel import discretize_sparse, error_model_F
from .filter_linalg import chol_lower, chol_solve_vec, csr_rows, symmetrize
from .mechanization import mech_core
from .ukf import ukf_predict_csr
from navcore.jit import jit

N_NOISE = 6          # white process-noise inputs (gyro, accelerometer) of the error model

# --------------------------------------------------------------------------- named records
# q_extra (n_ep, 6): extra process-noise variance of each epoch per BODY axis [attitude about x, y, z rad^2,
# velocity along x, y, z (m/s)^2], rotated into the nav frame by epoch_model (C diag(q) C^T), e.g. from
# saturated samples (estimator.datasheet.clipping_variance); None = zeros
ImuInput = namedtuple("ImuInput", "time_s dtheta_b dvel_b q_extra", defaults=(None,))
InitState = namedtuple("InitState", "q_nb v_n llh bias P")      # bias = [b_g (3), b_a (3), k_odo]
LoopPar = namedtuple("LoopPar", [
    "k0", "k_stop", "dec", "w_sign", "node_every", "n_consider",  # int, int, int, float, int, int
    "gate_max_reject_s", "gate_readmit_inflation",              # re-admission of gated observations
    "gyro_arw", "accel_vrw", "psd_bg", "psd_ba", "tau_g", "tau_a", "psd_k", "gyro_turn_k",
    "sqrt_c", "wm0", "wc0", "wi"])                               # UKF weights (ukf.ukf_weights)
_OUT_FIELDS = ("nav", "bias", "dx", "dP", "nrm", "flag", "node_a", "node_J", "node_W", "node_epoch", "P_last")


@structref.register
class _RecordType(_nbtypes.StructRef):
    """A mutable record of arrays passed to compiled code by reference (one pointer), so that a
    stage taking the whole work record costs neither call overhead nor compile time per field."""

    def preprocess_fields(self, fields):
        return tuple((name, _nbtypes.unliteral(typ)) for name, typ in fields)


class _ArrayRecord(structref.StructRefProxy):
    """Python side of a record: its arrays (shared with the compiled struct) by attribute."""

    def __getattr__(self, name):
        arrs = self.__dict__.get("_arrays")
        if arrs is not None and name in arrs:
            return arrs[name]
        raise AttributeError(name)


def _record(ctor, fields, arrays):
    if numba.config.DISABLE_JIT:
        # plain-Python reference run (NUMBA_DISABLE_JIT=1): the same stages on a plain record
        from types import SimpleNamespace
        return SimpleNamespace(**arrays)
    r = ctor(tuple(arrays[f] for f in fields))
    r._arrays = dict(arrays)
    return r


class LoopOut(_ArrayRecord):
    """The loop's outputs: nav (n_ep, 10) [q_nb, v_n, llh], bias (n_ep, 7) [b_g, b_a, k_odo],
    dx / dP (n_ep, nx) fed-back errors and variances, nrm / flag (n_ep, n_slots) normalised
    innovations and 0/1/2 (not a candidate / used / rejected), smoother nodes (node_a, node_J,
    node_W, node_epoch), P_last (nx, nx) the final covariance."""


@structref.register
class _OutType(_RecordType):
    pass


structref.define_proxy(LoopOut, _OutType, list(_OUT_FIELDS))

_WORK_FIELDS = {
    # navigator
    "q_nb": (4,), "v_n": (3,), "llh": (3,), "b_g": (3,), "b_a": (3,), "k_odo": (1,),
    "C_nb": (3, 3), "dtheta_b": (3,), "dvel_b": (3,), "dtheta_prev": (3,), "dvel_prev": (3,),
    # epoch sums: sum dvel_b, sum v_n dt, sum dtheta_b, [sum dt]
    "sum_dvel_b": (3,), "sum_v_dt": (3,), "sum_dtheta_b": (3,), "sum_dt": (1,), "f_n": (3,),
    # error model
    "x": ("nx",), "P": ("nx", "nx"), "F": ("nx", "nx"), "G": ("nx", "nw"), "Phi": ("nx", "nx"),
    "Gam": ("nx", "nw"), "T1": ("nx", "nx"), "qw": ("nw",), "Qadd": ("nx", "nx"),
    "f_cnt": ("nx", "i"), "f_idx": ("nx", "nx", "i"), "f_val": ("nx", "nx"),
    "phi_cnt": ("nx", "i"), "phi_idx": ("nx", "nx", "i"), "phi_val": ("nx", "nx"),
    # prediction
    "xm": ("nx",), "Pm": ("nx", "nx"), "L": ("nx", "nx"), "Y": ("nx", "naug"), "chi0": ("nx",),
    # candidate rows of the epoch: slot, innovation reference z, variance r, gate [lo, hi]
    "row_slot": ("ns", "i"), "row_z": ("ns",), "row_r": ("ns",), "row_lo": ("ns",), "row_hi": ("ns",),
    "row_readmit": ("ns", "i"),
    "active": ("no", "i"), "aux": ("na",), "mem": ("nm",),
    # gate re-admission: slot -> observation, which observations re-admit, seconds rejected
    "slot_obs": ("ns", "i"), "readmit": ("no", "i"), "rej_s": ("ns",),
    # UKF update
    "xs": ("nx",), "C_true": (3, 3), "v_true": (3,), "R3": (3, 3), "hv": ("nsx",),
    "Zs": ("ns", "npts"), "zhat": ("ns",), "Pzz": ("ns", "ns"), "Pxz": ("nx", "ns"), "Lz": ("ns", "ns"),
    "u": ("ns",), "sel": ("ns", "i"), "nis": ("ns",), "KT": ("ns", "nx"), "Lm": ("nx", "nx"),
    "x_out": ("nx",),
    # EKF update
    "H": ("ns", "nx"), "ph": ("nx",),
    # Schmidt consider states
    "cons": (2, "i"), "cons_x": (2,), "cons_P": (2, "nx"),
    # smoother chunk sums
    "Cs": ("nx", "nx"), "Cs2": ("nx", "nx"), "a_acc": ("nx",), "D_acc": ("nx", "nx"), "P_node": ("nx", "nx"),
    "Lc": ("nx", "ns"), "Lp": ("ns", "nx"), "colv": ("nx",), "h_idx": ("nx", "i"),
}


class Work(_ArrayRecord):
    """The closed loop's work record (fields: ``_WORK_FIELDS``), allocated once per run."""


@structref.register
class _WorkType(_RecordType):
    pass


structref.define_proxy(Work, _WorkType, list(_WORK_FIELDS))


@jit
def _new_work(a):
    """Work from a tuple of its arrays in field order (compiled once and cached: the structref's
    own Python constructor would be compiled anew in every process). One a[i] per _WORK_FIELDS
    entry (tests/test_architecture.py checks the count)."""
    return Work(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12], a[13], a[14],
        a[15], a[16], a[17], a[18], a[19], a[20], a[21], a[22], a[23], a[24], a[25], a[26], a[27], a[28], a[29],
        a[30], a[31], a[32], a[33], a[34], a[35], a[36], a[37], a[38], a[39], a[40], a[41], a[42], a[43], a[44],
        a[45], a[46], a[47], a[48], a[49], a[50], a[51], a[52], a[53], a[54], a[55], a[56], a[57], a[58], a[59],
        a[60], a[61], a[62], a[63], a[64], a[65], a[66], a[67], a[68], a[69], a[70], a[71], a[72], a[73], a[74],
        a[75], a[76], a[77])


@jit
def _new_out(a):
    """LoopOut from a tuple of its arrays in field order (compiled once and cached: the structref's
    own Python constructor would be compiled anew in every process)."""
    return LoopOut(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10])


_OUT_DTYPES = {"nav": ("f8", 2), "bias": ("f8", 2), "dx": ("f8", 2), "dP": ("f8", 2), "nrm": ("f4", 2),
               "flag": ("i1", 2), "node_a": ("f8", 2), "node_J": ("f8", 3), "node_W": ("f8", 3),
               "node_epoch": ("i8", 1), "P_last": ("f8", 2)}


def record_types():
    """The numba types of ``Work`` and ``LoopOut`` (what ``numba.typeof`` gives for the records that
    ``make_work`` / ``make_out`` allocate), so that the loop can be compiled by signature before any
    record exists (``runner.run_filter``; ``estimator.precompile``)."""
    from numba import from_dtype, types
    wf = [(n, types.Array(types.int64 if shp[-1] == "i" else types.float64, len([d for d in shp if d != "i"]), "C"))
          for n, shp in _WORK_FIELDS.items()]
    of = [(n, types.Array(from_dtype(np.dtype(dt)), nd, "C")) for n, (dt, nd) in _OUT_DTYPES.items()]
    return _WorkType(wf), _OutType(of)


def make_work(nx: int, n_slots: int, n_obs: int, n_aux: int, n_mem: int, consider=(2, 11)) -> Work:
    """Allocate the work record (every array zero; ``cons`` = the consider-state indices)."""
    naug = nx + N_NOISE
    dims = {"nx": nx, "nw": N_NOISE, "naug": naug, "ns": n_slots, "no": n_obs, "na": max(n_aux, 1),
            "nm": max(n_mem, 1), "nsx": max(n_slots, nx), "npts": 2 * naug + 1}
    arrs = {}
    for name, shape in _WORK_FIELDS.items():
        dtype = np.int64 if shape[-1] == "i" else np.float64
        shp = tuple(dims[s] if isinstance(s, str) else s for s in shape if s != "i")
        arrs[name] = np.zeros(shp, dtype)
    arrs["cons"][:] = consider
    return _record(_new_work, _WORK_FIELDS, arrs)


def make_out(n_ep: int, nx: int, n_slots: int, n_nodes: int) -> LoopOut:
    """Allocate the loop's outputs (n_nodes: smoother node capacity, at least 1)."""
    return _record(_new_out, _OUT_FIELDS, dict(
        nav=np.zeros((n_ep, 10)), bias=np.zeros((n_ep, 7)), dx=np.zeros((n_ep, nx)), dP=np.zeros((n_ep, nx)),
        nrm=np.zeros((n_ep, n_slots), np.float32), flag=np.zeros((n_ep, n_slots), np.int8),
        node_a=np.zeros((n_nodes, nx)), node_J=np.zeros((n_nodes, nx, nx)), node_W=np.zeros((n_nodes, nx, nx)),
        node_epoch=np.zeros(n_nodes + 1, np.int64), P_last=np.zeros((nx, nx))))


# --------------------------------------------------------------------------- per IMU sample
@jit
def imu_start(w, imu, k0):
    """Previous (bias-compensated) increments for the first coning / sculling step."""
    w_b_a = w.b_a
    w_b_g = w.b_g
    w_dtheta_prev = w.dtheta_prev
    w_dvel_prev = w.dvel_prev
    t = imu.time_s
    dt0 = t[k0 + 1] - t[k0] if k0 + 1 < t.shape[0] else 0.0
    for i in range(3):
        w_dtheta_prev[i] = imu.dtheta_b[k0, i] - w_b_g[i] * dt0
        w_dvel_prev[i] = imu.dvel_b[k0, i] - w_b_a[i] * dt0


@jit
def imu_sample(w, imu, kk, w_sign):
    """Compensate sample kk, step the navigator, add to the epoch sums. Returns dt."""
    dt = imu.time_s[kk] - imu.time_s[kk - 1]
    for i in range(3):
        w.dtheta_b[i] = imu.dtheta_b[kk, i] - w.b_g[i] * dt
        w.dvel_b[i] = imu.dvel_b[kk, i] - w.b_a[i] * dt
    if w_sign < 0:
        reverse_earth_rate(w, dt)
    for i in range(3):
        w.sum_dvel_b[i] += w.dvel_b[i]
        w.sum_dtheta_b[i] += w.dtheta_b[i]
    q, v, p, th, dv, thp, dvp = w.q_nb, w.v_n, w.llh, w.dtheta_b, w.dvel_b, w.dtheta_prev, w.dvel_prev
    r = mech_core((q[0], q[1], q[2], q[3]), (v[0], v[1], v[2]), (p[0], p[1], p[2]), (th[0], th[1], th[2]),
                  (dv[0], dv[1], dv[2]), (thp[0], thp[1], thp[2]), (dvp[0], dvp[1], dvp[2]), dt)
    for i in range(4):
        w.q_nb[i] = r[i]
    for i in range(3):
        w.v_n[i] = r[4 + i]
        w.llh[i] = r[7 + i]
    for i in range(3):
        w.dtheta_prev[i] = w.dtheta_b[i]
        w.dvel_prev[i] = w.dvel_b[i]
        w.sum_v_dt[i] += w.v_n[i] * dt
    w.sum_dt[0] += dt
    return dt


@jit
def reverse_earth_rate(w, dt):
    """Time-reversed navigator: the Earth turns the other way. mech_step applies +omega_ie; move
    the difference to the body side (attitude: +2 C_bn w_ie dt; velocity: Coriolis +4 w_ie x v dt
    and the half-interval frame rotation of f)."""
    w_C_nb = w.C_nb
    w_dtheta_b = w.dtheta_b
    w_dvel_b = w.dvel_b
    w_llh = w.llh
    w_q_nb = w.q_nb
    w_v_n = w.v_n
    C, th, vl, v = w_C_nb, w_dtheta_b, w_dvel_b, w_v_n
    dcm_into_nb(w_q_nb, C)
    wy, wz = earth_rate_nb(w_llh[0])
    ay_ = 2.0 * wy * dt
    az_ = 2.0 * wz * dt
    for i in range(3):
        th[i] += C[0, i] * 0.0 + C[1, i] * ay_ + C[2, i] * az_
    fnx = C[0, 0] * vl[0] + C[0, 1] * vl[1] + C[0, 2] * vl[2]
    fny = C[1, 0] * vl[0] + C[1, 1] * vl[1] + C[1, 2] * vl[2]
    fnz = C[2, 0] * vl[0] + C[2, 1] * vl[1] + C[2, 2] * vl[2]
    # 4 w x v dt  +  (w dt) x f_dt   (w = [0, wy, wz])
    cx = 4.0 * (wy * v[2] - wz * v[1]) * dt + (wy * fnz - wz * fny) * dt
    cy = 4.0 * (wz * v[0]) * dt + (wz * fnx) * dt
    cz = 4.0 * (-wy * v[0]) * dt + (-wy * fnx) * dt
    for i in range(3):
        vl[i] += C[0, i] * cx + C[1, i] * cy + C[2, i] * cz


# --------------------------------------------------------------------------- per epoch: model, prediction
@jit
def epoch_model(w, lp, imu, ep):
    """C_nb and f_n of the epoch, F, G, Phi (and its row lists), Gam, Qw and Q_add (bias driving
    noise, plus the epoch's extra attitude / velocity variance: saturated samples in imu.q_extra,
    and on the tilt (psi_e, psi_n) the gyro scale-factor / misalignment term gyro_turn_k |dtheta|
    of an epoch that turns: mean rate above 5 x the gyro white noise and 0.5 deg/s)."""
    w_C_nb = w.C_nb
    w_F = w.F
    w_G = w.G
    w_Gam = w.Gam
    w_Phi = w.Phi
    w_Qadd = w.Qadd
    w_T1 = w.T1
    w_f_cnt = w.f_cnt
    w_f_idx = w.f_idx
    w_f_n = w.f_n
    w_f_val = w.f_val
    w_llh = w.llh
    w_phi_cnt = w.phi_cnt
    w_phi_idx = w.phi_idx
    w_phi_val = w.phi_val
    w_q_nb = w.q_nb
    w_qw = w.qw
    w_sum_dt = w.sum_dt
    w_sum_dtheta_b = w.sum_dtheta_b
    w_sum_dvel_b = w.sum_dvel_b
    w_v_n = w.v_n
    w_x = w.x
    C, dt_ep = w_C_nb, w_sum_dt[0]
    nx = w_x.shape[0]
    dcm_into_nb(w_q_nb, C)
    for i in range(3):
        w_f_n[i] = (C[i, 0] * w_sum_dvel_b[0] + C[i, 1] * w_sum_dvel_b[1] + C[i, 2] * w_sum_dvel_b[2]) / dt_ep
    error_model_F(C, w_v_n, w_llh, w_f_n, lp.tau_g, lp.tau_a, lp.w_sign, w_F, w_G)
    discretize_sparse(w_F, w_G, dt_ep, w_Phi, w_Gam, w_T1, w_f_cnt, w_f_idx, w_f_val)
    csr_rows(w_Phi, w_phi_cnt, w_phi_idx, w_phi_val)
    for i in range(3):
        w_qw[i] = lp.gyro_arw * lp.gyro_arw / dt_ep
        w_qw[3 + i] = lp.accel_vrw * lp.accel_vrw / dt_ep
    for i in range(nx):
        for k in range(nx):
            w_Qadd[i, k] = 0.0
    for i in range(9, 12):
        w_Qadd[i, i] = lp.psd_bg * dt_ep
    for i in range(12, 15):
        w_Qadd[i, i] = lp.psd_ba * dt_ep
    if nx > 15:
        w_Qadd[15, 15] = lp.psd_k * dt_ep
    th = w_sum_dtheta_b
    turned = math.sqrt(th[0] * th[0] + th[1] * th[1] + th[2] * th[2])
    # a turn is a mean rate above five times the gyro's white noise over the epoch (and 0.5 deg/s):
    # noise and vibration must not add up to "turning"
    q_tilt = lp.gyro_turn_k * turned if turned > max(5.0 * lp.gyro_arw * math.sqrt(dt_ep),
                                                      0.0087 * dt_ep) else 0.0
    if q_tilt != 0.0:
        w_Qadd[0, 0] += q_tilt
        w_Qadd[1, 1] += q_tilt
    # saturated samples: body-axis variances, C diag(q) C^T into the nav-frame attitude / velocity
    for blk in range(2):
        q0 = imu.q_extra[ep, 3 * blk]
        q1 = imu.q_extra[ep, 3 * blk + 1]
        q2 = imu.q_extra[ep, 3 * blk + 2]
        if q0 != 0.0 or q1 != 0.0 or q2 != 0.0:
            o = 3 * blk
            for i in range(3):
                for k in range(3):
                    w_Qadd[o + i, o + k] += C[i, 0] * q0 * C[k, 0] + C[i, 1] * q1 * C[k, 1] + C[i, 2] * q2 * C[k, 2]


@jit
def predict_ukf(w, lp):
    ukf_predict_csr(w.x, w.P, (w.phi_cnt, w.phi_idx, w.phi_val), w.Gam, w.qw, w.Qadd,
                    (lp.sqrt_c, lp.wm0, lp.wc0, lp.wi), (w.L, w.Y, w.chi0), w.xm, w.Pm)


@jit
def predict_ekf(w, lp):
    ekf_predict_csr(w.x, w.P, w.phi_cnt, w.phi_idx, w.phi_val, w.Gam, w.qw, w.Qadd, w.T1, w.Pm, w.xm)


# --------------------------------------------------------------------------- smoother
@jit
def smoother_reset(w):
    """Start a chunk at the current (corrected) epoch: C = P_node = P, a = 0, D = 0."""
    w_Cs = w.Cs
    w_D_acc = w.D_acc
    w_P = w.P
    w_P_node = w.P_node
    w_a_acc = w.a_acc
    w_x = w.x
    nx = w_x.shape[0]
    for i in range(nx):
        w_a_acc[i] = 0.0
        for k in range(nx):
            w_P_node[i, k] = w_P[i, k]
            w_Cs[i, k] = w_P[i, k]
            w_D_acc[i, k] = 0.0


@jit
def smoother_propagate(w):
    """C <- C Phi^T."""
    w_Cs = w.Cs
    w_Cs2 = w.Cs2
    w_phi_cnt = w.phi_cnt
    w_phi_idx = w.phi_idx
    w_phi_val = w.phi_val
    w_x = w.x
    nx = w_x.shape[0]
    Cs, Cs2 = w_Cs, w_Cs2
    for i in range(nx):
        for r in range(nx):
            s = 0.0
            for a in range(w_phi_cnt[r]):
                s += Cs[i, w_phi_idx[r, a]] * w_phi_val[r, a]
            Cs2[i, r] = s
    for i in range(nx):
        for r in range(nx):
            Cs[i, r] = Cs2[i, r]


@jit
def smoother_open_node(w, out, n):
    """At a node (before its update): J = C Pm^-1, a' = a (J dx added after the update), W."""
    out_node_J = out.node_J
    w_Cs = w.Cs
    w_D_acc = w.D_acc
    w_L = w.L
    w_P_node = w.P_node
    w_Pm = w.Pm
    w_a_acc = w.a_acc
    w_colv = w.colv
    w_x = w.x
    nx = w_x.shape[0]
    chol_lower(w_Pm, w_L, nx)
    J = out_node_J[n]
    for i in range(nx):
        for c in range(nx):
            w_colv[c] = w_Cs[i, c]
        chol_solve_vec(w_L, w_colv, w_colv, nx)
        for c in range(nx):
            J[i, c] = w_colv[c]
    for i in range(nx):
        for k in range(i + 1, nx):
            w_D_acc[k, i] = w_D_acc[i, k]
    for i in range(nx):
        out.node_a[n, i] = w_a_acc[i]
        for k in range(nx):
            s = 0.0
            for c in range(nx):
                s += J[i, c] * w_Cs[k, c]
            out.node_W[n, i, k] = w_P_node[i, k] - w_D_acc[i, k] - s


@jit
def smoother_close_node(w, out, n, ep):
    """After the node's update: a' += J dx; the next chunk starts here. Returns n + 1."""
    out_node_J = out.node_J
    out_node_a = out.node_a
    out_node_epoch = out.node_epoch
    w_x = w.x
    nx = w_x.shape[0]
    for i in range(nx):
        s = 0.0
        for c in range(nx):
            s += out_node_J[n, i, c] * w_x[c]
        out_node_a[n, i] += s
    out_node_epoch[n + 1] = ep
    smoother_reset(w)
    return n + 1


@jit
def solve_rows_t(Lz, M, out, ms, tmp):
    """out[:ms, i] = (Lz Lz^T)^-1 M[i, :ms] for every row i of M (tmp: scratch of length >= ms)."""
    for i in range(M.shape[0]):
        for a in range(ms):
            tmp[a] = M[i, a]
        chol_solve_vec(Lz, tmp, tmp, ms)
        for a in range(ms):
            out[a, i] = tmp[a]


@jit
def smoother_sums_ukf(w, ms):
    """UKF update inside a chunk: L = C Pm_prior^-1 Pxz_s; a += L u; D += L Pzz^-1 L^T; C -= L K^T."""
    w_Cs = w.Cs
    w_D_acc = w.D_acc
    w_KT = w.KT
    w_Lc = w.Lc
    w_Lm = w.Lm
    w_Lp = w.Lp
    w_Lz = w.Lz
    w_Pxz = w.Pxz
    w_a_acc = w.a_acc
    w_colv = w.colv
    w_hv = w.hv
    w_u = w.u
    w_x = w.x
    nx = w_x.shape[0]
    Lc, Cs = w_Lc, w_Cs
    for aa in range(ms):
        for i in range(nx):
            w_colv[i] = w_Pxz[i, aa]
        chol_solve_vec(w_Lm, w_colv, w_colv, nx)
        for i in range(nx):
            s = 0.0
            for c in range(nx):
                s += Cs[i, c] * w_colv[c]
            Lc[i, aa] = s
    for i in range(nx):
        s = 0.0
        for aa in range(ms):
            s += Lc[i, aa] * w_u[aa]
        w_a_acc[i] += s
    solve_rows_t(w_Lz, Lc, w_Lp, ms, w_hv)
    for i in range(nx):
        for k in range(nx):
            s2 = 0.0
            for aa in range(ms):
                s2 += Lc[i, aa] * w_KT[aa, k]
            Cs[i, k] -= s2
        for k in range(i, nx):
            s = 0.0
            for aa in range(ms):
                s += Lc[i, aa] * w_Lp[aa, k]
            w_D_acc[i, k] += s


@jit
def smoother_sums_ekf(w, slot, q, S):
    """EKF scalar update (Jacobian row h = w.H[slot]) inside a chunk: L = C h^T; a += L nu/S;
    D += L L^T/S; C -= L (ph/S)^T."""
    h = w.H[slot]
    w_Cs = w.Cs
    w_D_acc = w.D_acc
    w_a_acc = w.a_acc
    w_colv = w.colv
    w_h_idx = w.h_idx
    w_ph = w.ph
    w_x = w.x
    nx = w_x.shape[0]
    hn = 0
    for k in range(nx):
        if h[k] != 0.0:
            w_h_idx[hn] = k
            hn += 1
    for i in range(nx):
        s = 0.0
        for b in range(hn):
            s += w_Cs[i, w_h_idx[b]] * h[w_h_idx[b]]
        w_colv[i] = s
    iS = 1.0 / S
    g = q * math.sqrt(S) * iS
    for i in range(nx):
        w_a_acc[i] += w_colv[i] * g
        ci = w_colv[i] * iS
        for k in range(nx):
            w_Cs[i, k] -= ci * w_ph[k]
        for k in range(i, nx):
            w_D_acc[i, k] += ci * w_colv[k]


# --------------------------------------------------------------------------- Schmidt consider states
@jit
def consider_save(w, x, P, nc):
    """Keep the consider states' means and covariance rows before an optimal update."""
    w_cons = w.cons
    w_cons_P = w.cons_P
    w_cons_x = w.cons_x
    for j in range(nc):
        w_cons_x[j] = x[w_cons[j]]
        for k in range(P.shape[0]):
            w_cons_P[j, k] = P[w_cons[j], k]


@jit
def consider_unseen(w, h, nc):
    """While the Schmidt consider states (heading, z-gyro bias) are held, an aiding row's Jacobian
    entries on them are zeroed: the odometer, NHC and pendulum rows are modelled in the frame that
    turns with the computed heading, so they correct velocity, tilt and the other biases as if the
    computed heading were the pig's, and the track follows the gyro heading as dead reckoning does.
    With the entries kept, the rows' lateral innovations (unmodelled lateral accelerometer error, pig
    motion in bends) were partly explained by a heading error the filter may not correct, and the
    estimated velocity ran 0.16 deg off the body axis (issue 13: case08 navigation-grade, mean
    body-lateral velocity -8.4 mm/s; horizontal RMS 2.9x dead reckoning's, 1.1x after). What the
    held heading (and an unestimated odometer scale) does to the position is added to the reported
    position variance afterwards (estimator.headingvar), so the filter stays consistent.
    Zeroing the cross-covariances instead gave the same means, but the smoother's covariance
    recursion, which assumes only Bayesian updates, went negative. Released epochs (nc = 0: a
    surveyed fix in the filter) keep the full rows."""
    for j in range(nc):
        h[w.cons[j]] = 0.0


@jit
def consider_restore(w, x, P, nc):
    """Schmidt update = the optimal one, except that consider states keep their mean and their own
    covariance block (their cross-covariances with the estimated states stay updated)."""
    w_cons = w.cons
    w_cons_P = w.cons_P
    w_cons_x = w.cons_x
    for j in range(nc):
        x[w_cons[j]] = w_cons_x[j]
        for j2 in range(nc):
            P[w_cons[j], w_cons[j2]] = w_cons_P[j, w_cons[j2]]


# --------------------------------------------------------------------------- UKF update
@jit
def ukf_sigma_point(w, p, sqrt_c, naug):
    """Sigma point p of the redrawn prediction (centre, +j, -j) into w.xs and the true-state view
    (C_true = R(psi) C_nb, v_true = v_n - dv) the observations read; returns its Zs column.
    Called 2 nx + 1 times an epoch: fields are read where used (see "Reference counts" above)."""
    nx = w.xm.shape[0]
    if p == 0:
        for i in range(nx):
            w.xs[i] = w.xm[i]
        col = 0
    elif p <= nx:
        for i in range(nx):
            w.xs[i] = w.xm[i] + sqrt_c * w.Lm[i, p - 1]
        col = p
    else:
        for i in range(nx):
            w.xs[i] = w.xm[i] - sqrt_c * w.Lm[i, p - 1 - nx]
        col = naug + 1 + (p - 1 - nx)
    rotvec_dcm_into_nb(w.xs[0], w.xs[1], w.xs[2], w.R3)
    for i in range(3):
        for j in range(3):
            w.C_true[i, j] = w.R3[i, 0] * w.C_nb[0, j] + w.R3[i, 1] * w.C_nb[1, j] + w.R3[i, 2] * w.C_nb[2, j]
    for i in range(3):
        w.v_true[i] = w.v_n[i] - w.xs[3 + i]
    return col


@jit
def ukf_update(w, m, lp, nc):
    """Sigma-point update of the m candidate rows, once ``Zs`` holds their predictions at the sigma
    points (redrawn from (xm, Pm): see ``ukf.py``). Gating on the component-wise normalised
    innovation; the accepted sub-problem is solved exactly (its moments are sub-blocks).
    Leaves x_out, Pm (updated), nis, sel, and the compacted Pxz[:, :ms], Lz, u for the smoother.
    Returns ms (number accepted)."""
    w_Lm = w.Lm
    w_Pm = w.Pm
    w_Pxz = w.Pxz
    w_Pzz = w.Pzz
    w_Zs = w.Zs
    w_nis = w.nis
    w_row_hi = w.row_hi
    w_row_lo = w.row_lo
    w_row_r = w.row_r
    w_row_z = w.row_z
    w_sel = w.sel
    w_x_out = w.x_out
    w_xm = w.xm
    w_zhat = w.zhat
    nx = w_xm.shape[0]
    naug = nx + N_NOISE
    npts = 2 * naug + 1
    wm0, wc0, wi, sqrt_c = lp.wm0, lp.wc0, lp.wi, lp.sqrt_c
    Zs, zhat, Pzz, Pxz, Pm, Lm = w_Zs, w_zhat, w_Pzz, w_Pxz, w_Pm, w_Lm
    consider_save(w, w_xm, Pm, nc)
    for a in range(m):      # the 6 noise directions leave the error state at xm
        for j in range(nx, naug):
            Zs[a, 1 + j] = Zs[a, 0]
            Zs[a, naug + 1 + j] = Zs[a, 0]
    for a in range(m):
        s = wm0 * Zs[a, 0]
        for p in range(1, npts):
            s += wi * Zs[a, p]
        zhat[a] = s
    for a in range(m):
        for b in range(a, m):
            s = wc0 * (Zs[a, 0] - zhat[a]) * (Zs[b, 0] - zhat[b])
            for p in range(1, npts):
                s += wi * (Zs[a, p] - zhat[a]) * (Zs[b, p] - zhat[b])
            if a == b:
                s += w_row_r[a]
            Pzz[a, b] = s
            Pzz[b, a] = s
    for i in range(nx):
        for a in range(m):
            s = 0.0
            for j in range(i + 1):      # Lm lower: Lm[i, j] = 0 for j > i
                y = sqrt_c * Lm[i, j]
                s += wi * y * (Zs[a, 1 + j] - zhat[a])
                s -= wi * y * (Zs[a, naug + 1 + j] - zhat[a])
            Pxz[i, a] = s
    ms = np.int64(0)          # not a literal 0: one compiled ukf_gain, not two (numba types literals apart)
    for a in range(m):
        q = (w_row_z[a] - zhat[a]) / math.sqrt(Pzz[a, a])
        w_nis[a] = q
        if q >= w_row_lo[a] and q <= w_row_hi[a]:
            w_sel[a] = 1
            ms += 1
        else:
            w_sel[a] = 0
    for i in range(nx):
        w_x_out[i] = w_xm[i]
    if ms > 0:
        ukf_gain(w, m, ms)
    consider_restore(w, w_x_out, Pm, nc)
    return ms


@jit
def ukf_gain(w, m, ms):
    """Compact the accepted rows (in order) and apply x += Pxz Pzz^-1 nu, P -= Pxz K^T."""
    w_KT = w.KT
    w_Lz = w.Lz
    w_Pm = w.Pm
    w_Pxz = w.Pxz
    w_Pzz = w.Pzz
    w_hv = w.hv
    w_row_z = w.row_z
    w_sel = w.sel
    w_u = w.u
    w_x_out = w.x_out
    w_xm = w.xm
    w_zhat = w.zhat
    nx = w_xm.shape[0]
    Pzz, Pxz, Pm = w_Pzz, w_Pxz, w_Pm
    c = 0
    for a in range(m):
        if w_sel[a] == 1:
            w_u[c] = w_row_z[a] - w_zhat[a]
            for i in range(nx):
                Pxz[i, c] = Pxz[i, a]
            c2 = 0
            for b in range(m):
                if w_sel[b] == 1:
                    Pzz[c, c2] = Pzz[a, b]
                    c2 += 1
            c += 1
    chol_lower(Pzz, w_Lz, ms)
    chol_solve_vec(w_Lz, w_u, w_u, ms)          # u = Pzz_s^-1 nu_s
    for i in range(nx):
        s = 0.0
        for a in range(ms):
            s += Pxz[i, a] * w_u[a]
        w_x_out[i] = w_xm[i] + s
    solve_rows_t(w_Lz, Pxz, w_KT, ms, w_hv)      # K^T = Pzz_s^-1 Pxz_s^T
    for i in range(nx):
        for k in range(i, nx):
            s = 0.0
            for a in range(ms):
                s += Pxz[i, a] * w_KT[a, k]
            Pm[i, k] -= s
            if k != i:
                Pm[k, i] = Pm[i, k]
    symmetrize(Pm, nx)


@jit
def ukf_finish(w, out, ep, m):
    """Flags and normalised innovations of the epoch; x, P <- the update."""
    out_nrm = out.nrm
    w_P = w.P
    w_Pm = w.Pm
    w_nis = w.nis
    w_row_slot = w.row_slot
    w_sel = w.sel
    w_x = w.x
    w_x_out = w.x_out
    nx = w_x.shape[0]
    for a in range(m):
        out_nrm[ep, w_row_slot[a]] = w_nis[a]
        out.flag[ep, w_row_slot[a]] = 1 if w_sel[a] == 1 else 2
    for i in range(nx):
        w_x[i] = w_x_out[i]
        for k in range(nx):
            w_P[i, k] = w_Pm[i, k]


# --------------------------------------------------------------------------- EKF update
@jit
def ekf_start(w):
    """The sequential EKF update starts from the prediction: x, P <- xm, Pm."""
    w_P = w.P
    w_Pm = w.Pm
    w_x = w.x
    w_xm = w.xm
    nx = w_x.shape[0]
    for i in range(nx):
        w_x[i] = w_xm[i]
        for k in range(nx):
            w_P[i, k] = w_Pm[i, k]


READMIT_SIGMA = 3.0     # a re-admitted row's innovation is made (at most) a 3-sigma event


@jit
def readmit_inflate(w, P, x, a, o, nc):
    """A re-admitted row (rejected for longer than its rule allows, its variance already inflated):
    the filter, not the sensor, is taken to be wrong, so its covariance is widened until the row's
    innovation y is a READMIT_SIGMA-sigma event: the variances of the states the row sees (H_i != 0;
    consider states excepted, which the row cannot correct) grow by the common factor c that makes
    H P H^T + R = (y / READMIT_SIGMA)^2, i.e. c = ((y / READMIT_SIGMA)^2 - S) / sum_i H_i^2 P_ii (a
    diagonal addition: P stays positive definite). A row already within READMIT_SIGMA (a slipping
    wheel against a coasting filter: 0.45 m/s against 0.5 m/s) is left as it is; a filter 5 m/s off
    is pulled back. Inflating only R (as before) made a confident, wrong filter trust the row even
    less (issue 13: velocity 4-10 m/s off with the odometer locked out for the rest of the run).
    P, x: the covariance and error state the update starts from (EKF: w.P, w.x after ekf_start;
    UKF: the prediction w.Pm, w.xm, before its sigma points are drawn); H row in w.H[o].
    Only when another observation is being rejected too: a lone sensor that disagrees while every
    other row still fits (a stuck or lifted wheel while NHC and pendulums agree) is the sensor's
    problem, and its re-admission keeps only the inflated variance of its own row."""
    if not _others_rejected(w, w.row_slot[a]):
        return
    h = w.H[o]
    nx = x.shape[0]
    y = w.row_z[a]
    for i in range(nx):
        y -= h[i] * x[i]
    s = w.row_r[a]
    for i in range(nx):
        if h[i] != 0.0:
            for k in range(nx):
                s += h[i] * P[i, k] * h[k]
    target = y * y / (READMIT_SIGMA * READMIT_SIGMA)
    if target <= s:
        return
    d = 0.0
    for i in range(nx):
        if h[i] != 0.0 and not _is_consider(w, i, nc):
            d += h[i] * h[i] * P[i, i]
    if d <= 0.0:
        return
    c = (target - s) / d
    for i in range(nx):
        if h[i] != 0.0 and not _is_consider(w, i, nc):
            P[i, i] += c * P[i, i]


@jit
def _others_rejected(w, slot):
    """Whether a slot of another observation than ``slot``'s is in a run of rejections."""
    ob = w.slot_obs[slot]
    for sl in range(w.rej_s.shape[0]):
        if w.slot_obs[sl] != ob and w.rej_s[sl] > 0.0:
            return True
    return False


@jit
def _is_consider(w, i, nc):
    for j in range(nc):
        if w.cons[j] == i:
            return True
    return False


@jit
def ekf_update_row(w, out, ep, a, nc):
    """Scalar update of candidate row a (Jacobian row in w.H by slot), gated on its normalised
    innovation, Schmidt consider states held; returns (normalised innovation, S, accepted)."""
    o = w.row_slot[a]
    if w.row_readmit[a] == 1:
        readmit_inflate(w, w.P, w.x, a, o, nc)
    consider_unseen(w, w.H[o], nc)
    consider_save(w, w.x, w.P, nc)
    q, S, ok = ekf_update_scalar(w.x, w.P, w.H[o], w.row_z[a], w.row_r[a], w.row_lo[a], w.row_hi[a], w.ph,
                                 False)
    consider_restore(w, w.x, w.P, nc)
    out.nrm[ep, o] = q
    out.flag[ep, o] = 1 if ok else 2
    return q, S, ok


# --------------------------------------------------------------------------- feedback, output
@jit
def feedback(w):
    """Closed loop: apply the estimated errors to the navigator and the biases, reset the error
    state and the epoch sums."""
    if w.x.shape[0] > 15:
        w.k_odo[0] += w.x[15]
    quat_rotvec_left_nb(w.q_nb, w.x[0], w.x[1], w.x[2])
    w_b_a = w.b_a
    w_b_g = w.b_g
    w_llh = w.llh
    w_v_n = w.v_n
    x = w.x
    for i in range(3):
        w_v_n[i] -= x[3 + i]
        w_llh[i] -= x[6 + i]
        w_b_g[i] += x[9 + i]
        w_b_a[i] += x[12 + i]


@jit
def epoch_reset(w, dt):
    """After storing: the bias change applies to the previous increments too; zero x and sums."""
    w_dtheta_prev = w.dtheta_prev
    w_dvel_prev = w.dvel_prev
    w_sum_dt = w.sum_dt
    w_sum_dtheta_b = w.sum_dtheta_b
    w_sum_dvel_b = w.sum_dvel_b
    w_sum_v_dt = w.sum_v_dt
    w_x = w.x
    x = w_x
    for i in range(3):
        w_dtheta_prev[i] -= x[9 + i] * dt
        w_dvel_prev[i] -= x[12 + i] * dt
    for i in range(x.shape[0]):
        x[i] = 0.0
    for i in range(3):
        w_sum_dvel_b[i] = 0.0
        w_sum_v_dt[i] = 0.0
        w_sum_dtheta_b[i] = 0.0
    w_sum_dt[0] = 0.0


@jit
def store(w, out, ep):
    out_nav = out.nav
    w_P = w.P
    w_b_a = w.b_a
    w_b_g = w.b_g
    w_k_odo = w.k_odo
    w_llh = w.llh
    w_q_nb = w.q_nb
    w_v_n = w.v_n
    w_x = w.x
    for i in range(4):
        out_nav[ep, i] = w_q_nb[i]
    for i in range(3):
        out.nav[ep, 4 + i] = w_v_n[i]
        out.nav[ep, 7 + i] = w_llh[i]
        out.bias[ep, i] = w_b_g[i]
        out.bias[ep, 3 + i] = w_b_a[i]
    out.bias[ep, 6] = w_k_odo[0]
    for i in range(w_x.shape[0]):
        out.dx[ep, i] = w_x[i]
        out.dP[ep, i] = w_P[i, i]


@jit
def loop_start(w, init, out, lp, imu):
    """Navigator and covariance from the initial state; epoch 0 stored."""
    w_P = w.P
    w_b_a = w.b_a
    w_b_g = w.b_g
    w_k_odo = w.k_odo
    w_llh = w.llh
    w_q_nb = w.q_nb
    w_v_n = w.v_n
    w_x = w.x
    nx = w_x.shape[0]
    for i in range(4):
        w_q_nb[i] = init.q_nb[i]
    for i in range(3):
        w_v_n[i] = init.v_n[i]
        w_llh[i] = init.llh[i]
        w_b_g[i] = init.bias[i]
        w_b_a[i] = init.bias[3 + i]
    w_k_odo[0] = init.bias[6]
    for i in range(nx):
        w_x[i] = 0.0
        for k in range(nx):
            w_P[i, k] = init.P[i, k]
    store(w, out, np.int64(0))
    imu_start(w, imu, lp.k0)


@jit
def readmit_rows(w, m, lp):
    """A row of a gated observation (``Observation.readmit``) that has been rejected for longer than
    lp.gate_max_reject_s is accepted again with its variance inflated lp.gate_readmit_inflation
    times; when another observation is being rejected too, the filter is taken to be wrong and its
    covariance is widened as well (``readmit_inflate``)."""
    w_readmit = w.readmit
    w_rej_s = w.rej_s
    w_row_hi = w.row_hi
    w_row_lo = w.row_lo
    w_row_r = w.row_r
    w_row_readmit = w.row_readmit
    w_row_slot = w.row_slot
    w_slot_obs = w.slot_obs
    for a in range(m):
        sl = w_row_slot[a]
        w_row_readmit[a] = 1 if w_row_lo[a] == -1e300 else 0      # re-admitted by its own module (odometer)
        if w_readmit[w_slot_obs[sl]] == 1 and w_rej_s[sl] > lp.gate_max_reject_s:
            w_row_r[a] *= lp.gate_readmit_inflation
            w_row_lo[a] = -1e300
            w_row_hi[a] = 1e300
            w_row_readmit[a] = 1


@jit
def mark_readmitted(w, out, ep, m):
    """Flag 3 (used after a re-admission) for the epoch's re-admitted rows that were used, so the
    health report can say that a gate was forced open (after every bookkeeping that reads flag 1)."""
    w_row_readmit = w.row_readmit
    w_row_slot = w.row_slot
    for a in range(m):
        sl = w_row_slot[a]
        if w_row_readmit[a] == 1 and out.flag[ep, sl] == 1:
            out.flag[ep, sl] = 3


@jit
def rejection_timers(w, out, ep):
    """Per slot: a leaky count of rejected seconds: + dt when rejected, - dt (not below 0) when used, so
    it passes gate_max_reject_s after that long of continuous rejection, and also when most rows are
    rejected for longer (a rejection fraction p climbs at (2p - 1) dt; the filter that lost its velocity on
    bends-v1's 45 deg grade had 60-100 % of its NHC rows rejected for 15 s, never 3 s in a row)."""
    out_flag = out.flag
    w_rej_s = w.rej_s
    w_sum_dt = w.sum_dt
    for sl in range(w_rej_s.shape[0]):
        f = out_flag[ep, sl]
        if f == 1 or f == 3:
            w_rej_s[sl] = max(0.0, w_rej_s[sl] - w_sum_dt[0])
        elif f == 2:
            w_rej_s[sl] += w_sum_dt[0]


@jit
def clear_epoch_outputs(out, ep):
    out_flag = out.flag
    out_nrm = out.nrm
    for a in range(out_flag.shape[1]):
        out_flag[ep, a] = 0
        out_nrm[ep, a] = 0.0
