"""Strapdown mechanization against closed-form truths with exact IMU increments.

The truth generator here is independent of ``sensors`` (written for these tests): attitude and
speed are smooth analytic functions of time, position is the WGS84 ODE integrated with DOP853 at
rtol 1e-13, and the increments are Gauss-Legendre integrals of the exact omega_ib_b and f_b.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from navcore import geodesy as geo
from navcore import rotations as rot
from estimator.mechanization import NavState, integrate, mech_step, state_at
from navcore.nbgeo import normal_gravity_nb, radii_nb

LAT0 = math.radians(41.736)
LON0 = math.radians(123.244)


# ----------------------------------------------------------------------------- analytic truth
def _s(x):
    return 0.5 * (1.0 + np.tanh(x)), 0.5 / np.cosh(x) ** 2


class Profile:
    """y(t) = y0 + sum_i a_i S((t - c_i)/tau_i) + amp sin(w t) with exact derivative."""

    def __init__(self, y0=0.0, steps=(), amp=0.0, w=0.0):
        self.y0, self.steps, self.amp, self.w = y0, tuple(steps), amp, w

    def __call__(self, t):
        y = self.y0 + self.amp * np.sin(self.w * t)
        dy = self.amp * self.w * np.cos(self.w * t)
        for a, c, tau in self.steps:
            s, ds = _s((t - c) / tau)
            y = y + a * s
            dy = dy + a * ds / tau
        return y, dy


def rx(c):
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, np.cos(c), -np.sin(c)], -1),
                     np.stack([z, np.sin(c), np.cos(c)], -1)], -2)


def ry(b):
    z, o = np.zeros_like(b), np.ones_like(b)
    return np.stack([np.stack([np.cos(b), z, np.sin(b)], -1), np.stack([z, o, z], -1),
                     np.stack([-np.sin(b), z, np.cos(b)], -1)], -2)


class AnalyticTruth:
    """Pig moving along its body x with speed(t), attitude heading/pitch/roll(t)."""

    def __init__(self, heading, pitch, roll, speed, t_end, lat0=LAT0, lon0=LON0, h0=20.0):
        self.heading, self.pitch, self.roll, self.speed = heading, pitch, roll, speed
        self.lat0, self.lon0, self.h0 = lat0, lon0, h0

        def rhs(t, y):
            v = self.vel(np.array([t]))[0][0]
            lat, h = lat0 + y[0], h0 + y[2]
            m, n = geo.radii(lat)
            return [v[1] / (m + h), v[0] / ((n + h) * math.cos(lat)), v[2]]

        self.sol = solve_ivp(rhs, (-0.1, t_end + 0.1), [0.0, 0.0, 0.0], method="DOP853", rtol=1e-13,
                             atol=1e-16, dense_output=True, t_eval=None)
        assert self.sol.success
        # shift so that the position at t=0 is exactly (lat0, lon0, h0)
        self._y0 = self.sol.sol(0.0)

    def att(self, t):
        psi, dpsi = self.heading(t)
        th, dth = self.pitch(t)
        ph, dph = self.roll(t)
        c = rot.dcm_from_euler(ph, th, psi)
        # omega_nb_b = (Ry(b) Rx(c))^T a' e3 + Rx(c)^T b' e2 + c' e1, a = pi/2 - psi, b = -theta
        rxm, rym = rx(ph), ry(-th)
        rr = rym @ rxm
        w = (np.swapaxes(rr, -1, -2)[..., :, 2] * (-dpsi)[..., None]
             + np.swapaxes(rxm, -1, -2)[..., :, 1] * (-dth)[..., None])
        w[..., 0] += dph
        return c, w

    def vel(self, t):
        c, w = self.att(t)
        sp, dsp = self.speed(t)
        e1 = c[..., :, 0]
        v = sp[..., None] * e1
        # d/dt (C e1) = C (w x e1) = C [0, w_z, -w_y]
        de1 = np.einsum("...ij,...j->...i", c, np.stack([0 * w[..., 0], w[..., 2], -w[..., 1]], -1))
        a = dsp[..., None] * e1 + sp[..., None] * de1
        return v, a, c, w

    def llh(self, t):
        y = self.sol.sol(np.atleast_1d(t)).T - self._y0
        return self.lat0 + y[:, 0], self.lon0 + y[:, 1], self.h0 + y[:, 2]

    def rates(self, t):
        """omega_ib_b and f_b at times t."""
        v, a, c, w = self.vel(t)
        lat, _, h = self.llh(t)
        wie = geo.earth_rate_n(lat)
        wen = geo.transport_rate_n(lat, h, v)
        ct = np.swapaxes(c, -1, -2)
        w_ib = np.einsum("...ij,...j->...i", ct, wie + wen) + w
        f_n = a + np.cross(2 * wie + wen, v) - geo.gravity_n(lat, h)
        return w_ib, np.einsum("...ij,...j->...i", ct, f_n)

    def imu(self, rate_hz, t_end, nodes=6):
        t = np.arange(int(round(t_end * rate_hz)) + 1) / rate_hz
        dt = 1.0 / rate_hz
        x, wq = np.polynomial.legendre.leggauss(nodes)
        # interval (t_k - dt, t_k]
        tq = (t[:, None] - dt * 0.5 + 0.5 * dt * x[None, :]).ravel()
        w_ib, f_b = self.rates(tq)
        w_ib = w_ib.reshape(len(t), nodes, 3)
        f_b = f_b.reshape(len(t), nodes, 3)
        dth = 0.5 * dt * np.einsum("j,kjc->kc", wq, w_ib)
        dv = 0.5 * dt * np.einsum("j,kjc->kc", wq, f_b)
        return t, dth, dv

    def state(self, t):
        lat, lon, h = self.llh(t)
        v, _, c, _ = self.vel(np.atleast_1d(t))
        return lat, lon, h, v, c


@functools.lru_cache(maxsize=1)
def pipeline_case():
    """~1 km of pipe at 2 m/s: four horizontal bends (R ~ 8-15 m), grades, a rolling pig."""
    heading = Profile(math.radians(30.0), [(math.pi / 2, 60.0, 3.0), (-math.pi / 3, 150.0, 4.0),
                                           (math.pi / 4, 260.0, 2.5), (-math.pi / 2, 400.0, 5.0)])
    pitch = Profile(0.0, [(0.15, 100.0, 4.0), (-0.25, 200.0, 5.0), (0.1, 330.0, 3.0)])
    roll = Profile(0.0, [], amp=0.2, w=2 * math.pi / 37.0)
    speed = Profile(0.0, [(2.0, 6.0, 2.0)])
    return AnalyticTruth(heading, pitch, roll, speed, 510.0), 510.0


def _init(tr, t=0.0):
    lat, lon, h, v, c = tr.state(t)
    return NavState(t, lat[0], lon[0], h[0], v[0], rot.quat_from_dcm(c[0]))


def att_err(c_true, q_est):
    """Rotation angle [rad] between C_true and C(q_est), accurate near zero (unlike arccos)."""
    d = np.einsum("...ji,...jk->...ik", c_true, rot.dcm_from_quat(q_est))
    return np.linalg.norm(rot.rotvec_from_quat(rot.quat_from_dcm(d)), axis=-1)


# ----------------------------------------------------------------------------- tests
def test_numba_helpers_match_navcore():
    for lat in (-1.2, 0.0, 0.3, LAT0, 1.5):
        for h in (-100.0, 0.0, 3000.0):
            assert abs(normal_gravity_nb(lat, h) - geo.normal_gravity(lat, h)) < 1e-14
        m, n = radii_nb(lat)
        m2, n2 = geo.radii(lat)
        assert abs(m - m2) < 1e-8 and abs(n - n2) < 1e-8


def test_dcm_from_euler_is_a_rotation():
    rng = np.random.default_rng(0)
    c = rot.dcm_from_euler(rng.uniform(-3, 3, 100), rng.uniform(-1.5, 1.5, 100), rng.uniform(0, 6.3, 100))
    assert np.allclose(c @ np.swapaxes(c, -1, -2), np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(c), 1.0, atol=1e-14)


def test_stationary_one_hour_no_drift():
    """At rest at 41.736 N, ideal increments: the mechanization alone must not drift."""
    roll, pitch, heading = 0.1, -0.05, 1.0
    c = rot.dcm_from_euler(roll, pitch, heading)
    h = 12.0
    w_b = c.T @ geo.earth_rate_n(LAT0)
    f_b = c.T @ (-geo.gravity_n(LAT0, h))
    n = 3600 * 200 + 1
    t = np.arange(n) / 200.0
    r = integrate(t, np.tile(w_b / 200, (n, 1)), np.tile(f_b / 200, (n, 1)),
                  NavState.from_euler(0.0, LAT0, LON0, h, [0, 0, 0], roll, pitch, heading))
    d = geo.horizontal_distance_m(LAT0, LON0, r["lat_rad"], r["lon_rad"])
    assert d.max() < 1e-6
    # the vertical channel is unstable (time constant ~570 s): only round-off may feed it
    assert abs(r["height_m"][-1] - h) < 1e-3
    assert np.abs(r["vel_n"]).max() < 1e-5
    ang = att_err(c, r["q_nb"])
    assert ang.max() < 1e-10
    assert np.allclose(r["heading_rad"], heading, atol=1e-10)


def test_stationary_sees_earth_rotation():
    """Increments without the Earth rate: the nav frame keeps turning, heading drifts at W sin(lat)."""
    c = rot.dcm_from_euler(0.0, 0.0, 0.0)
    f_b = c.T @ (-geo.gravity_n(LAT0, 0.0))
    n = 60 * 200 + 1
    t = np.arange(n) / 200.0
    r = integrate(t, np.zeros((n, 3)), np.tile(f_b / 200, (n, 1)),
                  NavState.from_euler(0.0, LAT0, LON0, 0.0, [0, 0, 0], 0, 0, 0))
    # a gyro reading zero means the body turns against the Earth: heading increases (clockwise)
    dpsi = rot.wrap_pi(r["heading_rad"][-1] - 0.0)
    assert dpsi == pytest.approx(geo.OMEGA_IE * math.sin(LAT0) * 60.0, rel=1e-3)


def test_constant_velocity_along_meridian():
    """Level, heading north at 3 m/s for 600 s at h = 0: latitude follows the meridian arc."""
    v, T = 3.0, 600.0
    tr = AnalyticTruth(Profile(0.0), Profile(0.0), Profile(0.0), Profile(v), T, h0=0.0)
    t, dth, dv = tr.imu(200.0, T, nodes=3)
    r = integrate(t, dth, dv, _init(tr))
    s = geo.meridian_arc(r["lat_rad"]) - geo.meridian_arc(LAT0)
    assert np.abs(s - v * t).max() < 1e-4
    assert np.abs(r["lon_rad"] - LON0).max() * 6.4e6 < 1e-4
    assert np.abs(r["height_m"]).max() < 1e-4
    assert np.abs(r["vel_n"][:, 1] - v).max() < 1e-7
    assert np.allclose(r["heading_rad"] - np.where(r["heading_rad"] > np.pi, 2 * np.pi, 0), 0.0, atol=1e-9)


def test_level_circle_constant_speed():
    """Level circle, R = 50 m at 2 m/s (centripetal 0.08 m/s^2): closes on itself every lap."""
    v, R = 2.0, 50.0
    T = 2 * math.pi * R / v * 2  # two laps
    omega = v / R

    class Lin(Profile):
        def __call__(self, t):
            return omega * t, omega + 0 * t

    tr = AnalyticTruth(Lin(), Profile(0.0), Profile(0.0), Profile(v), T)
    t, dth, dv = tr.imu(200.0, T)
    r = integrate(t, dth, dv, _init(tr))
    lat, lon, h, vt, c = tr.state(t)
    d = geo.horizontal_distance_m(lat, lon, r["lat_rad"], r["lon_rad"])
    assert d.max() < 1e-3
    # closed form: every point is R from the centre and a lap closes on itself, up to the few mm
    # by which a constant-curvature path in the local ENU frames is not a plane circle (meridian
    # convergence over 100 m turns "north" by ~1.4e-5 rad)
    e, n_, _ = geo.geodetic_to_enu(r["lat_rad"], r["lon_rad"], r["height_m"] * 0 + 20.0, LAT0, LON0, 20.0).T
    assert np.abs(np.hypot(e - R, n_) - R).max() < 5e-3
    k = int(round(2 * math.pi * R / v * 200))
    assert geo.horizontal_distance_m(LAT0, LON0, r["lat_rad"][k], r["lon_rad"][k]) < 5e-3
    # accelerometer y (left) while turning right: centripetal -v^2/R plus Coriolis 2 W sin(lat) v
    f_y = -v * v / R + 2 * geo.OMEGA_IE * math.sin(LAT0) * v
    assert np.median(dv[1:, 1] * 200) == pytest.approx(f_y, abs=2e-6)


def test_pipeline_1km_bends_and_grades_exact_increments():
    """Contract: < 0.01 m horizontal over 1 km of bends and grades, < 0.001 deg attitude."""
    tr, T = pipeline_case()
    t, dth, dv = tr.imu(200.0, T)
    r = integrate(t, dth, dv, _init(tr))
    lat, lon, h, vt, c = tr.state(t)
    path = np.cumsum(np.r_[0.0, np.linalg.norm(vt[1:] + vt[:-1], axis=1) * 0.5 / 200.0])
    assert path[-1] > 1000.0
    d = geo.horizontal_distance_m(lat, lon, r["lat_rad"], r["lon_rad"])
    assert d.max() < 0.01, d.max()
    assert np.abs(r["height_m"] - h).max() < 0.01
    ang = att_err(c, r["q_nb"])
    assert np.degrees(ang.max()) < 1e-3
    assert np.abs(r["vel_n"] - vt).max() < 1e-3
    # and the trajectory really has bends and grades
    _, p, hd = rot.euler_from_dcm(c)
    assert np.ptp(np.degrees(p)) > 10 and np.ptp(np.unwrap(hd)) > math.pi / 2


def test_coning_and_sculling_terms_matter():
    """Vigorous oscillation (0.3 rad at 2 Hz, ~4 rad/s): the two-sample algorithm is far better than
    the first-order one, and its error falls ~dt^3 (attitude and velocity)."""
    heading = Profile(0.0, [], 0.3, 2 * math.pi * 2.0)
    pitch = Profile(0.0, [], 0.3, 2 * math.pi * 2.0)
    roll = Profile(0.0, [], 0.3, 2 * math.pi * 1.7)
    tr = AnalyticTruth(heading, pitch, roll, Profile(0.0), 5.0)

    def run(rate, two_sample):
        t, dth, dv = tr.imu(rate, 5.0)
        lat, lon, h, vt, c = tr.state(t)
        q = rot.quat_from_dcm(c[0]).copy()
        v = vt[0].copy()
        llh = np.array([lat[0], lon[0], h[0]])
        z = np.zeros(3)
        ea = ev = 0.0
        for k in range(1, len(t)):
            mech_step(q, v, llh, dth[k], dv[k], dth[k - 1] if two_sample else z,
                      dv[k - 1] if two_sample else z, t[k] - t[k - 1], q, v, llh)
            if k % 10 == 0:
                ea = max(ea, float(att_err(c[k], q)))
                ev = max(ev, float(np.linalg.norm(v - vt[k])))
        return ea, ev

    a2, v2 = run(100.0, True)
    a1, v1 = run(100.0, False)
    assert a2 < a1 / 30 and v2 < v1 / 10
    a4, v4 = run(200.0, True)
    assert 6.0 < a2 / a4 < 10.0 and 6.0 < v2 / v4 < 10.0


def test_mech_step_aliasing_and_integrate_agree():
    tr, _ = pipeline_case()
    t, dth, dv = tr.imu(200.0, 70.0)
    init = _init(tr)
    r = integrate(t, dth, dv, init)
    q, v, llh = init.q_nb.copy(), init.vel_n.copy(), init.llh.copy()
    for k in range(1, len(t)):
        mech_step(q, v, llh, dth[k], dv[k], dth[k - 1], dv[k - 1], t[k] - t[k - 1], q, v, llh)
    assert np.allclose(q * np.sign(q[3]), r["q_nb"][-1] * np.sign(r["q_nb"][-1][3]), atol=1e-14)
    assert np.allclose(v, r["vel_n"][-1], atol=1e-12)
    assert np.allclose(llh, [r["lat_rad"][-1], r["lon_rad"][-1], r["height_m"][-1]], atol=1e-14)
    s = state_at(r, len(t) - 1)
    assert s.time_s == t[-1] and np.allclose(s.q_nb, r["q_nb"][-1])


def test_biases_are_removed():
    """A constant gyro/accel bias added to the increments and given to integrate() cancels."""
    tr, _ = pipeline_case()
    t, dth, dv = tr.imu(200.0, 80.0)
    bg = np.array([1e-3, -2e-3, 5e-4])
    ba = np.array([0.05, -0.02, 0.1])
    ref = integrate(t, dth, dv, _init(tr))
    r = integrate(t, dth + bg / 200.0, dv + ba / 200.0, _init(tr), gyro_bias=bg, accel_bias=ba)
    assert np.allclose(r["lat_rad"], ref["lat_rad"], atol=1e-13)
    assert np.allclose(r["vel_n"], ref["vel_n"], atol=1e-9)
    bad = integrate(t, dth + bg / 200.0, dv + ba / 200.0, _init(tr))
    assert geo.horizontal_distance_m(ref["lat_rad"][-1], ref["lon_rad"][-1],
                                     bad["lat_rad"][-1], bad["lon_rad"][-1]) > 10.0
    # a time-varying bias (N, 3) is accepted too
    r2 = integrate(t, dth + bg / 200.0, dv, _init(tr), gyro_bias=np.tile(bg, (len(t), 1)))
    assert np.allclose(r2["lat_rad"], ref["lat_rad"], atol=1e-13)


def test_integrate_rejects_bad_shapes():
    t = np.arange(10) * 0.005
    z = np.zeros((10, 3))
    init = NavState(0.0, LAT0, LON0, 0.0)
    with pytest.raises(ValueError):
        integrate(t, z[:5], z, init)
    with pytest.raises(ValueError):
        integrate(t[::-1], z, z, init)
    with pytest.raises(ValueError):
        integrate(t, z, z, NavState(1.0, LAT0, LON0, 0.0))
    with pytest.raises(ValueError):
        NavState(0.0, float("nan"), LON0, 0.0)
