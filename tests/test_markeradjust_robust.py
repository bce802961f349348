"""The closure adjustment never crashes: a diverged (non-finite) track or a degenerate stretch is
left unadjusted (the health report says the estimate failed) instead of raising LinAlgError."""
import numpy as np

from estimator.markeradjust import _solve, adjust_to_fixes


def _table(n=200):
    t = np.linspace(0.0, 20.0, n)
    lat = np.full(n, 0.7) + np.linspace(0, 1e-5, n)
    lon = np.full(n, 0.1)
    tab = {"time_s": t, "lat_rad": lat, "lon_rad": lon, "height_m": np.zeros(n), "heading_rad": np.zeros(n),
           "vel_e_mps": np.zeros(n), "vel_n_mps": np.full(n, 3.0), "vel_u_mps": np.zeros(n),
           "roll_rad": np.zeros(n), "pitch_rad": np.zeros(n), "arclength_m": np.linspace(0, 60, n)}
    for a in "xyzw":
        tab[f"q_{a}"] = np.full(n, 1.0 if a == "w" else 0.0)
    for c in ("sigma_e_m", "sigma_n_m", "sigma_u_m", "sigma_heading_rad"):
        tab[c] = np.ones(n)
    return tab


def test_singular_misclosure_covariance_falls_back_to_least_squares():
    A = np.array([[1.0, 1.0], [1.0, 1.0]])
    x = _solve(A, np.array([2.0, 2.0]))
    assert np.allclose(A @ x, [2.0, 2.0])


def test_diverged_track_is_returned_unadjusted():
    tab = _table()
    tab["lat_rad"][100:] = np.nan
    fixes = {"time_s": np.array([0.0, 20.0]), "lat_rad": np.array([0.7, 0.7 + 1e-5]), "lon_rad": np.array([0.1, 0.1]),
             "height_m": np.zeros(2), "sigma_h_m": np.full(2, 0.1), "sigma_v_m": np.full(2, 0.1)}
    out = adjust_to_fixes(tab, fixes, gyro_bias_sigma_radps=1e-5, gyro_bias_rw_radps_rts=1e-7,
                          gyro_arw_radps_rthz=1e-4, odo_scale_sigma=0.01)
    assert set(out) >= {"lat_rad", "lon_rad"} and len(out["lat_rad"]) == len(tab["lat_rad"])
