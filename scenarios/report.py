"""Plots of a run folder and one self-contained HTML report (PNG embedded as base64)."""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from navcore import rotations as rot
from navcore.schema import read_table, write_text_atomic
from scenarios import plots
from scenarios.score import align, attitude_error_n, enu_of, error_vs_distance, origin_of, path_length_m
from scenarios.score_cli import SUMMARY_KEYS, solutions_in


def _distance_fn(truth):
    org = origin_of(truth)
    return lambda tab: path_length_m(tab, org)


def error_states(truth, sol: dict) -> dict:
    """Filter errors against the truth (attitude, velocity, position in nav axes) with the filter's
    1-sigma, and the estimated biases: the content of the seed's Fig. 5 for a closed-loop filter."""
    m, tr = align(truth, sol)
    s = {k: np.asarray(v)[m] for k, v in sol.items()}
    org = origin_of(truth)
    pe, pt = enu_of(s, org), enu_of(tr, org)
    phi = attitude_error_n(rot.dcm_from_euler(s["roll_rad"], s["pitch_rad"], s["heading_rad"]),
                           rot.dcm_from_euler(tr["roll_rad"], tr["pitch_rad"], tr["heading_rad"]))
    ve = np.stack([s[f"vel_{a}_mps"] - tr[f"vel_{a}_mps"] for a in "enu"], axis=1)
    out = {"time_s": tr["time_s"], "attitude_deg": np.rad2deg(phi), "velocity_mps": ve, "position_m": pe - pt,
           "attitude_deg_sigma": np.rad2deg(np.stack([s["sigma_roll_rad"], s["sigma_pitch_rad"],
                                                     s["sigma_heading_rad"]], 1)),
           "velocity_mps_sigma": np.stack([s[f"sigma_vel_{a}_mps"] for a in "enu"], 1),
           "position_m_sigma": np.stack([s["sigma_e_m"], s["sigma_n_m"], s["sigma_u_m"]], 1),
           "gyro_bias_degps": np.rad2deg(np.stack([s[f"gyro_bias_{a}_radps"] for a in "xyz"], 1)),
           "accel_bias_mg": np.stack([s[f"accel_bias_{a}_mps2"] for a in "xyz"], 1) / 9.80665e-3}
    return out


def make_plots(out: Path, *, bends_found=None, curvature=None, pig_image=None) -> list[tuple[str, Path]]:
    out = Path(out)
    pdir = out / "plots"
    truth = read_table(out / "truth.parquet", "truth")
    sols = {k: read_table(p, "solution") for k, p in solutions_in(out).items()}
    made = []
    made.append(("Horizontal track: truth, uncorrected, corrected (seed Fig. 6)",
                 plots.plot_track(pdir / "track.png", truth, sols)))
    best = "smoother" if "smoother" in sols else "filter"
    if best in sols:
        made.append((f"Estimation errors with 1-sigma and estimated biases, {best} (seed Fig. 5)",
                     plots.plot_error_states(pdir / "error_states.png", error_states(truth, sols[best]),
                                             title=f"{best}: errors vs truth and estimated biases (seed Fig. 5)")))
    imu_p = out / "logs" / "imu.parquet"
    if imu_p.exists():
        made.append(("IMU data (seed Fig. 4)", plots.plot_imu(pdir / "imu.png", read_table(imu_p, "imu"))))
    evd = {k: error_vs_distance(truth, v) for k, v in sols.items()}
    made.append(("Horizontal error vs distance with the filter's 3-sigma band",
                 plots.plot_error_vs_distance(pdir / "error_vs_distance.png", evd)))
    made.append(("Height profile", plots.plot_height(pdir / "height.png", truth, sols, _distance_fn(truth))))
    bl = out / "labels" / "bends.parquet"
    if bl.exists():
        if bends_found is None and (out / "estimate" / "bends.parquet").exists():
            bends_found = read_table(out / "estimate" / "bends.parquet", "bends")
        made.append(("Bends found vs labelled", plots.plot_bends(pdir / "bends.png", read_table(bl, "bends"),
                                                                 bends_found, curvature)))
    made.append(("3D view: true and estimated centrelines" + (", pig at a bend" if pig_image is not None else ""),
                 plots.plot_3d(pdir / "pipeline_3d.png", truth, sols, image=pig_image)))
    return made


def _render_pig(sc):
    """Offscreen pybullet render of the pig at the first bend (None when rendering is unavailable)."""
    try:
        from twin.render import render_pig_at_bend
    except ImportError:
        return None
    try:
        return render_pig_at_bend(sc)
    except Exception as e:  # rendering is a nicety; the report must not fail because of it
        print(f"pigtwin: note: pig render skipped ({type(e).__name__}: {e})")
        return None


def _health_html(score: dict) -> str:
    h = score.get("health") if isinstance(score, dict) else None
    if not isinstance(h, dict):
        return ""
    reasons = "; ".join(str(r) for r in h.get("reasons") or []) or "all checks passed"
    return (f"<p><b>Estimator health: {html.escape(str(h.get('verdict')))}</b> ({html.escape(reasons)})"
            " -- estimator/health.py</p>")


def write_report(out: Path, res: dict | None, score: dict, sc=None) -> Path:
    out = Path(out)
    curvature = None
    if res is not None:
        try:
            from estimator.bends import curvature_profile

            curvature = curvature_profile(res["solution"].table)
        except Exception:
            curvature = None
    img = _render_pig(sc) if sc is not None else None
    made = make_plots(out, bends_found=res["bends"] if res else None, curvature=curvature, pig_image=img)
    kinds = [k for k in ("unaided", "uncorrected", "filter", "smoother") if k in score]
    rows = []
    for key, lab in SUMMARY_KEYS:
        vals = [score[k].get(key) for k in kinds]
        if all(v is None for v in vals):
            continue
        rows.append("<tr><th>" + html.escape(lab) + "</th>" + "".join(
            f"<td>{v:.4g}</td>" if v is not None else "<td>-</td>" for v in vals) + "</tr>")
    head = "<tr><th></th>" + "".join(f"<th>{html.escape(k)}</th>" for k in kinds) + "</tr>"
    figs = []
    for title, p in made:
        b64 = base64.b64encode(Path(p).read_bytes()).decode()
        figs.append(f"<figure><img src='data:image/png;base64,{b64}' alt='{html.escape(title)}'>"
                    f"<figcaption>{html.escape(title)}</figcaption></figure>")
    title = f"pigtwin run: {sc.id if sc is not None else out.name}"
    doc = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}figure{{margin:1.5em 0}}img{{max-width:100%}}
pre{{background:#f6f6f6;padding:1em;overflow:auto;max-height:30em}}</style></head><body>
<h1>{html.escape(title)}</h1>
<p>"unaided": the same strapdown navigator from the same static initialisation with no aiding at all (free inertial).
"uncorrected" (the seed's dashed track): odometer distance laid along the gyro-only attitude, no filter.</p>
{_health_html(score)}
<table>{head}{''.join(rows)}</table>
{''.join(figs)}
<h2>score.json</h2><pre>{html.escape(json.dumps(score, indent=1, default=str))}</pre>
</body></html>"""
    return write_text_atomic(out / "report.html", doc)
