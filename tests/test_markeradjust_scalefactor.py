"""Closure adjustment with the gyro scale-factor term (estimator.markeradjust: delta(t) = delta_0 +
beta (t - t_a) + gamma Theta(t)): closed-form synthetic cases.

A U-shaped track (straight north, a 180 degree turn, straight south) is dead-reckoned with a heading
that reads (1 + gamma) times the true turn: the estimated track is the true one with each increment
rotated by gamma Theta(t). With the bias / offset priors negligible, the misclosure at the receiver
determines gamma, so the adjustment must give back the true track (to the survey sigma) and the true
heading; without the term (gyro_scale_sigma = 0) it cannot. A Monte-Carlo over gamma ~ N(0, sg^2)
checks that the posterior horizontal sigmas are those of the errors.
"""
from __future__ import annotations

import numpy as np

from navcore import geodesy as geo
from estimator.markeradjust import adjust_to_fixes

LAT0, LON0, H0 = 0.7, 2.1, 10.0


def _u_track(n=600, length_straight=100.0, radius=20.0, speed=1.0):
    """Times, true heading (clockwise from north, unwrapped) and the arc parameters of a U track."""
    s_turn = np.pi * radius
    total = 2 * length_straight + s_turn
    s = np.linspace(0.0, total, n + 1)
    head = np.where(s < length_straight, 0.0,
                    np.where(s < length_straight + s_turn, (s - length_straight) / radius, np.pi))
    return s / speed, head, s


def _table(t, head, s, speed=1.0):
    """Solution table of the track laid out with heading ``head`` (midpoint rule on the increments)."""
    ds = np.diff(s)
    hm = 0.5 * (head[1:] + head[:-1])
    e = np.r_[0.0, np.cumsum(ds * np.sin(hm))]
    nn = np.r_[0.0, np.cumsum(ds * np.cos(hm))]
    lat, lon, h = geo.enu_offset_to_geodetic(LAT0, LON0, H0, np.stack([e, nn, np.zeros_like(e)], axis=1))
    n = len(t)
    return {"time_s": t, "lat_rad": np.asarray(lat), "lon_rad": np.asarray(lon), "height_m": np.asarray(h),
            "heading_rad": np.mod(head, 2 * np.pi), "vel_e_mps": speed * np.sin(head), "vel_n_mps": speed * np.cos(head),
            "sigma_e_m": np.full(n, 1e-6), "sigma_n_m": np.full(n, 1e-6), "sigma_heading_rad": np.full(n, 1e-6)}


def _fixes(tab, k, noise=(0.0, 0.0, 0.0, 0.0), sigma=0.002):
    """Fixes at epochs ``k`` of a (true) table, offset by ``noise`` (E0, N0, E1, N1) [m]."""
    p = np.asarray(geo.geodetic_to_enu(tab["lat_rad"][k], tab["lon_rad"][k], tab["height_m"][k], LAT0, LON0, H0)).reshape(-1, 3)
    p[:, 0] += noise[0::2]
    p[:, 1] += noise[1::2]
    lat, lon, h = geo.enu_offset_to_geodetic(LAT0, LON0, H0, p)
    return {"time_s": tab["time_s"][k], "lat_rad": np.asarray(lat), "lon_rad": np.asarray(lon), "height_m": np.asarray(h),
            "sigma_h_m": np.full(len(k), sigma), "sigma_v_m": np.full(len(k), sigma)}


def _enu(tab):
    return np.asarray(geo.geodetic_to_enu(tab["lat_rad"], tab["lon_rad"], tab["height_m"], LAT0, LON0, H0)).reshape(-1, 3)


# negligible offset / bias / odometer priors: the misclosure is gamma's alone
TIGHT = dict(gyro_bias_sigma_radps=1e-9, gyro_bias_rw_radps_rts=0.0, gyro_arw_radps_rthz=1e-9, odo_scale_sigma=1e-6)


def _case(gamma):
    t, head, s = _u_track()
    true = _table(t, head, s)
    est = _table(t, head + gamma * (head - head[0]), s)      # the gyro reads (1 + gamma) x the turn
    fixes = _fixes(true, np.array([0, len(t) - 1]))
    return true, est, fixes


def test_scale_factor_heading_error_is_recovered():
    gamma = 0.006                                              # 1.08 degrees over the 180 degree turn
    true, est, fixes = _case(gamma)
    pe, pt = _enu(est), _enu(true)
    assert np.abs(pe - pt)[:, :2].max() > 1.0                  # the error being removed: metres
    out = adjust_to_fixes(est, fixes, gyro_scale_sigma=0.01, **TIGHT)
    err = np.hypot(*(_enu(out) - pt)[:, :2].T)
    assert err.max() < 0.01                                    # the survey sigma is 2 mm
    dh = np.angle(np.exp(1j * (out["heading_rad"] - true["heading_rad"])))
    assert np.abs(dh).max() < 2e-4                             # the heading error was up to 1.9e-2 rad
    # without the term the same priors cannot absorb the misclosure: the old model leaves metres
    old = adjust_to_fixes(est, fixes, **TIGHT)
    assert np.hypot(*(_enu(old) - pt)[:, :2].T).max() > 0.5


def _mc_ratio(sg_fit, draws=150, sg=0.01, s0=np.radians(2.0), sig=0.1, seed=16):
    """RMS over draws and interior epochs of (adjusted error / adjusted sigma), per axis (E, N), on
    U tracks drawn from the model: delta = delta_0 + gamma Theta, delta_0 ~ N(0, s0^2) (the table's
    heading sigma), gamma ~ N(0, sg^2), survey noise sig at both fixes; adjusted with ``sg_fit``."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    t, head, s = _u_track(n=300)
    true = _table(t, head, s)
    pt = _enu(true)
    kk = np.array([0, len(t) - 1])
    r = []
    for _ in range(draws):
        d0, g = s0 * rng.standard_normal(), sg * rng.standard_normal()
        est = _table(t, head + d0 + g * (head - head[0]), s)
        est["sigma_heading_rad"][:] = s0
        fixes = _fixes(true, kk, noise=sig * rng.standard_normal(4), sigma=sig)
        out = adjust_to_fixes(est, fixes, gyro_scale_sigma=sg_fit, **TIGHT)
        d = (_enu(out) - pt)[1:-1, :2]
        r.append(d / np.stack([out["sigma_e_m"], out["sigma_n_m"]], axis=1)[1:-1])
    return np.sqrt(np.mean(np.concatenate(r) ** 2, axis=0))


def test_scale_factor_posterior_sigmas_are_consistent():
    """The adjusted sigma holds the scale-factor term: error / sigma RMS near 1 with it; without it
    (the model before the term) the sigmas are several times too small on the same tracks."""
    nrm = _mc_ratio(0.01)
    print("adjusted error / sigma RMS (E, N) with the term:", nrm)
    assert np.all((nrm > 0.85) & (nrm < 1.15))
    # east is cross-track on the two straights, where the turn's heading error shows
    assert _mc_ratio(0.0, draws=40)[0] > 2.0
