"""EKF on the same error model: sparse covariance prediction and sequential scalar updates.

Prediction ``P = Phi P Phi^T + Gam Qw Gam^T + Q_add`` skips the structural zeros of Phi. The
measurement update processes the (diagonal-R) observations one scalar at a time, each with the
analytic Jacobian row of its observation module (``estimator.observations``) at x = 0, which for accepted measurements equals
the batch Kalman update (``P = (I - K H) P``) in exact arithmetic. Each scalar is gated on its
normalised innovation before it is used.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .filter_linalg import csr_rows
from navcore.jit import jit



@jit
def ekf_predict(x, P, Phi, Gam, qw, Qadd, T1, Pm, xm):
    """xm = Phi x; Pm = Phi P Phi^T + Gam diag(qw) Gam^T + Qadd (T1: nx x nx scratch)."""
    nx = x.shape[0]
    cnt = np.zeros(nx, np.int64)
    idx = np.zeros((nx, nx), np.int64)
    val = np.zeros((nx, nx))
    csr_rows(Phi, cnt, idx, val)
    ekf_predict_csr(x, P, cnt, idx, val, Gam, qw, Qadd, T1, Pm, xm)


@jit
def ekf_predict_csr(x, P, cnt, idx, val, Gam, qw, Qadd, T1, Pm, xm):
    """``ekf_predict`` with Phi given as row lists (cnt, idx, val) of its nonzeros."""
    nx = x.shape[0]
    nw = qw.shape[0]
    for i in range(nx):
        s = 0.0
        for a in range(cnt[i]):
            s += val[i, a] * x[idx[i, a]]
        xm[i] = s
    # T1 = Phi P
    for i in range(nx):
        for j in range(nx):
            T1[i, j] = 0.0
        for a in range(cnt[i]):
            f = val[i, a]
            k = idx[i, a]
            for j in range(nx):
                T1[i, j] += f * P[k, j]
    for i in range(nx):
        for j in range(i, nx):
            s = Qadd[i, j]
            for a in range(cnt[j]):
                s += T1[i, idx[j, a]] * val[j, a]
            for w in range(nw):
                s += Gam[i, w] * qw[w] * Gam[j, w]
            Pm[i, j] = s
            Pm[j, i] = s


@jit
def ekf_update_scalar(x, P, h, z, r, gate_lo, gate_hi, ph, force):
    """One scalar update with Jacobian row h (length nx), measurement z (innovation z - h x),
    variance r. Returns (normalised innovation, S, accepted). ph receives P h^T (kept for the
    smoother: the gain is ph / S)."""
    nx = x.shape[0]
    hx = 0.0
    for k in range(nx):
        hx += h[k] * x[k]
    for i in range(nx):
        s = 0.0
        for k in range(nx):
            hk = h[k]
            if hk != 0.0:
                s += P[i, k] * hk
        ph[i] = s
    S = r
    for k in range(nx):
        S += h[k] * ph[k]
    nu = z - hx
    q = nu / math.sqrt(S)
    if not force and (q < gate_lo or q > gate_hi):
        return q, S, False
    g = nu / S
    for i in range(nx):
        x[i] += ph[i] * g
    inv = 1.0 / S
    for i in range(nx):
        a = ph[i] * inv
        for j in range(i, nx):
            P[i, j] -= a * ph[j]
            if j != i:
                P[j, i] = P[i, j]
    return q, S, True


class EKFWork:
    def __init__(self, nx: int):
        self.T1 = np.zeros((nx, nx))
        self.Pm = np.zeros((nx, nx))
        self.xm = np.zeros(nx)
        self.ph = np.zeros(nx)
