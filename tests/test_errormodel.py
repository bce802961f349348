"""The psi-angle error model against the real (nonlinear) mechanization, the observation
functions against independent formulas, and the noise-model files."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from navcore import geodesy as geo
from navcore import rotations as rot
from navcore.errors import InputError
from estimator import errormodel as em
from estimator.config import NoiseModel, EstimatorConfig
from estimator.kernels import jacobian_np, observe_np
from estimator.mechanization import NavState, integrate
from estimator.observations import layout

from test_filters_common import truth_and_ideal


def _state_at(truth, k):
    q = np.array([truth[f"q_{a}"][k] for a in "xyzw"])
    v = np.array([truth["vel_e_mps"][k], truth["vel_n_mps"][k], truth["vel_u_mps"][k]])
    llh = np.array([truth["lat_rad"][k], truth["lon_rad"][k], truth["height_m"][k]])
    return q, v, llh


def _err(run, truth, k_run, k_truth):
    """Error state components (psi, dv, dpos) of run row k_run against truth row k_truth."""
    qt, vt, llht = _state_at(truth, k_truth)
    qc = run["q_nb"][k_run]
    psi = rot.rotvec_from_quat(rot.quat_multiply(qt, rot.quat_conj(qc)))
    dv = run["vel_n"][k_run] - vt
    dp = np.array([run["lat_rad"][k_run], run["lon_rad"][k_run], run["height_m"][k_run]]) - llht
    return np.concatenate([psi, dv, dp])


@pytest.mark.parametrize("which", ["attitude", "velocity", "position", "gyro_bias", "accel_bias"])
def test_error_model_predicts_mechanization_differences(which):
    """Perturb the initial state (or the biases) of the real strapdown navigator; the discrete
    psi-angle model Phi, propagated along the same (turning, climbing) trajectory, predicts the
    resulting error growth over 20 s to within a few per cent (second-order terms)."""
    truth, imu = truth_and_ideal("short")
    t = imu["time_s"]
    k0 = int(np.searchsorted(t, 12.0))          # moving, entering the bend
    k1 = k0 + 4000                              # 20 s at 200 Hz
    th = np.stack([imu[f"dtheta_{a}_rad"] for a in "xyz"], 1)[k0:k1 + 1]
    dv = np.stack([imu[f"dvel_{a}_mps"] for a in "xyz"], 1)[k0:k1 + 1]
    q0, v0, llh0 = _state_at(truth, k0)
    x0 = np.zeros(15)
    gb = np.zeros(3)
    ab = np.zeros(3)
    if which == "attitude":
        x0[0:3] = [2e-3, -1.5e-3, 3e-3]
    elif which == "velocity":
        x0[3:6] = [0.02, -0.01, 0.015]
    elif which == "position":
        m, n = geo.radii(llh0[0])
        x0[6:9] = [1.0 / m, -1.5 / (n * math.cos(llh0[0])), 0.8]
    elif which == "gyro_bias":
        x0[9:12] = np.deg2rad([30.0, -20.0, 25.0]) / 3600
        gb = -x0[9:12]                          # computed rate = true + eps
    else:
        x0[12:15] = [2e-3, -3e-3, 2.5e-3]
        ab = -x0[12:15]
    # perturbed initial nav state: computed = true + error (attitude: C_true = R(psi) C_c)
    qc = rot.quat_multiply(rot.quat_from_rotvec(-x0[0:3]), q0)
    init = NavState(t[k0], llh0[0] + x0[6], llh0[1] + x0[7], llh0[2] + x0[8], v0 + x0[3:6], qc)
    run = integrate(t[k0:k1 + 1], th, dv, init, gb, ab)
    # nominal (unperturbed) run: the mechanization's own discretisation error is removed by
    # differencing against it instead of against the analytic truth
    nom = integrate(t[k0:k1 + 1], th, dv, NavState(t[k0], *llh0, v0, q0))
    # the psi angle is the attitude error against the nav frame at the *computed* position:
    # psi = phi - dtheta, dtheta = [-dlat, dlon cos(lat), dlon sin(lat)] (tilt of that frame)
    def dtheta(xx, lat):
        return np.array([-xx[6], xx[7] * math.cos(lat), xx[7] * math.sin(lat)])

    # propagate the error model at 100 Hz along the nominal run
    x = x0.copy()
    x[0:3] -= dtheta(x0, llh0[0])
    for j in range(0, k1 - k0, 2):
        C = rot.dcm_from_quat(nom["q_nb"][j])
        fn = C @ (dv[j + 1] + dv[j + 2]) / (t[k0 + j + 2] - t[k0 + j])
        llh = np.array([nom["lat_rad"][j], nom["lon_rad"][j], nom["height_m"][j]])
        F, G = em.continuous_model(C, nom["vel_n"][j], llh, fn)
        Phi, _ = em.discrete_model(F, G, t[k0 + j + 2] - t[k0 + j])
        x = Phi @ x
    e_run = np.concatenate([
        rot.rotvec_from_quat(rot.quat_multiply(nom["q_nb"][-1], rot.quat_conj(run["q_nb"][-1]))),
        run["vel_n"][-1] - nom["vel_n"][-1],
        [run["lat_rad"][-1] - nom["lat_rad"][-1], run["lon_rad"][-1] - nom["lon_rad"][-1],
         run["height_m"][-1] - nom["height_m"][-1]]])
    m, n = geo.radii(llh0[0])
    scale = np.array([1, 1, 1, 1, 1, 1, m, n * math.cos(llh0[0]), 1.0])   # position in metres
    xb = x[:9].copy()
    xb[0:3] += dtheta(x, nom["lat_rad"][-1])
    a, b = e_run * scale, xb * scale
    # each group agrees to 3 % of its own magnitude, or within an absolute floor (the psi-angle
    # model ignores the ~1e-7 rad tilt of the local frame per metre of position error)
    assert np.linalg.norm(a) > 0
    for sl, floor in ((slice(0, 3), 1e-6), (slice(3, 6), 1e-5), (slice(6, 9), 1e-3)):
        mag = np.linalg.norm(a[sl])
        assert np.linalg.norm(a[sl] - b[sl]) < 0.03 * mag + floor, (which, sl, a[sl], b[sl])
    print(which, a, b)


def test_discretisation_matches_matrix_exponential():
    truth, _ = truth_and_ideal("short")
    q, v, llh = _state_at(truth, 3000)
    C = rot.dcm_from_quat(q)
    F, G = em.continuous_model(C, v, llh, np.array([0.3, -0.2, 9.8]), tau_g=300.0, tau_a=100.0)
    for dt in (0.01, 0.1):
        Phi, Gam = em.discrete_model(F, G, dt)
        E = expm(F * dt)
        assert np.abs(Phi - E).max() < (np.abs(F).max() * dt) ** 3
    # noise coefficient: integral of expm(F s) G ds by Simpson
    dt = 0.01
    Phi, Gam = em.discrete_model(F, G, dt)
    ss = np.linspace(0, dt, 21)
    vals = np.array([expm(F * s) @ G for s in ss])
    integ = (vals[0] + vals[-1] + 4 * vals[1:-1:2].sum(0) + 2 * vals[2:-1:2].sum(0)) * (ss[1] - ss[0]) / 3
    # second-order accurate: the neglected term is F^2 G dt^3 / 6
    assert np.abs(Gam - integ).max() < 0.2 * np.abs(F @ F @ G).max() * dt ** 3
    assert np.abs(Gam - integ).max() < 1e-4 * np.abs(integ).max()


LAY = layout()
SLOT = {name: i for i, name in enumerate(LAY.slot_names)}
SEED = [SLOT[n] for n in ("odometer", "nhc_y", "nhc_z", "pendulum_b1", "pendulum_b2")]   # the seed's five
PEND = [SLOT["pendulum_b1"], SLOT["pendulum_b2"]]


def _observe_independent(x, C, v):
    """Independent numpy/scipy implementation of the observations (registry slot order), with the
    pendulums hanging along f_b / g = C[2, :] + u, u = v[3:6] (the default, acceleration-compensated
    model; u = 0 when v has only the velocity)."""
    v = np.asarray(v, float)
    u = v[3:6] if len(v) >= 6 else np.zeros(3)
    v = v[:3]
    Ct = Rotation.from_rotvec(x[:3]).as_matrix() @ C
    vt = v - x[3:6]
    vbc = C.T @ v
    vbt = Ct.T @ vt
    dk = x[15] if len(x) > 15 else 0.0
    b1 = lambda M: math.atan2(M[2, 0] + u[0], M[2, 2] + u[2])
    b2 = lambda M: math.atan2(M[2, 1] + u[1], M[2, 2] + u[2])
    val = {"odometer": vbc[0] - (1 + dk) * vbt[0], "joint_length": vbc[0] - (1 + dk) * vbt[0], "nhc_y": vbc[1] - vbt[1], "nhc_z": vbc[2] - vbt[2],
           "pendulum_b1": b1(Ct) - b1(C), "pendulum_b2": b2(Ct) - b2(C),
           "zupt_e": x[3], "zupt_n": x[4], "zupt_u": x[5], "marker_lat": x[6], "marker_lon": x[7], "marker_h": x[8],
           "joint_wy": x[10], "joint_wz": x[11]}
    return np.array([val[n] for n in LAY.slot_names])


def test_observation_function_and_jacobian():
    """Every observation's h and H against the independent implementation, with and without the
    pendulums' kinematic acceleration (the default model compensates it)."""
    rng = np.random.default_rng(5)
    for trial in range(20):
        C = rot.dcm_from_euler(rng.uniform(-0.5, 0.5), rng.uniform(-0.4, 0.4), rng.uniform(0, 2 * np.pi))
        v = C @ np.array([rng.uniform(0.5, 3), 0, 0]) + rng.normal(0, 0.05, 3)
        if trial % 4 >= 2:
            v = np.concatenate([v, rng.normal(0, 0.05, 3)])        # u = a_b / g of a bend / surge
        nx = 16 if trial % 2 else 15
        x = rng.normal(0, 1, nx) * np.array([3e-3] * 3 + [0.05] * 3 + [1e-7, 1e-7, 0.5] + [1e-4] * 3 + [1e-2] * 3
                                            + [1e-2] * (nx - 15))
        assert np.allclose(observe_np(x, C, v), _observe_independent(x, C, v), rtol=1e-12, atol=1e-14)
        assert np.all(observe_np(np.zeros(nx), C, v) == 0)
        H = jacobian_np(C, v, nx)
        eps = 1e-7
        Hn = np.zeros_like(H)
        for i in range(nx):
            d = np.zeros(nx)
            d[i] = eps
            Hn[:, i] = (_observe_independent(d, C, v) - _observe_independent(-d, C, v)) / (2 * eps)
        assert np.allclose(H, Hn, atol=1e-6), np.abs(H - Hn).max()


def test_pendulum_functions_are_the_static_limit_angles():
    # at rest the specific force is f_b = C^T [0, 0, g]: B1 = atan2(f_x, f_z), B2 = atan2(f_y, f_z)
    for roll, pitch in [(0.0, 0.3), (0.4, -0.2), (-0.7, 0.5)]:
        C = rot.dcm_from_euler(roll, pitch, 1.0)
        f = C.T @ np.array([0, 0, 9.8])
        x = np.zeros(15)
        x[:3] = [0.01, -0.02, 0.005]
        Ct = Rotation.from_rotvec(x[:3]).as_matrix() @ C
        ft = Ct.T @ np.array([0, 0, 9.8])
        h = observe_np(x, C, np.zeros(3))
        assert h[PEND[0]] == pytest.approx(math.atan2(ft[0], ft[2]) - math.atan2(f[0], f[2]), abs=1e-13)
        assert h[PEND[1]] == pytest.approx(math.atan2(ft[1], ft[2]) - math.atan2(f[1], f[2]), abs=1e-13)
        assert math.atan2(f[1], f[2]) == pytest.approx(roll, abs=1e-12)


def test_pendulums_under_acceleration_hang_along_the_specific_force():
    # v[3:6] = a_b / g: the pendulum angles are those of f_b = a_b + g C[2, :] (psi-perturbed C)
    rng = np.random.default_rng(8)
    for _ in range(10):
        C = rot.dcm_from_euler(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(0, 2 * np.pi))
        u = rng.normal(0, 0.05, 3)                   # kinematic body acceleration / g (a bend, a surge)
        v = np.concatenate([C @ np.array([1.0, 0, 0]), u])
        x = np.zeros(15)
        x[:3] = rng.normal(0, 0.01, 3)
        Ct = Rotation.from_rotvec(x[:3]).as_matrix() @ C
        f, ft = C[2, :] + u, Ct[2, :] + u
        h = observe_np(x, C, v)
        assert h[PEND[0]] == pytest.approx(math.atan2(ft[0], ft[2]) - math.atan2(f[0], f[2]), abs=1e-13)
        assert h[PEND[1]] == pytest.approx(math.atan2(ft[1], ft[2]) - math.atan2(f[1], f[2]), abs=1e-13)
        # the velocity observations do not see u; the analytic Jacobian matches central differences
        vel = [SLOT[n] for n in ("odometer", "nhc_y", "nhc_z")]
        assert np.allclose(h[vel], observe_np(x, C, v[:3])[vel], rtol=0, atol=1e-15)
        H = jacobian_np(C, v, 15)
        eps = 1e-7
        for i in range(3):
            d = np.zeros(15)
            d[i] = eps
            num = (observe_np(d, C, v) - observe_np(-d, C, v)) / (2 * eps)
            assert np.allclose(H[PEND, i], num[PEND], atol=1e-7)
    # a pig in a steady left bend (omega_z v = centripetal, +y) with zero roll: the B2 pendulum reads
    # +a_c / g, which the compensated model predicts and the static one would take for roll
    C = rot.dcm_from_euler(0.0, 0.0, 0.3)
    ac = 0.6 ** 2 / 36.5
    b2_meas = math.atan2(ac / 9.80665, 1.0)
    v = np.concatenate([C @ np.array([0.6, 0, 0]), [0.0, ac / 9.80665, 0.0]])
    b2_pred = math.atan2(C[2, 1] + v[4], C[2, 2] + v[5])
    assert b2_meas - b2_pred == pytest.approx(0.0, abs=1e-15)
    assert b2_meas - math.atan2(C[2, 1], C[2, 2]) > 1e-3


def test_noise_model_file_round_trip(tmp_path):
    nm = NoiseModel.from_datasheet(gyro_arw_deg_rth=0.3, gyro_bias_instability_deg_h=8.0, accel_noise_ug_rthz=60.0,
                                   accel_bias_instability_mg=0.5, gyro_bias_tau_s=500.0, odometer_tick_m=0.002)
    assert nm.gyro_arw_radps_rthz == pytest.approx(math.radians(0.3) / 60)
    assert nm.gyro_bias_sigma_radps == pytest.approx(math.radians(8.0) / 3600)
    assert nm.accel_vrw_mps2_rthz == pytest.approx(60e-6 * 9.80665)
    assert nm.odometer_mps == pytest.approx(0.002 / 0.01 / math.sqrt(6))
    assert nm.bias_psd("gyro") == pytest.approx(2 * nm.gyro_bias_sigma_radps ** 2 / 500.0 + 0.0)
    for name in ("n.yaml", "n.json"):
        p = nm.to_file(tmp_path / name)
        assert NoiseModel.from_file(p) == nm
    assert NoiseModel.from_file(NoiseModel().to_file(tmp_path / "d.yaml")) == NoiseModel()
    (tmp_path / "bad.yaml").write_text("gyro_arw_radps_rthz: fast\n")
    with pytest.raises(InputError, match="gyro_arw_radps_rthz"):
        NoiseModel.from_file(tmp_path / "bad.yaml")
    (tmp_path / "unk.yaml").write_text("gyro_arw: 1\n")
    with pytest.raises(InputError, match="gyro_arw"):
        NoiseModel.from_file(tmp_path / "unk.yaml")
    (tmp_path / "neg.json").write_text('{"odometer_mps": -1}')
    with pytest.raises(InputError, match="odometer_mps"):
        NoiseModel.from_file(tmp_path / "neg.json")
    with pytest.raises(InputError, match="not found"):
        NoiseModel.from_file(tmp_path / "missing.yaml")
    with pytest.raises(ValueError):
        EstimatorConfig(filter="pf")
    with pytest.raises(Exception):
        EstimatorConfig().filter = "ekf"   # frozen
