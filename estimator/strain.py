"""Bending strain along the line (issue 16): curvature x pipe outer radius, as in-line inspection reports it.

The curvature components come from ``estimator.bends.curvature_profile`` (the tangent from the solution's
attitude against the line distance, smoothed over ``window_m``): horizontal ``kappa_h`` (towards the
pipe's left, the roll-free frame's horizontal normal) and vertical ``kappa_v`` (towards up). Bending
strain at the outer fibre is ``eps = kappa * D_o / 2`` (beam theory, strain on the extrados of a pipe
bent to radius 1/kappa), given as horizontal, vertical and total ``hypot`` parts.

Outer diameter. The estimator does not read the pipeline spec (it runs on field logs), so it takes
``D_o`` from ``--pipe-od-m`` or the log's meta.json ``pipe_outer_diameter_m``; with neither it uses
``DEFAULT_OD_M`` = 0.3239 m, the ASME B36.10M outer diameter of NPS 12 line pipe, the pipe of every
0.3 m inner-diameter line in pipelines/ and the families (a 0.3 m bore is NPS 12 with a 12 mm wall).

Window. The 0.05 m station grid is averaged over ``window_m`` (default 0.2 m, the bend detector's:
it resolves a 1.5D elbow, 0.71 m long, and the shortest field bend of the specs, 3 deg at 40D, 0.63
m); a longer window trades strain noise for the peak of short bends (docs/estimator-io.md).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["DEFAULT_OD_M", "strain_profile", "true_strain_profile", "strain_errors"]

DEFAULT_OD_M = 0.3239


def strain_profile(profile: dict, outer_diameter_m: float = DEFAULT_OD_M) -> dict:
    """navcore 'strain' table dict from a curvature profile (estimator.bends.curvature_profile)."""
    if not (math.isfinite(outer_diameter_m) and outer_diameter_m > 0):
        raise ValueError(f"outer diameter must be a positive number, got {outer_diameter_m}")
    r_o = 0.5 * float(outer_diameter_m)
    kh = np.asarray(profile["kappa_left_1pm"], float)
    kv = np.asarray(profile["kappa_up_1pm"], float)
    return {"s_m": np.asarray(profile["s_m"], float), "time_s": np.asarray(profile["time_s"], float),
            "kappa_h_1pm": kh, "kappa_v_1pm": kv, "strain_h": kh * r_o, "strain_v": kv * r_o,
            "strain_total": np.hypot(kh, kv) * r_o}


def true_strain_profile(bends: dict, s_m, outer_diameter_m: float) -> dict:
    """The labelled bends' strain at stations s_m: 1/R x D_o/2 inside each bend (plane roll r: horizontal
    cos r, vertical sin r), 0 on the straights."""
    s = np.asarray(s_m, float)
    kh, kv = np.zeros_like(s), np.zeros_like(s)
    for a, b, r, roll in zip(bends["s_start_m"], bends["s_end_m"], bends["radius_m"], bends["plane_roll_rad"]):
        m = (s >= a) & (s <= b)
        kh[m] += math.cos(roll) / r
        kv[m] += math.sin(roll) / r
    r_o = 0.5 * float(outer_diameter_m)
    return {"s_m": s, "strain_h": kh * r_o, "strain_v": kv * r_o, "strain_total": np.hypot(kh, kv) * r_o}


def _aligned_error(s, est_total, tr, a, b, margin_m, shift):
    """RMS total-strain error over [a - margin, b + margin] with the estimate moved by ``shift`` [m]."""
    m = (s >= a - margin_m) & (s <= b + margin_m)
    e = np.interp(s[m] + shift, s, est_total) - tr["strain_total"][m]
    return float(np.sqrt(np.mean(e ** 2)))


def strain_errors(true_bends: dict, est: dict, outer_diameter_m: float, margin_m: float = 1.0,
                  found: dict | None = None) -> dict:
    """Bending-strain error of an estimated profile against the labels' curvature x outer radius.

    Per labelled bend: RMS of (estimated - true) total strain over the bend and ``margin_m`` either side
    (where the smoothing and a chainage offset show), the estimate's mean over the bend against the true
    plateau and, with the detected ``found`` bends, the same RMS with the estimate moved by the nearest
    detected bend's midpoint offset (``strain_error_rms_aligned``: the strain error without the
    chainage error, which the bend location error reports); over the line: the RMS over every station.
    Strain as a fraction (x 100 for %)."""
    s = np.asarray(est["s_m"], float)
    tr = true_strain_profile(true_bends, s, outer_diameter_m)
    err = np.asarray(est["strain_total"], float) - tr["strain_total"]
    out = {"outer_diameter_m": float(outer_diameter_m), "strain_error_rms_line": float(np.sqrt(np.mean(err ** 2))),
           "strain_error_rms_h_line": float(np.sqrt(np.mean((np.asarray(est["strain_h"]) - tr["strain_h"]) ** 2))),
           "strain_error_rms_v_line": float(np.sqrt(np.mean((np.asarray(est["strain_v"]) - tr["strain_v"]) ** 2))),
           "bends": []}
    for i in range(len(true_bends["bend_id"])):
        a, b = float(true_bends["s_start_m"][i]), float(true_bends["s_end_m"][i])
        m = (s >= a - margin_m) & (s <= b + margin_m)
        if not m.any():
            continue
        inner = (s >= a) & (s <= b)
        out["bends"].append({
            "bend_id": int(true_bends["bend_id"][i]), "s_mid_m": 0.5 * (a + b),
            "angle_deg": math.degrees(float(true_bends["angle_rad"][i])), "radius_m": float(true_bends["radius_m"][i]),
            "strain_true": 0.5 * float(outer_diameter_m) / float(true_bends["radius_m"][i]),
            "strain_est_mean_in_bend": float(np.mean(np.asarray(est["strain_total"])[inner])) if inner.any() else None,
            "strain_error_rms": float(np.sqrt(np.mean(err[m] ** 2)))})
        if found is not None and len(found.get("bend_id", [])):
            fc = 0.5 * (np.asarray(found["s_start_m"], float) + np.asarray(found["s_end_m"], float))
            j = int(np.argmin(np.abs(fc - 0.5 * (a + b))))
            shift = float(fc[j] - 0.5 * (a + b))
            if abs(shift) <= 0.5 * (b - a) + 2.0:       # scenarios.score.score_bends' match
                out["bends"][-1]["strain_error_rms_aligned"] = _aligned_error(
                    s, np.asarray(est["strain_total"], float), tr, a, b, margin_m, shift)
    return out
