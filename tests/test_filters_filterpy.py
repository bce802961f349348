"""The production (numba) UKF and EKF steps against filterpy, step for step, on the seed's model.

filterpy's UnscentedKalmanFilter runs on the explicitly augmented 21-state model
([15 error states, 6 process-noise states], fx = [Phi x + Gam w, 0], Q = blockdiag(Q_add, Qw),
MerweScaledSigmaPoints(21, alpha=0.01, beta=2, kappa=0)) with an independent scipy implementation
of the nonlinear observations; its KalmanFilter runs the linearised model. Our side runs the
production stages (``stages.ukf_update`` with the generated ``predict_points`` of the registry's
observation modules; ``stages.ekf_update`` semantics through ``ekf_update_scalar`` with the
modules' Jacobian rows), with the default acceleration-compensated pendulum model (u = a_b / g of
the trajectory) and with the seed's static one.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import block_diag
from filterpy.kalman import UnscentedKalmanFilter, MerweScaledSigmaPoints, KalmanFilter

from navcore import rotations as rot
from estimator import errormodel as em
from estimator import kernels
from estimator.ukf import ukf_weights, ukf_predict
from estimator.ekf import ekf_predict, ekf_update_scalar, EKFWork
from estimator.filter_linalg import chol_lower
from estimator.kernels import jacobian_np, observe_np
from estimator.observations import layout
from estimator.runner import initial_covariance, loop_parameters
from estimator.stages import make_work, ukf_update

from test_filters_common import truth_and_ideal, MATCHED_NOISE, matched_config, synth_logs, nav_errors
from test_errormodel import SEED as OBS, _observe_independent

DT = 0.01
LAY = layout()
PEND_AUX = LAY.aux0[LAY.index("pendulum")]


class _OurUKF:
    """The production UKF update on the seed's five observations (odometer, NHC y/z, B1, B2)."""

    def __init__(self, nx=15):
        self.w = make_work(nx, LAY.n_slots, len(LAY.observations), LAY.n_aux, LAY.n_mem)
        self.lp = loop_parameters(matched_config(), nx, 0, 1, 1.0, 0)
        self.mod = kernels.kernel(LAY, "ukf")
        self.active = np.zeros(len(LAY.observations), np.int64)
        for name in ("odometer", "nhc", "pendulum"):
            self.active[LAY.index(name)] = 1

    def predict(self, x, P, Phi, Gam, qwd, qa):
        w, lp = self.w, self.lp
        ukf_predict(x, P, Phi, Gam, qwd, qa, (lp.sqrt_c, lp.wm0, lp.wc0, lp.wi), (w.L, w.Y, w.chi0), w.xm, w.Pm)

    def update(self, C, v, z, r):
        """v: velocity, or [velocity, u] (the pendulums' a_b / g); returns (x, P, accepted)."""
        w = self.w
        w.C_nb[:, :] = C
        w.v_n[:] = v[:3]
        w.aux[PEND_AUX:PEND_AUX + 3] = v[3:6] if len(v) >= 6 else 0.0
        w.active[:] = self.active
        m = len(OBS)
        w.row_slot[:m] = OBS
        w.row_z[:m] = z
        w.row_r[:m] = r
        w.row_lo[:m] = -np.inf
        w.row_hi[:m] = np.inf
        chol_lower(w.Pm, w.Lm, w.xm.shape[0])
        self.mod.predict_points(w, m, self.lp)
        ms = ukf_update(w, m, self.lp, 0)
        return w.x_out.copy(), w.Pm.copy(), ms


def _sequence(n_steps, seed=0, att_sigma_deg=(1.0, 1.0, 3.0), pendulum_accel=True):
    """Model matrices along the 'short' trajectory at 100 Hz, a simulated true error state and
    measurements from the nonlinear observation function (pendulums with the trajectory's
    kinematic acceleration u = a_b / g when ``pendulum_accel``, the default estimator model)."""
    truth, imu = truth_and_ideal("short")
    k = np.arange(1500, 1500 + 2 * n_steps, 2)
    cfg = matched_config()
    P0 = initial_covariance(cfg, truth["lat_rad"][k[0]], truth["height_m"][k[0]])
    P0[:3, :3] = np.diag(np.deg2rad(att_sigma_deg) ** 2)
    qw, qa = em.process_noise(MATCHED_NOISE, DT)
    r = np.array([MATCHED_NOISE.odometer_mps, MATCHED_NOISE.nhc_mps, MATCHED_NOISE.nhc_mps,
                  MATCHED_NOISE.pendulum_rad, MATCHED_NOISE.pendulum_rad]) ** 2
    rng = np.random.default_rng(seed)
    xt = rng.multivariate_normal(np.zeros(15), P0)
    steps = []
    for j in k:
        q = np.array([truth[f"q_{a}"][j] for a in "xyzw"])
        C = rot.dcm_from_quat(q)
        v = np.array([truth["vel_e_mps"][j], truth["vel_n_mps"][j], truth["vel_u_mps"][j]])
        llh = np.array([truth["lat_rad"][j], truth["lon_rad"][j], truth["height_m"][j]])
        fn = C @ np.array([truth["f_b_x_mps2"][j], truth["f_b_y_mps2"][j], truth["f_b_z_mps2"][j]])
        if pendulum_accel:
            a_n = np.array([truth["acc_e_mps2"][j], truth["acc_n_mps2"][j], truth["acc_u_mps2"][j]])
            v = np.concatenate([v, C.T @ a_n / 9.80665])
        F, G = em.continuous_model(C, v, llh, fn)
        Phi, Gam = em.discrete_model(F, G, DT)
        xt = Phi @ xt + Gam @ rng.normal(0, np.sqrt(np.diag(qw))) + rng.normal(0, np.sqrt(np.diag(qa)))
        z = _observe_independent(xt, C, v)[OBS] + rng.normal(0, np.sqrt(r))
        steps.append((Phi, Gam, C, v, z))
    return P0, qw, qa, r, steps


def _norm_diff(x1, P1, x2, P2):
    s = np.sqrt(np.diag(P2))
    return np.max(np.abs(x1 - x2) / s), np.max(np.abs(P1 - P2) / np.outer(s, s))


def _filterpy_ukf(P0, qw, qa, r):
    cur = {}

    def fx(xa, dt):
        return np.concatenate([cur["Phi"] @ xa[:15] + cur["Gam"] @ xa[15:], np.zeros(6)])

    def hx(xa):
        return _observe_independent(xa[:15], cur["C"], cur["v"])[OBS]

    pts = MerweScaledSigmaPoints(21, alpha=0.01, beta=2.0, kappa=0.0)
    fp = UnscentedKalmanFilter(dim_x=21, dim_z=5, dt=DT, hx=hx, fx=fx, points=pts)
    fp.x = np.zeros(21)
    fp.P = block_diag(P0, qw)
    fp.Q = block_diag(qa, qw)
    fp.R = np.diag(r)
    return fp, cur, pts


@pytest.mark.parametrize("att_sigma_deg,pendulum_accel", [((0.2, 0.2, 1.0), True), ((1.0, 1.0, 3.0), True),
                                                          ((1.0, 1.0, 3.0), False)])
def test_ukf_matches_filterpy_ukf_1000_steps(att_sigma_deg, pendulum_accel):
    """Step-for-step agreement over 1000 steps (10 s at the seed's 0.01 s).

    With alpha = 0.01 the UT weights are ~1e4, so the result is sensitive to ulp-level
    differences (here: the two Cholesky implementations' summation order): filterpy against
    *itself* with P0 perturbed by one ulp drifts apart by ~2e-9 sigma in 1000 steps. The test
    asserts our difference from filterpy is within 3x that floor (below 3e-8 sigma per component)
    and below 1e-9 relative (difference norm over state norm, in sigma units); covariances agree
    to 1e-9 of sigma_i sigma_j."""
    P0, qw, qa, r, steps = _sequence(1000, att_sigma_deg=att_sigma_deg, pendulum_accel=pendulum_accel)
    nx, naug = 15, 21
    fp, cur, pts = _filterpy_ukf(P0, qw, qa, r)
    rng = np.random.default_rng(0)
    fq, curq, _ = _filterpy_ukf(P0 * (1 + np.diag(rng.choice([-1.0, 1.0], 15)) * 1.2e-16), qw, qa, r)
    sqrt_c, wm0, wc0, wi = ukf_weights(naug, 0.01, 2.0, 0.0)
    assert wm0 == pytest.approx(pts.Wm[0], rel=1e-14) and wc0 == pytest.approx(pts.Wc[0], rel=1e-14)
    assert wi == pytest.approx(pts.Wm[1], rel=1e-14) and wm0 == pytest.approx(1 - 1 / 0.01 ** 2, rel=1e-12)
    ours = _OurUKF(nx)
    x = np.zeros(nx)
    P = P0.copy()
    qwd = np.ascontiguousarray(np.diag(qw))
    worst_x = worst_P = worst_rel = worst_floor = worst_norm = 0.0
    for Phi, Gam, C, v, z in steps:
        for f, c in ((fp, cur), (fq, curq)):
            c.update(Phi=Phi, Gam=Gam, C=C, v=v)
            f.predict()
            f.update(z)
        ours.predict(x, P, Phi, Gam, qwd, qa)
        x, P, ms = ours.update(C, v, z, r)
        assert ms == 5
        dx, dP = _norm_diff(x, P, fp.x[:15], fp.P[:15, :15])
        worst_x, worst_P = max(worst_x, dx), max(worst_P, dP)
        worst_floor = max(worst_floor, _norm_diff(fq.x[:15], fq.P[:15, :15], fp.x[:15], fp.P[:15, :15])[0])
        s = np.sqrt(np.diag(fp.P[:15, :15]))
        worst_norm = max(worst_norm, np.linalg.norm((x - fp.x[:15]) / s) / np.linalg.norm(fp.x[:15] / s))
        big = np.abs(fp.P[:15, :15]) > 1e-6 * np.outer(s, s)
        worst_rel = max(worst_rel, np.max(np.abs(P - fp.P[:15, :15])[big] / np.abs(fp.P[:15, :15])[big]))
    print(f"UKF vs filterpy over 1000 steps (att sigma {att_sigma_deg} deg, pendulum accel {pendulum_accel}): max |dx|/sigma {worst_x:.2e} "
          f"(filterpy 1-ulp floor {worst_floor:.2e}), relative ||dx||/||x|| {worst_norm:.2e}, "
          f"max |dP|/(sigma sigma) {worst_P:.2e}, max relative dP {worst_rel:.2e}")
    assert worst_x < max(3 * worst_floor, 1e-10) and worst_x < 3e-8
    assert worst_norm < 1e-9
    assert worst_P < 1e-9 and worst_rel < 1e-5
    # the filter did learn something (not a trivially passing comparison)
    assert np.sqrt(P[0, 0]) < 0.5 * np.sqrt(P0[0, 0]) and np.sqrt(P[12, 12]) < 0.5 * np.sqrt(P0[12, 12])


@pytest.mark.parametrize("pendulum_accel", [True, False])
def test_ekf_matches_filterpy_kalmanfilter_1000_steps(pendulum_accel):
    P0, qw, qa, r, steps = _sequence(1000, seed=1, pendulum_accel=pendulum_accel)
    nx = 15
    kf = KalmanFilter(dim_x=nx, dim_z=5)
    kf.x = np.zeros(nx)
    kf.P = P0.copy()
    w = EKFWork(nx)
    x = np.zeros(nx)
    P = P0.copy()
    qwd = np.ascontiguousarray(np.diag(qw))
    worst_x = worst_P = 0.0
    for Phi, Gam, C, v, z in steps:
        H = jacobian_np(C, v)[OBS]
        kf.F = Phi
        kf.Q = Gam @ qw @ Gam.T + qa
        kf.predict()
        kf.update(z, R=np.diag(r), H=H)
        ekf_predict(x, P, Phi, Gam, qwd, qa, w.T1, w.Pm, w.xm)
        x = w.xm.copy()
        P = w.Pm.copy()
        for a in range(5):
            _, _, ok = ekf_update_scalar(x, P, np.ascontiguousarray(H[a]), z[a], r[a], -np.inf, np.inf, w.ph, False)
            assert ok
        dx, dP = _norm_diff(x, P, kf.x, kf.P)
        worst_x, worst_P = max(worst_x, dx), max(worst_P, dP)
    print(f"EKF vs filterpy KalmanFilter: max |dx|/sigma {worst_x:.2e}, max |dP|/(sigma sigma) {worst_P:.2e}")
    assert worst_x < 1e-9 and worst_P < 1e-9


def test_ekf_and_ukf_agree_on_a_near_linear_case():
    """Small attitude errors: the observations are nearly linear, so the two filters agree."""
    P0, qw, qa, r, steps = _sequence(1000, seed=2, att_sigma_deg=(0.05, 0.05, 0.2))
    wu = _OurUKF(15)
    we = EKFWork(15)
    xu = np.zeros(15)
    Pu = P0.copy()
    xe = np.zeros(15)
    Pe = P0.copy()
    qwd = np.ascontiguousarray(np.diag(qw))
    worst_x = worst_s = 0.0
    for Phi, Gam, C, v, z in steps:
        C = np.ascontiguousarray(C)
        wu.predict(xu, Pu, Phi, Gam, qwd, qa)
        xu, Pu, _ = wu.update(C, v, z, r)
        ekf_predict(xe, Pe, Phi, Gam, qwd, qa, we.T1, we.Pm, we.xm)
        xe, Pe = we.xm.copy(), we.Pm.copy()
        # open loop (no feedback here), so the EKF linearises about its prediction x0:
        # z - h(x) ~ (z - h(x0) + H(x0) x0) - H(x0) x
        x0 = xe.copy()
        H = np.zeros((5, 15))
        for i in range(15):
            d = np.zeros(15)
            d[i] = 1e-6 * max(np.sqrt(Pe[i, i]), 1e-12)
            H[:, i] = (observe_np(x0 + d, C, v)[OBS] - observe_np(x0 - d, C, v)[OBS]) / (2 * d[i])
        zl = z - observe_np(x0, C, v)[OBS] + H @ x0
        for a in range(5):
            ekf_update_scalar(xe, Pe, np.ascontiguousarray(H[a]), zl[a], r[a], -np.inf, np.inf, we.ph, False)
        s = np.sqrt(np.diag(Pu))
        worst_x = max(worst_x, np.max(np.abs(xu - xe) / s))
        worst_s = max(worst_s, np.max(np.abs(np.sqrt(np.diag(Pe)) / s - 1)))
    print(f"EKF vs UKF near-linear: max |dx|/sigma {worst_x:.2e}, max sigma ratio - 1 {worst_s:.2e}")
    assert worst_x < 0.01 and worst_s < 0.01


def test_closed_loop_ekf_and_ukf_agree_end_to_end():
    from estimator.runner import estimate
    logs, init, truth, _ = synth_logs(11)
    sols = {f: estimate(logs, init, matched_config(filter=f, smooth=False), unaided=False) for f in ("ukf", "ekf")}
    eu, su = nav_errors(sols["ukf"].table, truth)
    ee, se = nav_errors(sols["ekf"].table, truth)
    late = slice(len(su) // 10, None)
    ratio = np.abs(se[late] / su[late] - 1)
    print("closed-loop sigma ratio |ekf/ukf - 1| max", ratio.max(0).round(4))
    assert np.all(ratio.max(0) < 0.01)
    assert np.max(np.abs(eu - ee)[late] / su[late]) < 0.1
