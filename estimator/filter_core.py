"""The closed-loop estimator in one numba function.

Per IMU sample: bias-compensated increments -> ``mechanization.mech_step`` (200 Hz). Every
``dec`` samples (an *epoch*, 100 Hz by default): build F, G at the navigator's state with the
interval's mean specific force, discretise (Phi, Gam), predict the error covariance (UKF sigma
points or EKF), update with the epoch's observations, feed the estimated errors back into the
navigator (attitude, velocity, position, biases, odometer scale) and reset the error state.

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

import numba
import numpy as np

from .ekf import ekf_predict_csr, ekf_update_scalar
from .errormodel import (CONSIDER_STATES, N_OBS, PEND_G, dcm_from_quat_nb, discretize_sparse, error_model_F,
                         observe_jacobian)
from .filter_linalg import chol_lower, chol_solve_vec, csr_rows, symmetrize
from .mechanization import mech_step
from .ukf import ukf_predict_csr, ukf_update

_W = 7.292115e-5

# indices into the per-epoch observation flags
OBS_ODO, OBS_NHC_Y, OBS_NHC_Z, OBS_B1, OBS_B2 = 0, 1, 2, 3, 4
OBS_ZUPT = 5
OBS_MARK = 8


@numba.njit(cache=True)
def _quat_apply_rotvec(q, px, py, pz):
    """q <- q(p) * q (rotation on the navigation side), normalised."""
    th2 = px * px + py * py + pz * pz
    if th2 < 1e-12:
        k = 0.5 - th2 / 48.0
        w = 1.0 - th2 / 8.0
    else:
        th = math.sqrt(th2)
        k = math.sin(0.5 * th) / th
        w = math.cos(0.5 * th)
    ax, ay, az, aw = px * k, py * k, pz * k, w
    bx, by, bz, bw = q[0], q[1], q[2], q[3]
    rx = aw * bx + ax * bw + ay * bz - az * by
    ry = aw * by - ax * bz + ay * bw + az * bx
    rz = aw * bz + ax * by - ay * bx + az * bw
    rw = aw * bw - ax * bx - ay * by - az * bz
    s = 1.0 / math.sqrt(rx * rx + ry * ry + rz * rz + rw * rw)
    if rw < 0:
        s = -s
    q[0] = rx * s
    q[1] = ry * s
    q[2] = rz * s
    q[3] = rw * s


@numba.njit(cache=True)
def _radii(lat):
    e2 = 0.0066943799901413165
    a = 6378137.0
    s = math.sin(lat)
    w2 = 1.0 - e2 * s * s
    w = math.sqrt(w2)
    return a * (1.0 - e2) / (w2 * w), a / w


@numba.njit(cache=True, inline="always")
def _consider_save(x, P, cons, nc, kx, kP):
    """Keep the consider states' means and covariance rows before an optimal update."""
    for j in range(nc):
        kx[j] = x[cons[j]]
        for k in range(P.shape[0]):
            kP[j, k] = P[cons[j], k]


@numba.njit(cache=True, inline="always")
def _consider_restore(x, P, cons, nc, kx, kP):
    """Schmidt update = the optimal one, except that consider states keep their mean and their own
    covariance block (their cross-covariances with the estimated states stay updated)."""
    for j in range(nc):
        x[cons[j]] = kx[j]
        for j2 in range(nc):
            P[cons[j], cons[j2]] = kP[j, cons[j2]]


@numba.njit(cache=True)
def run_closed_loop(t, dth, dvl, k0, dec, q0, v0, llh0, bias0, P0,
                    odo_v, odo_ok, pend, pend_ok, zupt, mark, mark_sig, mark_ok,
                    use, mode, ukf_par, noise, gates, w_sign, node_every,
                    nav_out, bias_out, dx_out, dP_out, nrm_out, flag_out,
                    node_a, node_J, node_W, node_epoch, P_last):
    """Run the closed-loop filter over IMU samples k0..N-1. Returns the number of nodes.

    Epoch j is IMU sample k0 + j*dec (epoch 0 = initial state, no update).
    use: int64[5] = odometer, nhc, pendulum, zupt, markers.  mode: 0 UKF, 1 EKF.
    ukf_par: [sqrt_c, Wm0, Wc0, Wi].  noise: [arw, vrw, psd_bg, psd_ba, tau_g, tau_a, sig_odo,
    sig_nhc, sig_pend, sig_zupt, psd_k, sig_b1].  gates: [odo_lo, odo_hi, gate, odo_max_reject_s,
    odo_readmit_inflation, lever_x, lever_y, lever_z, marker_gate].
    bias0: [bg(3), ba(3), k_odo].  w_sign: +1 forward, -1 time-reversed navigator.
    pend: (n_ep, 2) [B1, B2] or (n_ep, 5) [B1, B2, a_b / g]: the kinematic body acceleration the
    pendulums also feel (runner.prepare_observations; errormodel.observe).
    """
    nx = P0.shape[0]
    nw = 6
    naug = nx + nw
    N = t.shape[0]
    n_ep = nav_out.shape[0]
    # ---------------- state
    q = q0.copy()
    v = v0.copy()
    llh = llh0.copy()
    bg = bias0[0:3].copy()
    ba = bias0[3:6].copy()
    kodo = bias0[6]
    x = np.zeros(nx)
    P = P0.copy()
    # ---------------- work
    C = np.zeros((3, 3))
    F = np.zeros((nx, nx))
    G = np.zeros((nx, nw))
    Phi = np.zeros((nx, nx))
    Gam = np.zeros((nx, nw))
    work = np.zeros((nx, nx))
    qw = np.zeros(nw)
    Qadd = np.zeros((nx, nx))
    L = np.zeros((nx, nx))
    Y = np.zeros((nx, naug))
    chi0 = np.zeros(nx)
    xm = np.zeros(nx)
    Pm = np.zeros((nx, nx))
    Zs = np.zeros((N_OBS, 2 * naug + 1))
    zhat = np.zeros(N_OBS)
    Pzz = np.zeros((N_OBS, N_OBS))
    Pxz = np.zeros((nx, N_OBS))
    Lz = np.zeros((N_OBS, N_OBS))
    u = np.zeros(N_OBS)
    sel = np.zeros(N_OBS, np.int64)
    nrm = np.zeros(N_OBS)
    xs = np.zeros(nx)
    hv = np.zeros(max(N_OBS, nx))
    R3 = np.zeros((3, 3))
    Ct = np.zeros((3, 3))
    KT = np.zeros((N_OBS, nx))
    xo = np.zeros(nx)
    H = np.zeros((N_OBS, nx))
    ph = np.zeros(nx)
    idx = np.zeros(N_OBS, np.int64)
    zz = np.zeros(N_OBS)
    rr = np.zeros(N_OBS)
    glo = np.zeros(N_OBS)
    ghi = np.zeros(N_OBS)
    fn = np.zeros(3)
    th = np.zeros(3)
    vl = np.zeros(3)
    thp = np.zeros(3)
    vlp = np.zeros(3)
    # smoother chunk accumulators
    Cs = np.zeros((nx, nx))
    Cs2 = np.zeros((nx, nx))
    a_acc = np.zeros(nx)
    D_acc = np.zeros((nx, nx))
    Pnode = np.zeros((nx, nx))
    Lc = np.zeros((nx, N_OBS))
    Lp = np.zeros((nx, nx))
    colv = np.zeros(nx)
    Pprior = np.zeros((nx, nx))
    Lm = np.zeros((nx, nx))
    fcnt = np.zeros(nx, np.int64)
    hidx = np.zeros(nx, np.int64)
    # Schmidt "consider" states (heading psi_u, z-gyro bias eps_z): kept in the covariance but
    # never corrected by odometer / NHC / pendulum / ZUPT (only by marker fixes), see config
    n_cons = 2 if (use.shape[0] > 5 and use[5] == 1) else 0
    cons = np.array(CONSIDER_STATES, np.int64)
    kx_cons = np.zeros(2)
    kP_cons = np.zeros((2, nx))
    vv = np.zeros(6)          # [v_n, a_b / g]: what the observation functions see (see errormodel.observe)
    n_pcol = pend.shape[1]
    fidx = np.zeros((nx, nx), np.int64)
    fval = np.zeros((nx, nx))
    pcnt = np.zeros(nx, np.int64)
    pidx = np.zeros((nx, nx), np.int64)
    pval = np.zeros((nx, nx))
    smooth = node_every > 0
    # ---------------- noise
    arw, vrw, psd_bg, psd_ba, tau_g, tau_a = noise[0], noise[1], noise[2], noise[3], noise[4], noise[5]
    sig_odo, sig_nhc, sig_pend, sig_zupt, psd_k = noise[6], noise[7], noise[8], noise[9], noise[10]
    sig_b1 = noise[11]
    sqrt_c, wm0, wc0, wi = ukf_par[0], ukf_par[1], ukf_par[2], ukf_par[3]
    gate = gates[2]
    # ---------------- epoch 0
    ep = 0
    _store(ep, q, v, llh, bg, ba, kodo, x, P, nav_out, bias_out, dx_out, dP_out)
    for a in range(N_OBS):
        flag_out[0, a] = 0
        nrm_out[0, a] = 0.0
    n_nodes = 0
    if smooth:
        node_epoch[0] = 0
        for i in range(nx):
            a_acc[i] = 0.0
            for k in range(nx):
                Pnode[i, k] = P[i, k]
                Cs[i, k] = P[i, k]
                D_acc[i, k] = 0.0
    # previous (compensated) increments for coning / sculling
    if k0 + 1 < N:
        dt0 = t[k0 + 1] - t[k0]
    else:
        dt0 = 0.0
    for i in range(3):
        thp[i] = dth[k0, i] - bg[i] * dt0
        vlp[i] = dvl[k0, i] - ba[i] * dt0
    acc_f = np.zeros(3)
    acc_v = np.zeros(3)
    acc_th = np.zeros(3)
    odo_rej_s = 0.0
    acc_vbx = 0.0
    acc_dt = 0.0
    for kk in range(k0 + 1, N):
        dt = t[kk] - t[kk - 1]
        for i in range(3):
            th[i] = dth[kk, i] - bg[i] * dt
            vl[i] = dvl[kk, i] - ba[i] * dt
        if w_sign < 0:
            dcm_from_quat_nb(q, C)
            # time-reversed navigator: Earth turns the other way. mech_step applies +omega_ie;
            # move the difference to the body side (attitude: +2 C^T w_ie dt; velocity:
            # Coriolis +4 w_ie x v dt and the half-interval frame rotation of f).
            cl = math.cos(llh[0])
            sl = math.sin(llh[0])
            wy = _W * cl
            wz = _W * sl
            # n-frame corrections
            ax_ = 0.0
            ay_ = 2.0 * wy * dt
            az_ = 2.0 * wz * dt
            for i in range(3):
                th[i] += C[0, i] * ax_ + C[1, i] * ay_ + C[2, i] * az_
            fnx = C[0, 0] * vl[0] + C[0, 1] * vl[1] + C[0, 2] * vl[2]
            fny = C[1, 0] * vl[0] + C[1, 1] * vl[1] + C[1, 2] * vl[2]
            fnz = C[2, 0] * vl[0] + C[2, 1] * vl[1] + C[2, 2] * vl[2]
            # 4 w x v dt  +  (w dt) x f_dt   (w = [0, wy, wz])
            cx = 4.0 * (wy * v[2] - wz * v[1]) * dt + (wy * fnz - wz * fny) * dt
            cy = 4.0 * (wz * v[0]) * dt + (wz * fnx) * dt
            cz = 4.0 * (-wy * v[0]) * dt + (-wy * fnx) * dt
            for i in range(3):
                vl[i] += C[0, i] * cx + C[1, i] * cy + C[2, i] * cz
        # body specific-force integral and mean velocity over the epoch (rotated into n / body
        # once per epoch with the epoch's attitude: the rotation within 0.01 s is second order)
        for i in range(3):
            acc_f[i] += vl[i]
            acc_th[i] += th[i]
        mech_step(q, v, llh, th, vl, thp, vlp, dt, q, v, llh)
        for i in range(3):
            thp[i] = th[i]
            vlp[i] = vl[i]
            acc_v[i] += v[i] * dt
        acc_dt += dt
        if (kk - k0) % dec != 0:
            continue
        dcm_from_quat_nb(q, C)
        acc_vbx = C[0, 0] * acc_v[0] + C[1, 0] * acc_v[1] + C[2, 0] * acc_v[2]
        ep += 1
        if ep >= n_ep:
            break
        # ---------------- model at the epoch
        for i in range(3):
            fn[i] = (C[i, 0] * acc_f[0] + C[i, 1] * acc_f[1] + C[i, 2] * acc_f[2]) / acc_dt
        error_model_F(C, v, llh, fn, tau_g, tau_a, w_sign, F, G)
        discretize_sparse(F, G, acc_dt, Phi, Gam, work, fcnt, fidx, fval)
        csr_rows(Phi, pcnt, pidx, pval)
        for i in range(3):
            qw[i] = arw * arw / acc_dt
            qw[3 + i] = vrw * vrw / acc_dt
        for i in range(nx):
            for k in range(nx):
                Qadd[i, k] = 0.0
        for i in range(9, 12):
            Qadd[i, i] = psd_bg * acc_dt
        for i in range(12, 15):
            Qadd[i, i] = psd_ba * acc_dt
        if nx > 15:
            Qadd[15, 15] = psd_k * acc_dt
        # ---------------- prediction
        if mode == 0:
            ukf_predict_csr(x, P, pcnt, pidx, pval, Gam, qw, Qadd, sqrt_c, wm0, wc0, wi, L, Y, chi0, xm, Pm)
        else:
            ekf_predict_csr(x, P, pcnt, pidx, pval, Gam, qw, Qadd, work, Pm, xm)
        # ---------------- smoother: C <- C Phi^T ; node bookkeeping
        is_node = False
        if smooth:
            for i in range(nx):
                for r in range(nx):
                    s = 0.0
                    for a in range(pcnt[r]):
                        s += Cs[i, pidx[r, a]] * pval[r, a]
                    Cs2[i, r] = s
            for i in range(nx):
                for r in range(nx):
                    Cs[i, r] = Cs2[i, r]
            is_node = (ep % node_every == 0) or (ep == n_ep - 1)
            if is_node:
                # J = C Pm^-1 (rows: solve Pm J[i,:]^T = C[i,:]^T)
                chol_lower(Pm, L, nx)
                for i in range(nx):
                    for c in range(nx):
                        colv[c] = Cs[i, c]
                    chol_solve_vec(L, colv, colv, nx)
                    for c in range(nx):
                        node_J[n_nodes, i, c] = colv[c]
                for i in range(nx):
                    for k in range(i + 1, nx):
                        D_acc[k, i] = D_acc[i, k]
                for i in range(nx):
                    node_a[n_nodes, i] = a_acc[i]
                    for k in range(nx):
                        s = 0.0
                        for c in range(nx):
                            s += node_J[n_nodes, i, c] * Cs[k, c]
                        node_W[n_nodes, i, k] = Pnode[i, k] - D_acc[i, k] - s
        # ---------------- measurements
        m = 0
        do_zupt = use[3] == 1 and zupt[ep]
        vb0 = acc_vbx / acc_dt
        if do_zupt:
            for i in range(3):
                idx[m] = OBS_ZUPT + i
                zz[m] = v[i]
                rr[m] = sig_zupt * sig_zupt
                glo[m] = -gate
                ghi[m] = gate
                m += 1
        else:
            if use[0] == 1 and odo_ok[ep]:
                idx[m] = OBS_ODO
                # wheel contact point: v_b + omega_b x r (omega: mean compensated rate of the epoch;
                # in reverse time both v and omega change sign, so the term keeps its form)
                wxr = (acc_th[1] * gates[7] - acc_th[2] * gates[6]) / acc_dt
                zz[m] = vb0 + wxr - odo_v[ep] / (1.0 + kodo)
                rr[m] = sig_odo * sig_odo
                glo[m] = gates[0]
                ghi[m] = gates[1]
                if odo_rej_s > gates[3]:
                    # rejected for too long: re-admit with inflated variance (divergence guard)
                    rr[m] *= gates[4]
                    glo[m] = -1e300
                    ghi[m] = 1e300
                m += 1
            if use[1] == 1:
                vby = C[0, 1] * v[0] + C[1, 1] * v[1] + C[2, 1] * v[2]
                vbz = C[0, 2] * v[0] + C[1, 2] * v[1] + C[2, 2] * v[2]
                idx[m] = OBS_NHC_Y
                zz[m] = vby
                rr[m] = sig_nhc * sig_nhc
                glo[m] = -gate
                ghi[m] = gate
                m += 1
                idx[m] = OBS_NHC_Z
                zz[m] = vbz
                rr[m] = sig_nhc * sig_nhc
                glo[m] = -gate
                ghi[m] = gate
                m += 1
        for i in range(3):
            vv[i] = v[i]
        if n_pcol >= 5:
            # a_b / g = (a_x, omega_z v_x, -omega_y v_x) / g with the navigator's forward speed
            vbx = (C[0, 0] * v[0] + C[1, 0] * v[1] + C[2, 0] * v[2]) / PEND_G
            vv[3] = pend[ep, 2]
            vv[4] = pend[ep, 4] * vbx
            vv[5] = -pend[ep, 3] * vbx
        if use[2] == 1 and pend_ok[ep]:
            # the pendulums hang along f_b / g = C[2, :] + a_b / g (a_b from odometer + gyros)
            b1c = math.atan2(C[2, 0] + vv[3], C[2, 2] + vv[5])
            b2c = math.atan2(C[2, 1] + vv[4], C[2, 2] + vv[5])
            idx[m] = OBS_B1
            zz[m] = (pend[ep, 0] - b1c + math.pi) % (2.0 * math.pi) - math.pi
            rr[m] = sig_b1 * sig_b1
            glo[m] = -gate
            ghi[m] = gate
            m += 1
            idx[m] = OBS_B2
            zz[m] = (pend[ep, 1] - b2c + math.pi) % (2.0 * math.pi) - math.pi
            rr[m] = sig_pend * sig_pend
            glo[m] = -gate
            ghi[m] = gate
            m += 1
        if use[4] == 1 and mark_ok[ep]:
            mr, nr = _radii(llh[0])
            for i in range(3):
                idx[m] = OBS_MARK + i
                zz[m] = llh[i] - mark[ep, i]
                glo[m] = -gates[8]
                ghi[m] = gates[8]
                m += 1
            rr[m - 3] = (mark_sig[ep, 0] / (mr + llh[2])) ** 2
            rr[m - 2] = (mark_sig[ep, 1] / ((nr + llh[2]) * math.cos(llh[0]))) ** 2
            rr[m - 1] = mark_sig[ep, 2] ** 2
        for a in range(N_OBS):
            flag_out[ep, a] = 0
            nrm_out[ep, a] = 0.0
        # ---------------- update
        nc = 0
        if mode == 0:
            ms = 0
            if m > 0:
                nc = 0 if (use[4] == 1 and mark_ok[ep]) else n_cons
                _consider_save(xm, Pm, cons, nc, kx_cons, kP_cons)
                ms = ukf_update(xm, Pm, naug, sqrt_c, wm0, wc0, wi, C, vv, idx, m, zz, rr, glo, ghi,
                                Zs, zhat, Pzz, Pxz, Lz, u, sel, nrm, xs, hv, R3, Ct, KT, Lm, xo)
                _consider_restore(xo, Pm, cons, nc, kx_cons, kP_cons)
                for a in range(m):
                    nrm_out[ep, idx[a]] = nrm[a]
                    flag_out[ep, idx[a]] = 1 if sel[a] == 1 else 2
            else:
                for i in range(nx):
                    xo[i] = xm[i]
            if smooth and ms > 0 and not is_node:
                # L = C Pm_prior^-1 Pxz_s  (Lm = chol(Pm_prior), left by ukf_update)
                for aa in range(ms):
                    for i in range(nx):
                        colv[i] = Pxz[i, aa]
                    chol_solve_vec(Lm, colv, colv, nx)
                    for i in range(nx):
                        s = 0.0
                        for c in range(nx):
                            s += Cs[i, c] * colv[c]
                        Lc[i, aa] = s
                # a += L u ; D += L Pzz^-1 L^T ; C -= L K^T
                for i in range(nx):
                    s = 0.0
                    for aa in range(ms):
                        s += Lc[i, aa] * u[aa]
                    a_acc[i] += s
                for i in range(nx):
                    for aa in range(ms):
                        hv[aa] = Lc[i, aa]
                    chol_solve_vec(Lz, hv, hv, ms)
                    for aa in range(ms):
                        Lp[aa, i] = hv[aa]
                for i in range(nx):
                    for k in range(nx):
                        s2 = 0.0
                        for aa in range(ms):
                            s2 += Lc[i, aa] * KT[aa, k]
                        Cs[i, k] -= s2
                    for k in range(i, nx):
                        s = 0.0
                        for aa in range(ms):
                            s += Lc[i, aa] * Lp[aa, k]
                        D_acc[i, k] += s
            for i in range(nx):
                x[i] = xo[i]
                for k in range(nx):
                    P[i, k] = Pm[i, k]
        else:
            for i in range(nx):
                x[i] = xm[i]
                for k in range(nx):
                    P[i, k] = Pm[i, k]
            if m > 0:
                observe_jacobian(C, vv, H)
                nc = 0 if (use[4] == 1 and mark_ok[ep]) else n_cons
                for a in range(m):
                    o = idx[a]
                    _consider_save(x, P, cons, nc, kx_cons, kP_cons)
                    qn, S, ok = ekf_update_scalar(x, P, H[o], zz[a], rr[a], glo[a], ghi[a], ph, False)
                    _consider_restore(x, P, cons, nc, kx_cons, kP_cons)
                    nrm_out[ep, o] = qn
                    flag_out[ep, o] = 1 if ok else 2
                    if ok and smooth and not is_node:
                        # L = C h^T ; a += L nu/S ; D += L L^T/S ; C -= L (ph/S)^T
                        hn = 0
                        for k in range(nx):
                            if H[o, k] != 0.0:
                                hidx[hn] = k
                                hn += 1
                        for i in range(nx):
                            s = 0.0
                            for b in range(hn):
                                s += Cs[i, hidx[b]] * H[o, hidx[b]]
                            colv[i] = s
                        iS = 1.0 / S
                        g = qn * math.sqrt(S) * iS
                        for i in range(nx):
                            a_acc[i] += colv[i] * g
                            ci = colv[i] * iS
                            for k in range(nx):
                                Cs[i, k] -= ci * ph[k]
                            for k in range(i, nx):
                                D_acc[i, k] += ci * colv[k]
                symmetrize(P, nx)
        if flag_out[ep, OBS_ODO] == 2:
            odo_rej_s += acc_dt
        elif flag_out[ep, OBS_ODO] == 1:
            odo_rej_s = 0.0
        # ---------------- node: finish (a' = a + J dx) and start the next chunk
        if smooth and is_node:
            for i in range(nx):
                s = 0.0
                for c in range(nx):
                    s += node_J[n_nodes, i, c] * x[c]
                node_a[n_nodes, i] += s
            n_nodes += 1
            node_epoch[n_nodes] = ep
            for i in range(nx):
                a_acc[i] = 0.0
                for k in range(nx):
                    Pnode[i, k] = P[i, k]
                    Cs[i, k] = P[i, k]
                    D_acc[i, k] = 0.0
        # ---------------- closed-loop feedback and reset
        _quat_apply_rotvec(q, x[0], x[1], x[2])
        for i in range(3):
            v[i] -= x[3 + i]
            llh[i] -= x[6 + i]
            bg[i] += x[9 + i]
            ba[i] += x[12 + i]
        if nx > 15:
            kodo += x[15]
        _store(ep, q, v, llh, bg, ba, kodo, x, P, nav_out, bias_out, dx_out, dP_out)
        # the bias change applies to the previous increments too
        for i in range(3):
            thp[i] -= x[9 + i] * dt
            vlp[i] -= x[12 + i] * dt
        for i in range(nx):
            x[i] = 0.0
        for i in range(3):
            acc_f[i] = 0.0
            acc_v[i] = 0.0
            acc_th[i] = 0.0
        acc_vbx = 0.0
        acc_dt = 0.0
    for i in range(nx):
        for k in range(nx):
            P_last[i, k] = P[i, k]
    return n_nodes


@numba.njit(cache=True)
def _store(ep, q, v, llh, bg, ba, kodo, x, P, nav_out, bias_out, dx_out, dP_out):
    for i in range(4):
        nav_out[ep, i] = q[i]
    for i in range(3):
        nav_out[ep, 4 + i] = v[i]
        nav_out[ep, 7 + i] = llh[i]
        bias_out[ep, i] = bg[i]
        bias_out[ep, 3 + i] = ba[i]
    bias_out[ep, 6] = kodo
    nx = x.shape[0]
    for i in range(nx):
        dx_out[ep, i] = x[i]
        dP_out[ep, i] = P[i, i]
