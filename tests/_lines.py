"""Helpers shared by tests that run the estimator on analytic lines (sensors.trajectory)."""
from __future__ import annotations

import numpy as np

from navcore import geodesy as geo

D = np.deg2rad


def analytic_line(segs, *, lat_deg: float, heading_deg: float, speed_mps: float):
    """Truth of an analytic line (sensors.trajectory segments) launched at (lat_deg, 5 deg E, 10 m), 10 s static,
    3 s acceleration, 2 s static at the end."""
    from sensors.trajectory import TrajectorySpec, analytic_truth

    spec = TrajectorySpec(segments=segs, lat0_rad=D(lat_deg), lon0_rad=D(5.0), h0_m=10.0, heading0_rad=D(heading_deg),
                          speed_mps=speed_mps, accel_time_s=3.0, static_s=10.0, static_end_s=2.0)
    return analytic_truth(spec)


def position_errors(tab, truth) -> dict:
    """Horizontal / vertical RMS error of a solution table against the truth [m], and its horizontal
    error / sigma RMS ("nees") when the table has sigmas."""
    tt = truth["time_s"]
    la, lo, hh = (np.interp(tab["time_s"], tt, truth[c]) for c in ("lat_rad", "lon_rad", "height_m"))
    m, n = geo.radii(la)
    de = (tab["lon_rad"] - lo) * (n + hh) * np.cos(la)
    dn = (tab["lat_rad"] - la) * (m + hh)
    du = tab["height_m"] - hh
    out = {"h": float(np.sqrt(np.mean(de ** 2 + dn ** 2))), "v": float(np.sqrt(np.mean(du ** 2)))}
    if "sigma_e_m" in tab:
        out["nees"] = float(np.sqrt(np.mean(((de / tab["sigma_e_m"]) ** 2 + (dn / tab["sigma_n_m"]) ** 2) / 2)))
    return out
