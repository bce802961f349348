"""Fixed-interval (RTS) smoothing of the closed-loop filter, and forward/reverse combination.

The forward pass (the closed loop, ``estimator.stages``) leaves, per smoother node, the multi-step
RTS quantities (a', J, W) of its chunk (see the docstring of ``estimator/stages.py``). The backward pass here is

    s_last = 0,  P^s_last = P^+_last,
    s_j = a'_j + J_j s_{j+1},   P^s_j = W_j + J_j P^s_{j+1} J_j^T,

exact at the nodes (the smoothed error of the filter's corrected state at that epoch). Between
nodes the smoothed error of the *free-running* navigator, e_k = c_k + s_k (c_k = sum of the
closed-loop corrections applied since the previous node), varies smoothly and is interpolated
linearly in time; the smoothed covariance diagonal is interpolated the same way. Memory: one
(a', J, W) per node (default every 0.1 s), not Phi and two covariances per update.

``combine`` merges a forward and a time-reversed solution by inverse-variance weighting per
component (the seed processed both directions); the two filters share the initial information, so
the combined sigma is optimistic by up to sqrt(2) (documented, not hidden).
"""
from __future__ import annotations

import numba
import numpy as np
from navcore.jit import jit


@jit
def backward_pass(node_a, node_J, node_W, n_nodes, P_last, s_out, ps_out):
    """s_out[i], ps_out[i] (diag of P^s) for nodes 0..n_nodes (node n_nodes = the last epoch)."""
    nx = P_last.shape[0]
    Ps = P_last.copy()
    T = np.zeros((nx, nx))
    Pn = np.zeros((nx, nx))
    s = np.zeros(nx)
    sn = np.zeros(nx)
    for i in range(nx):
        s_out[n_nodes, i] = 0.0
        ps_out[n_nodes, i] = Ps[i, i]
    for nd in range(n_nodes - 1, -1, -1):
        J = node_J[nd]
        for i in range(nx):
            acc = node_a[nd, i]
            for k in range(nx):
                acc += J[i, k] * s[k]
            sn[i] = acc
        for i in range(nx):
            s[i] = sn[i]
            s_out[nd, i] = sn[i]
        # P = W + J Ps J^T
        for i in range(nx):
            for k in range(nx):
                acc = 0.0
                for c in range(nx):
                    acc += J[i, c] * Ps[c, k]
                T[i, k] = acc
        for i in range(nx):
            for k in range(i, nx):
                acc = node_W[nd, i, k]
                for c in range(nx):
                    acc += T[i, c] * J[k, c]
                Pn[i, k] = acc
                Pn[k, i] = acc
        for i in range(nx):
            for k in range(nx):
                Ps[i, k] = Pn[i, k]
            ps_out[nd, i] = Ps[i, i]


def interpolate_corrections(node_epoch, s_nodes, ps_nodes, dx, t_ep):
    """Smoothed error s_k (n_ep, nx) and diag P^s (n_ep, nx) at every epoch from the node values."""
    n_ep, nx = dx.shape
    s = np.zeros((n_ep, nx))
    ps = np.zeros((n_ep, nx))
    for n in range(len(node_epoch) - 1):
        j0, j1 = int(node_epoch[n]), int(node_epoch[n + 1])
        k = np.arange(j0, j1 + 1)
        cc = np.zeros((len(k), nx))        # corrections applied after node j0
        np.cumsum(dx[j0 + 1:j1 + 1], axis=0, out=cc[1:])
        e0 = s_nodes[n]
        e1 = s_nodes[n + 1] + cc[-1]
        w = ((t_ep[k] - t_ep[j0]) / (t_ep[j1] - t_ep[j0]))[:, None] if j1 > j0 else np.zeros((1, 1))
        e = e0[None, :] * (1 - w) + e1[None, :] * w
        s[k] = e - cc
        ps[k] = ps_nodes[n][None, :] * (1 - w) + ps_nodes[n + 1][None, :] * w
    return s, ps


def combine(mean_f, var_f, mean_b, var_b):
    """Inverse-variance combination of two estimates (arrays of equal shape)."""
    w = var_b / (var_f + var_b)
    mean = w * mean_f + (1 - w) * mean_b
    var = var_f * var_b / (var_f + var_b)
    return mean, var
