"""Writing the estimator's outputs: solution.parquet, bends.parquet and GIS files of the centreline.

- ``solution.parquet``: the navcore 'solution' table (validated, atomic).
- ``bends.parquet``: the navcore 'bends' table.
- ``centreline.geojson``: a FeatureCollection (RFC 7946: WGS84 [lon_deg, lat_deg, height_m]) with
  the centreline LineString (decimated to ``spacing_m`` of arclength) and one Point per bend.
- ``centreline.kml``: the same LineString (and bend placemarks), ``altitudeMode clampToGround``: KML's
  "absolute" is above mean sea level, the solution's heights are WGS84 ellipsoidal (no geoid here), so
  the line is drawn on the terrain and the ellipsoidal heights stay in the coordinates (stated in the
  document's description).
- ``centreline.csv``: the decimated stations: time_s, arclength_m, lat_deg, lon_deg, height_m,
  roll_deg, pitch_deg, heading_deg (navigation convention) and sigma_e_m, sigma_n_m, sigma_u_m.
Degrees appear only in these GIS files, as their formats require.
"""
from __future__ import annotations

import io
import json
import math
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from navcore import schema

__all__ = ["write_solution", "write_bends", "write_weld_tally", "write_slips", "write_pipeline_outputs",
           "rejection_slips_of", "decimate_indices", "write_geojson", "write_kml", "write_csv"]


def decimate_indices(arclength_m, spacing_m: float) -> np.ndarray:
    """Indices of stations at least ``spacing_m`` apart in arclength (first and last included)."""
    s = np.asarray(arclength_m, float)
    n = len(s)
    if n == 0:
        return np.zeros(0, np.int64)
    if spacing_m <= 0:
        return np.arange(n)
    bins = np.floor((s - s[0]) / spacing_m).astype(np.int64)
    first = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
    if first[-1] != n - 1:
        first = np.r_[first, n - 1]
    return first


def _coords(table, idx):
    lat = np.degrees(np.asarray(table["lat_rad"], float)[idx])
    lon = np.degrees(np.asarray(table["lon_rad"], float)[idx])
    h = np.asarray(table["height_m"], float)[idx]
    return lon, lat, h


def _bend_points(table, bends):
    if bends is None or len(bends.get("bend_id", [])) == 0:
        return []
    s = np.asarray(table["arclength_m"], float)
    sm = np.maximum.accumulate(s)
    keep = np.r_[True, np.diff(sm) > 1e-9]
    out = []
    for i in range(len(bends["bend_id"])):
        sc = 0.5 * (float(bends["s_start_m"][i]) + float(bends["s_end_m"][i]))
        lat = np.degrees(np.interp(sc, sm[keep], np.asarray(table["lat_rad"], float)[keep]))
        lon = np.degrees(np.interp(sc, sm[keep], np.asarray(table["lon_rad"], float)[keep]))
        h = float(np.interp(sc, sm[keep], np.asarray(table["height_m"], float)[keep]))
        out.append({
            "lon": float(lon), "lat": float(lat), "h": h, "bend_id": int(bends["bend_id"][i]),
            "s_start_m": float(bends["s_start_m"][i]), "s_end_m": float(bends["s_end_m"][i]),
            "angle_deg": math.degrees(float(bends["angle_rad"][i])), "radius_m": float(bends["radius_m"][i]),
            "direction": str(bends["direction"][i]),
        })
    return out


def write_geojson(path, table, bends=None, spacing_m: float = 0.5, properties: dict | None = None) -> Path:
    idx = decimate_indices(table["arclength_m"], spacing_m)
    lon, lat, h = _coords(table, idx)
    coords = [[round(float(a), 9), round(float(b), 9), round(float(c), 3)] for a, b, c in zip(lon, lat, h)]
    s = np.asarray(table["arclength_m"], float)
    feats = [{"type": "Feature",
              "geometry": {"type": "LineString", "coordinates": coords},
              "properties": {"name": "pigtwin centreline", "length_m": float(s[-1] - s[0]),
                             "t_start_s": float(table["time_s"][0]), "t_end_s": float(table["time_s"][-1]),
                             **(properties or {})}}]
    for b in _bend_points(table, bends):
        feats.append({"type": "Feature",
                      "geometry": {"type": "Point", "coordinates": [round(b["lon"], 9), round(b["lat"], 9),
                                                                    round(b["h"], 3)]},
                      "properties": {k: v for k, v in b.items() if k not in ("lon", "lat", "h")}})
    obj = {"type": "FeatureCollection", "features": feats}
    return schema.write_text_atomic(path, json.dumps(obj, separators=(",", ":")) + "\n")


KML_HEIGHT_NOTE = ("heights are WGS84 ellipsoidal [m], not above mean sea level: drawn clamped to the ground "
                   "(KML's absolute mode would read them as orthometric)")


def heading_deg_0_360(heading_rad, decimals: int = 5):
    """Heading in degrees in [0, 360) after rounding to ``decimals`` (np.mod alone gives 360.0 for -1e-15
    and the CSV's %.5f prints 359.999999 as 360.00000)."""
    h = np.mod(np.round(np.degrees(np.asarray(heading_rad, float)), decimals), 360.0)
    return np.where(h >= 360.0, 0.0, h)


def write_kml(path, table, bends=None, spacing_m: float = 0.5, name: str = "pigtwin centreline") -> Path:
    idx = decimate_indices(table["arclength_m"], spacing_m)
    lon, lat, h = _coords(table, idx)
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack([lon, lat, h]), fmt=["%.9f", "%.9f", "%.3f"], delimiter=",", newline=" ")
    coord_text = buf.getvalue().strip()
    parts = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<kml xmlns="http://www.opengis.net/kml/2.2">', "<Document>", f"<name>{escape(name)}</name>",
             f"<description>{KML_HEIGHT_NOTE}</description>",
             "<Placemark>", f"<name>{escape(name)}</name>", "<LineString>", "<altitudeMode>clampToGround</altitudeMode>",
             f"<coordinates>{coord_text}</coordinates>", "</LineString>", "</Placemark>"]
    for b in _bend_points(table, bends):
        parts += ["<Placemark>", f"<name>bend {b['bend_id']}</name>",
                  f"<description>{escape(b['direction'])} {b['angle_deg']:.2f} deg, R {b['radius_m']:.2f} m, "
                  f"s {b['s_start_m']:.2f}-{b['s_end_m']:.2f} m</description>",
                  "<Point><altitudeMode>clampToGround</altitudeMode>"
                  f"<coordinates>{b['lon']:.9f},{b['lat']:.9f},{b['h']:.3f}</coordinates></Point>", "</Placemark>"]
    parts += ["</Document>", "</kml>"]
    return schema.write_text_atomic(path, "\n".join(parts) + "\n")


def write_csv(path, table, spacing_m: float = 0.5) -> Path:
    idx = decimate_indices(table["arclength_m"], spacing_m)
    lon, lat, h = _coords(table, idx)
    g = {c: np.asarray(table[c], float)[idx] for c in ("time_s", "arclength_m", "roll_rad", "pitch_rad",
                                                       "heading_rad", "sigma_e_m", "sigma_n_m", "sigma_u_m")}
    buf = io.StringIO()
    buf.write("time_s,arclength_m,lat_deg,lon_deg,height_m,roll_deg,pitch_deg,heading_deg,sigma_e_m,sigma_n_m,"
              "sigma_u_m\n")
    a = np.column_stack([g["time_s"], g["arclength_m"], lat, lon, h, np.degrees(g["roll_rad"]),
                         np.degrees(g["pitch_rad"]), heading_deg_0_360(g["heading_rad"]),
                         g["sigma_e_m"], g["sigma_n_m"], g["sigma_u_m"]])
    np.savetxt(buf, a, fmt=["%.4f", "%.4f", "%.9f", "%.9f", "%.4f", "%.5f", "%.5f", "%.5f", "%.4f", "%.4f", "%.4f"],
               delimiter=",")
    return schema.write_text_atomic(path, buf.getvalue())


def write_bends(out_dir, bends: dict, metadata: dict | None = None) -> Path:
    return schema.write_table(Path(out_dir) / "bends.parquet", "bends", bends, metadata=metadata)


def write_weld_tally(out_dir, welds: dict, metadata: dict | None = None) -> Path:
    """welds.parquet: the detected welds in the tally (``estimator.welds.detect_welds``, ``in_tally``)."""
    keep = np.asarray(welds["in_tally"], bool)
    cols = ("time_s", "distance_m", "confidence", "weld_id", "n_shocks", "pair_spacing_m", "snr", "curvature_step_1pm")
    return schema.write_table(Path(out_dir) / "welds.parquet", "weld_tally",
                              {c: np.asarray(welds[c])[keep] for c in cols}, metadata=metadata)


def write_slips(out_dir, slips: dict, metadata: dict | None = None) -> Path:
    """slips.parquet: the slips of ``estimator.joints.slips_table``."""
    return schema.write_table(Path(out_dir) / "slips.parquet", "joint_slips", slips, metadata=metadata)


def rejection_slips_of(sol, logs, joints: dict) -> dict:
    """estimator.joints.rejection_slips from an aided Solution: its speed and speed sigma, the epochs
    where its odometer (or joint_length) rows were rejected, and the log's odometer."""
    from .joints import rejection_slips

    tab = sol.table
    sp = np.sqrt(sum(np.asarray(tab[f"vel_{a}_mps"], float) ** 2 for a in "enu"))
    ss = np.sqrt(sum(np.asarray(tab[f"sigma_vel_{a}_mps"], float) ** 2 for a in "enu"))
    rej = np.zeros(len(tab["time_s"]), bool)
    for name in ("odometer", "joint_length"):
        g = sol.innovations.get(name)
        if g is not None and len(g["rejected"]) == len(rej):
            rej |= np.asarray(g["rejected"]).any(axis=1)
    odo = logs.get("odometer") if isinstance(logs, dict) else logs.odometer
    return rejection_slips(tab["time_s"], sp, ss, np.asarray(odo["time_s"], float),
                           np.asarray(odo["odo_distance_m"], float), rej, joints)


def write_pipeline_outputs(out_dir, logs, cfg, sol=None, *, slips: bool = True, keep: dict | None = None) -> dict:
    """welds.parquet (the weld tally) and, with ``slips``, slips.parquet (joint slips, plus the aided
    solution's odometer-rejection slips where the joints do not tell) in ``out_dir``; ``cfg``: anything
    with pipe_tally_m / pipe_tally_sigma_m / joint_length_m (an EstimatorConfig). Returns the
    estimate.json entries: outputs, welds, joints; ``keep`` (a dict) gets the joint table as "joints"
    (estimator.bends' joint-corrected line distance)."""
    from .joints import merge_slips, slips_table
    from .observations.joint_length import joint_analysis

    welds, joints = joint_analysis(logs, cfg)
    if keep is not None:
        keep["joints"] = joints
    out = {"outputs": {"welds": str(write_weld_tally(out_dir, welds))},
           "welds": {**welds["info"], "in_tally": int(np.sum(welds["in_tally"]))}, "joints": dict(joints["info"])}
    if slips:
        sl = slips_table(joints)
        out["joints"]["slips_from_joints"] = int(len(sl["slip_id"]))
        odo = logs.get("odometer") if isinstance(logs, dict) else getattr(logs, "odometer", None)
        if sol is not None and odo is not None:
            rs = rejection_slips_of(sol, logs, joints)
            out["joints"]["slips_from_rejections"] = int(len(rs["slip_id"]))
            sl = merge_slips(sl, rs)
        out["outputs"]["slips"] = str(write_slips(out_dir, sl))
        out["joints"]["slips_reported"] = int(len(sl["slip_id"]))
    return out


def write_solution(out_dir, table: dict, *, bends: dict | None = None, metadata: dict | None = None,
                   spacing_m: float = 0.5) -> dict:
    """Write solution.parquet (+ bends.parquet if given) and the GIS files. Returns name -> path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"solution": schema.write_table(out / "solution.parquet", "solution", table, metadata=metadata)}
    if bends is not None:
        paths["bends"] = write_bends(out, bends, metadata=metadata)
    paths["geojson"] = write_geojson(out / "centreline.geojson", table, bends, spacing_m)
    paths["kml"] = write_kml(out / "centreline.kml", table, bends, spacing_m)
    paths["csv"] = write_csv(out / "centreline.csv", table, spacing_m)
    return paths
