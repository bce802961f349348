"""The seed's unscented Kalman filter on the error model (numba, no allocation per step).

State augmented with the six white process-noise components (gyro, accelerometer) to
n = nx + 6 (= 21 for the seed's 15 states); scaled sigma points (Julier / van der Merwe) with
alpha = 0.01, beta = 2, kappa = 0 (seed eqs. 14-31):

    lambda = alpha^2 (n + kappa) - n,  Wm0 = lambda/(n+lambda), Wc0 = Wm0 + 1 - alpha^2 + beta,
    Wi = 1/(2(n+lambda)),  chi_{0} = x,  chi_{+-i} = x +- (sqrt((n+lambda) P_a))_i

with P_a = blockdiag(P, Qw) and the square root taken as the lower Cholesky factor (filterpy's
``MerweScaledSigmaPoints`` uses the rows of the upper factor, the same vectors). The process
model is the *linear* discrete error model chi' = Phi chi_x + Gam chi_w, so the propagated sigma
points are evaluated as matrix products on the whole sigma set at once: chi'_0 = Phi x,
chi'_{+-i} = chi'_0 +- Y_i with Y = sqrt(n+lambda) [Phi L_P, Gam sqrt(Qw)]. The predicted mean and
covariance are the weighted sums over the 2n+1 propagated points (eqs. 18-19) plus the additive
bias driving noise Q_add. The measurement update (eqs. 20-27, ``stages.ukf_update``) evaluates
the *nonlinear* observation functions (``estimator.observations``) at sigma points redrawn from
the prediction: chi_0 = xm, chi_{+-j} = xm +- sqrt(n+lambda) Lm_j (Lm = chol(Pm)) for the nx error
states; the 6 noise directions leave the error state at xm, so their observations equal h(xm)
and are not re-evaluated. (This is filterpy's UnscentedKalmanFilter, which redraws after predict;
the seed's eq. 20 uses the propagated points, which differ from these only by the additive bias
driving noise.)

Innovation gating (robust odometer and outlier rejection) uses the component-wise normalised
innovation nu_i / sqrt(Pzz_ii); the update then uses the accepted sub-vector (its moments are
sub-blocks of the full ones, so this is exact).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .filter_linalg import chol_lower, csr_rows
from navcore.jit import jit


def ukf_weights(n_aug: int, alpha: float = 0.01, beta: float = 2.0, kappa: float = 0.0):
    """(sqrt_c, Wm0, Wc0, Wi) of the scaled unscented transform."""
    lam = alpha * alpha * (n_aug + kappa) - n_aug
    c = n_aug + lam
    wm0 = lam / c
    wc0 = wm0 + 1.0 - alpha * alpha + beta
    wi = 1.0 / (2.0 * c)
    return math.sqrt(c), wm0, wc0, wi


@jit
def ukf_predict(x, P, Phi, Gam, qw, Qadd, weights, scratch, xm, Pm):
    """Sigma-point prediction; weights = (sqrt_c, Wm0, Wc0, Wi) (``ukf_weights``), scratch =
    (L, Y, chi0): Cholesky factor, the nx x n_aug propagated offsets and the propagated centre.
    Outputs xm (predicted mean), Pm (predicted covariance). P is not modified."""
    nx = x.shape[0]
    cnt = np.zeros(nx, np.int64)
    idx = np.zeros((nx, nx), np.int64)
    val = np.zeros((nx, nx))
    csr_rows(Phi, cnt, idx, val)
    ukf_predict_csr(x, P, (cnt, idx, val), Gam, qw, Qadd, weights, scratch, xm, Pm)


@jit
def ukf_predict_csr(x, P, phi_rows, Gam, qw, Qadd, weights, scratch, xm, Pm):
    """``ukf_predict`` with Phi given as row lists of its nonzeros, phi_rows = (cnt, idx, val)
    (the propagation of every sigma point through the linear model is Phi applied to the sigma
    matrix)."""
    cnt, idx, val = phi_rows
    sqrt_c, wm0, wc0, wi = weights
    L, Y, chi0 = scratch
    nx = x.shape[0]
    nw = qw.shape[0]
    naug = nx + nw
    chol_lower(P, L, nx)
    for i in range(nx):
        s = 0.0
        for a in range(cnt[i]):
            s += val[i, a] * x[idx[i, a]]
        chi0[i] = s
    # Y[:, j] = sqrt_c * Phi @ L[:, j]  (L lower: L[k, j] = 0 for j > k)
    for i in range(nx):
        for j in range(nx):
            Y[i, j] = 0.0
        for a in range(cnt[i]):
            k = idx[i, a]
            f = sqrt_c * val[i, a]
            for j in range(k + 1):
                Y[i, j] += f * L[k, j]
        for j in range(nw):
            Y[i, nx + j] = sqrt_c * math.sqrt(qw[j]) * Gam[i, j]
    # mean over the 2n+1 propagated points
    for i in range(nx):
        sp = 0.0
        sm = 0.0
        for j in range(naug):
            sp += chi0[i] + Y[i, j]
            sm += chi0[i] - Y[i, j]
        xm[i] = wm0 * chi0[i] + wi * sp + wi * sm
    # covariance: Wc0 d d^T + Wi sum_j [(d + Y_j)(d + Y_j)^T + (d - Y_j)(d - Y_j)^T], d = chi0 - xm
    w_dd = wc0 + 2.0 * naug * wi
    for i in range(nx):
        di = chi0[i] - xm[i]
        for k in range(i, nx):
            dk = chi0[k] - xm[k]
            s = 0.0
            for j in range(naug):
                s += Y[i, j] * Y[k, j]
            v = w_dd * di * dk + 2.0 * wi * s + Qadd[i, k]
            Pm[i, k] = v
            Pm[k, i] = v
