"""Heading as a Schmidt consider state, and the closure adjustment to surveyed fixes."""
from __future__ import annotations

import math

import numpy as np
import pytest

from navcore import geodesy as geo
from navcore import rotations as rot
from estimator.markeradjust import adjust_to_fixes
from estimator.runner import estimate
from test_filters_common import matched_config, nav_errors, synth_logs


def test_consider_states_are_never_corrected_without_fixes():
    cfg = matched_config(filter="ukf").replace(heading_consider=True)
    ratios = []
    for seed in range(10):
        logs, init, truth, _ = synth_logs(seed)
        for filt in (("ukf", "ekf") if seed == 0 else ("ukf",)):
            sol = estimate(logs, init, cfg.replace(filter=filt), unaided=False)
            dx, sdx = np.asarray(sol.states["dx"]), np.asarray(sol.states["smoothed_dx"])
            assert np.all(dx[:, 2] == 0.0) and np.all(dx[:, 11] == 0.0), filt          # psi_u, eps_z
            assert np.any(dx[:, 0] != 0.0) and np.any(dx[:, 9] != 0.0)                 # the others move
            assert np.all(sdx[:, 2] == 0.0) and np.all(sdx[:, 11] == 0.0)              # smoother too
            # (the Euler heading still moves by the tilt corrections' coupling: microradians)
            assert np.abs(rot.wrap_pi(sol.table["heading_rad"] - sol.filter_table["heading_rad"])).max() < 1e-4
        err, sig = nav_errors(sol.filter_table, truth)
        ratios.append((err / sig)[::100])
    # a Schmidt filter is still consistent: its covariance carries the heading it does not estimate
    a = np.concatenate(ratios)
    for g, sl in (("position", slice(0, 3)), ("velocity", slice(3, 6)), ("attitude", slice(6, 9))):
        r = float(np.sqrt(np.mean(a[:, sl] ** 2)))
        assert 0.6 < r < 1.5, (g, r)


def _track(t, heading):
    ve, vn = np.sin(heading), np.cos(heading)
    dt = np.diff(t, prepend=t[0])
    return np.stack([np.cumsum(ve * dt), np.cumsum(vn * dt), np.zeros(len(t))], axis=1), ve, vn


def _table(t, p, heading, ve, vn, lat0=0.7, lon0=0.1):
    lat, lon, h = geo.enu_offset_to_geodetic(lat0, lon0, 0.0, p)
    q = rot.quat_from_dcm(rot.dcm_from_euler(np.zeros(len(t)), np.zeros(len(t)), heading))
    tab = {"time_s": t, "lat_rad": lat, "lon_rad": lon, "height_m": h, "heading_rad": heading,
           "vel_e_mps": ve, "vel_n_mps": vn, "sigma_heading_rad": np.full(len(t), math.radians(3.0))}
    tab.update({f"q_{a}": q[:, i] for i, a in enumerate("xyzw")})
    return tab


@pytest.mark.parametrize("n_fix", [2, 4])
def test_closure_adjustment_removes_a_heading_drift_and_passes_through_the_fixes(n_fix):
    t = np.arange(0.0, 600.0, 0.1)
    heading = np.radians(np.interp(t, [0, 100, 250, 350, 500, 600], [0, 0, 180, 180, 270, 270]))
    p, ve, vn = _track(t, heading)
    truth = _table(t, p, heading, ve, vn)
    # estimate: rotated CCW by an offset + drift, 0.2 % long
    d = math.radians(2.0) + math.radians(5.0) / 600.0 * t
    dp = np.diff(p[:, :2], axis=0)
    dm = 0.5 * (d[1:] + d[:-1])
    c, s = np.cos(dm), np.sin(dm)
    pe = np.zeros_like(p)
    pe[1:, :2] = np.cumsum(1.002 * np.stack([c * dp[:, 0] - s * dp[:, 1], s * dp[:, 0] + c * dp[:, 1]], 1), 0)
    est = _table(t, pe, np.mod(heading - d, 2 * np.pi), ve, vn)
    k = np.linspace(0, len(t) - 1, n_fix).astype(int)
    fixes = {key: np.asarray(truth[key])[k] for key in ("time_s", "lat_rad", "lon_rad", "height_m")}
    fixes["sigma_h_m"] = fixes["sigma_v_m"] = np.full(n_fix, 0.05)
    adj = adjust_to_fixes(est, fixes, gyro_bias_sigma_radps=math.radians(20.0) / 3600,
                          gyro_bias_rw_radps_rts=1e-6, gyro_arw_radps_rthz=1e-4, odo_scale_sigma=0.005)

    def herr(tab):
        pa = geo.geodetic_to_enu(tab["lat_rad"], tab["lon_rad"], tab["height_m"], 0.7, 0.1, 0.0)
        return np.hypot(*(pa[:, :2] - p[:, :2]).T)

    before, after = herr(est), herr(adj)
    assert np.all(after[k] < 0.1), after[k]                      # through every fix (survey sigma 5 cm)
    assert after.max() < 0.15 * before.max(), (before.max(), after.max())
    hd_b = np.abs(rot.wrap_pi(est["heading_rad"] - heading)).max()
    hd_a = np.abs(rot.wrap_pi(adj["heading_rad"] - heading)).max()
    assert hd_a < 0.3 * hd_b, (np.degrees(hd_b), np.degrees(hd_a))
    # velocity and the attitude quaternion turn with the heading
    assert np.allclose(np.hypot(adj["vel_e_mps"], adj["vel_n_mps"]), 1.0)
    q = np.stack([adj[f"q_{a}"] for a in "xyzw"], 1)
    _, _, hq = rot.euler_from_dcm(rot.dcm_from_quat(q))
    assert np.allclose(rot.wrap_pi(hq - adj["heading_rad"]), 0.0, atol=1e-9)
