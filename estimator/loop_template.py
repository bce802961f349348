"""The closed-loop filter's epoch loop (template).

``estimator.kernels`` writes one module per observation set and filter: its generated dispatch
section (``build_rows``, ``predict_points``, ``jacobian_rows``, ``after_update``: one call per
registered observation, see ``estimator.observations``), then this file's text, then the line
that picks ``_predict`` / ``_update`` (UKF or EKF), so only the filter a run uses is compiled.
Everything numerical lives in ``estimator.stages`` and the observation modules; this file only
says in which order the stages run.

Per IMU sample k0+1 .. N-1: ``imu_sample`` (bias-compensated increments -> mechanization, 200 Hz).
Every ``dec`` samples (an epoch, 100 Hz by default; epoch 0 = the initial state, no update):
model (F, G, Phi, Gam) -> prediction -> smoother chunk bookkeeping -> the observations' candidate
rows (re-admitted after a long rejection, the covariance widened to make them consistent) -> update (UKF: predictions at
sigma points; EKF: Jacobian rows, sequential scalars) -> per-observation bookkeeping -> smoother node -> closed-loop feedback into the navigator and
biases -> store -> reset of the error state.
"""
from estimator.filter_linalg import chol_lower, symmetrize
from estimator.stages import (clear_epoch_outputs, ekf_start, ekf_update_row, epoch_model, epoch_reset, feedback,
                              imu_sample, loop_start, mark_readmitted, predict_ekf, predict_ukf, readmit_inflate, readmit_rows,  # noqa: F401 (predict_*: bound by the generated last line)
                              rejection_timers, smoother_close_node, smoother_open_node, smoother_propagate,
                              smoother_reset, smoother_sums_ekf, smoother_sums_ukf, store, ukf_finish, ukf_update)
from navcore.jit import jit

# The generated dispatch section defines build_rows, predict_points, jacobian_rows, after_update;
# the generated last line binds _predict, _update.


@jit
def update_ukf(w, out, ep, m, lp, nc, sums):
    """UKF measurement update of the epoch's m candidate rows (sigma points redrawn from the
    prediction; observations evaluated at each point by the generated ``predict_points``);
    sums: add the accepted rows to the smoother's chunk sums."""
    if m > 0:
        # widen the prediction for the re-admitted rows (Jacobian rows evaluated once, if any)
        have_h = False
        for a in range(m):
            if w.row_readmit[a] == 1:
                if not have_h:
                    jacobian_rows(w)  # noqa: F821 (generated)
                    have_h = True
                readmit_inflate(w, w.Pm, w.xm, a, w.row_slot[a], nc)
        chol_lower(w.Pm, w.Lm, w.xm.shape[0])
        predict_points(w, m, lp)  # noqa: F821 (generated)
        ms = ukf_update(w, m, lp, nc)
        if SMOOTH:  # noqa: F821 (generated)
            if sums and ms > 0:
                smoother_sums_ukf(w, ms)
    else:
        for i in range(w.xm.shape[0]):
            w.x_out[i] = w.xm[i]
    ukf_finish(w, out, ep, m)


@jit
def update_ekf(w, out, ep, m, lp, nc, sums):
    """EKF update: the active observations' Jacobian rows at x = 0, then sequential scalars (each
    accepted row added to the smoother's chunk sums when sums)."""
    ekf_start(w)
    if m > 0:
        jacobian_rows(w)  # noqa: F821 (generated)
        for a in range(m):
            q, S, ok = ekf_update_row(w, out, ep, a, nc)
            if SMOOTH:  # noqa: F821 (generated)
                if ok and sums:
                    smoother_sums_ekf(w, w.row_slot[a], q, S)
        symmetrize(w.P, w.x.shape[0])


@jit
def run_loop(imu, init, lp, data, par, use, w, out, state):
    """Run the closed-loop filter over IMU samples lp.k0 .. N-1, in pieces: this call runs the
    samples state[0] .. lp.k_stop - 1 (state = int64 [next sample, epoch, smoother nodes]; all
    zero = the start of a run) and leaves the state for the next call, so that a caller can report
    progress; the answer does not depend on the pieces. Returns the number of smoother nodes.
    imu: stages.ImuInput; init: stages.InitState; lp: stages.LoopPar; data / par: the observations'
    per-epoch data and parameter records (registry order); use: int64 per observation (1 = on);
    w: stages.Work; out: stages.LoopOut (filled)."""
    n_ep = out.nav.shape[0]
    nx = w.x.shape[0]
    n_imu = imu.time_s.shape[0]
    if state[0] == 0:
        loop_start(w, init, out, lp, imu)
        if SMOOTH:  # noqa: F821 (generated)
            out.node_epoch[0] = 0
            smoother_reset(w)
        clear_epoch_outputs(out, state[1])
        state[0] = lp.k0 + 1
    ep = state[1]
    n_nodes = state[2]
    k_stop = min(lp.k_stop, n_imu)
    for kk in range(state[0], k_stop):
        dt = imu_sample(w, imu, kk, lp.w_sign)
        if (kk - lp.k0) % lp.dec != 0:
            continue
        ep += 1
        if ep >= n_ep:
            k_stop = n_imu          # the last epoch is done: the run is over
            break
        epoch_model(w, lp, imu, ep)
        _predict(w, lp)  # noqa: F821 (generated)
        is_node = False
        if SMOOTH:  # noqa: F821 (generated)
            smoother_propagate(w)
            is_node = (ep % lp.node_every == 0) or (ep == n_ep - 1)
            if is_node:
                smoother_open_node(w, out, n_nodes)
        m, release = build_rows(ep, w, data, par, use)  # noqa: F821 (generated)
        readmit_rows(w, m, lp)
        clear_epoch_outputs(out, ep)
        nc = 0 if release else lp.n_consider
        _update(w, out, ep, m, lp, nc, not is_node)  # noqa: F821 (generated)
        after_update(ep, w, out, par)  # noqa: F821 (generated)
        rejection_timers(w, out, ep)
        mark_readmitted(w, out, ep, m)
        if SMOOTH:  # noqa: F821 (generated)
            if is_node:
                n_nodes = smoother_close_node(w, out, n_nodes, ep)
        feedback(w)
        store(w, out, ep)
        epoch_reset(w, dt)
    state[0] = k_stop
    state[1] = ep
    state[2] = n_nodes
    if k_stop >= n_imu:
        for i in range(nx):
            for k in range(nx):
                out.P_last[i, k] = w.P[i, k]
    return n_nodes
