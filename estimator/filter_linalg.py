"""Small dense linear algebra for the numba filter loop (no allocation, fixed small sizes)."""
from __future__ import annotations

import math

import numba
from navcore.jit import jit


@jit
def chol_lower(A, L, n):
    """L (lower) with L L^T = A[:n, :n]. Non-positive pivots are clamped (returns False then)."""
    ok = True
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 1e-300:
            ok = False
            s = 1e-300 if A[j, j] <= 0 else A[j, j] * 1e-12
        d = math.sqrt(s)
        L[j, j] = d
        inv = 1.0 / d
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t * inv
        for i in range(j):
            L[i, j] = 0.0
    return ok


@jit
def chol_solve_vec(L, b, out, n):
    """Solve (L L^T) out = b (out may alias b)."""
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]


@jit
def symmetrize(P, n):
    for i in range(n):
        for j in range(i + 1, n):
            a = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = a
            P[j, i] = a


@jit
def csr_rows(M, cnt, idx, val):
    """Row-wise nonzero lists of a square matrix: row i has cnt[i] entries (idx[i, :], val[i, :])."""
    n = M.shape[0]
    m = M.shape[1]
    for i in range(n):
        c = 0
        for j in range(m):
            a = M[i, j]
            if a != 0.0:
                idx[i, c] = j
                val[i, c] = a
                c += 1
        cnt[i] = c
