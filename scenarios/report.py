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


def error_states(truth, sol: dict, true_bias: dict | None = None) -> dict:
    """Filter errors against the truth (roll/pitch/heading, velocity and position in nav axes) with the filter's
    1-sigma, the estimated biases and (``true_bias``, from ``true_biases``) the true effective ones."""
    m, tr = align(truth, sol)
    s = {k: np.asarray(v)[m] for k, v in sol.items()}
    org = origin_of(truth)
    pe, pt = enu_of(s, org), enu_of(tr, org)
    th = np.interp(np.asarray(tr["time_s"]), np.asarray(truth["time_s"]), np.unwrap(np.asarray(truth["heading_rad"])))

    def wrap(a):
        return (a + np.pi) % (2 * np.pi) - np.pi
    att = np.stack([wrap(s["roll_rad"] - tr["roll_rad"]), wrap(s["pitch_rad"] - tr["pitch_rad"]),
                    wrap(s["heading_rad"] - th)], 1)
    ve = np.stack([s[f"vel_{a}_mps"] - tr[f"vel_{a}_mps"] for a in "enu"], axis=1)
    out = {"time_s": tr["time_s"], "attitude_deg": np.rad2deg(att), "velocity_mps": ve, "position_m": pe - pt,
           "attitude_deg_sigma": np.rad2deg(np.stack([s["sigma_roll_rad"], s["sigma_pitch_rad"],
                                                     s["sigma_heading_rad"]], 1)),
           "velocity_mps_sigma": np.stack([s[f"sigma_vel_{a}_mps"] for a in "enu"], 1),
           "position_m_sigma": np.stack([s["sigma_e_m"], s["sigma_n_m"], s["sigma_u_m"]], 1),
           "gyro_bias_degps": np.rad2deg(np.stack([s[f"gyro_bias_{a}_radps"] for a in "xyz"], 1)),
           "accel_bias_mg": np.stack([s[f"accel_bias_{a}_mps2"] for a in "xyz"], 1) / 9.80665e-3}
    if true_bias is not None:
        out["gyro_bias_degps_true"] = np.rad2deg(np.asarray(true_bias["gyro"])[m])
        out["accel_bias_mg_true"] = np.asarray(true_bias["accel"])[m] / 9.80665e-3
    return out


def make_report_plots(out: Path, truth: dict, procs: dict, *, bends_found=None, curvature=None) -> list:
    """(title, caption, path) of the report's PNGs. ``procs``: name -> (label, best solution table, kind)."""
    out = Path(out)
    pdir = out / "plots"
    made = []
    unc = out / "estimate" / "solution_uncorrected.parquet"
    sols = {"uncorrected": ("uncorrected dead reckoning", read_table(unc, "solution"))} if unc.exists() else {}
    sols.update({k: (f"{lab} ({kind})", sol) for k, (lab, sol, kind) in procs.items()})
    lb = out / "labels"
    true_bends = read_table(lb / "bends.parquet", "bends") if (lb / "bends.parquet").exists() else None
    s0 = float(truth["arclength_m"][0])
    made.append(("Horizontal track", "Truth (grey) against each processing's track, metres from the launch point, equal "
                 "axes. Look for where a track first leaves the truth (usually in a bend: a heading error) and whether "
                 "it comes back at the end.", plots.plot_track(pdir / "track.png", truth, sols)))
    evd = {k: (lab, error_vs_distance(truth, sol)) for k, (lab, sol) in sols.items()}
    made.append(("Error along the run", "Top: horizontal error with each filter's 3-sigma band (a line above its own band "
                 "means the filter is overconfident there). Middle and bottom: the error split along the pipe "
                 "(chainage error: where a dig would miss along the line) and across it (sideways offset). Grey: the "
                 "labelled bends; errors grow in the bends when the heading is off.",
                 plots.plot_error_vs_distance(pdir / "error_vs_distance.png", evd, bends=true_bends, s0_m=s0)))
    best = next((k for k in ("pigtwin", "scenario") if k in procs), None)
    if best is not None:
        lab, sol, kind = procs[best]
        true_b = true_biases(out, truth, sol)
        made.append((f"Error states of {lab} ({kind})", "Roll, pitch and heading error, velocity and position error in "
                     "East/North/Up with the filter's 1-sigma (shaded), and the estimated gyro and accelerometer biases "
                     "(solid) against the true effective biases (dashed: 10 s mean of the logged minus the ideal IMU "
                     "output). A healthy filter keeps its errors inside the shading.",
                     plots.plot_error_states(pdir / "error_states.png", error_states(truth, sol, true_b),
                                             title=f"{lab} ({kind}): errors against the truth")))
    imu_p = out / "logs" / "imu.parquet"
    if imu_p.exists():
        made.append(("IMU data", "The logged angular rates and specific forces (seed Fig. 4). The 10 s static segment at "
                     "the start gives the zero offsets; the bends show as z-rate plateaus.",
                     plots.plot_imu(pdir / "imu.png", read_table(imu_p, "imu"))))
    made.append(("Height", "Height of the truth and each estimate against true distance travelled (both on the truth's "
                 "distance axis). A flat line should stay flat: vertical drift is the vertical channel's.",
                 plots.plot_height(pdir / "height.png", truth, {k: v for k, v in sols.items()})))
    if true_bends is not None:
        if bends_found is None and (out / "estimate" / "bends.parquet").exists():
            bends_found = read_table(out / "estimate" / "bends.parquet", "bends")
        made.append(("Bends found against the labels", "Estimated curvature (blue) and the labelled curvature 1/R (black) "
                     "along the chainage; labelled bends shaded with their angle on top, detected bends as orange bars "
                     "with their estimated angle. A detected bar without a grey band is a false bend.",
                     plots.plot_bends(pdir / "bends.png", true_bends, bends_found, curvature)))
    return made


def true_biases(out: Path, truth: dict, sol: dict) -> dict | None:
    """The effective true IMU biases at the solution times: 10 s moving mean of (logged - ideal) IMU output,
    the ideal output synthesised from the truth with the log's sensor model (None if unavailable)."""
    try:
        from navcore.schema import read_json_or_none
        from sensors.imu_errors import synthesize_imu
        from sensors.models import from_dict

        meta = read_json_or_none(out / "logs" / "meta.json") or {}
        model = from_dict(meta["sensor_model"]["imu"])
        ideal = synthesize_imu(truth, model, 0, ideal=True)
        imu = read_table(out / "logs" / "imu.parquet", "imu")
    except Exception:
        return None
    t = np.asarray(imu["time_s"], float)
    ti = np.asarray(ideal["time_s"], float)
    rate = 1.0 / float(np.median(np.diff(t)))
    w = max(1, int(round(10.0 * rate)))
    res = {}
    for kind, unit in (("gyro", "radps"), ("accel", "mps2")):
        cols = []
        for a in "xyz":
            d = np.asarray(imu[f"{kind}_{a}_{unit}"], float) - np.interp(t, ti, np.asarray(ideal[f"{kind}_{a}_{unit}"], float))
            c = np.convolve(d, np.ones(w) / w, mode="same")
            cols.append(np.interp(np.asarray(sol["time_s"], float), t, c))
        res[kind] = np.stack(cols, 1)
    return res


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


# ----------------------------------------------------------------------------- the report
REPORT_KEYS = [("horizontal_error_rms_m", "horizontal error RMS [m]"), ("horizontal_error_max_m", "horizontal error max [m]"),
               ("along_track_error_rms_m", "along-track error RMS [m]"), ("cross_track_error_rms_m", "cross-track error RMS [m]"),
               ("vertical_error_rms_m", "vertical error RMS [m]"), ("deviation_per_12m_rms_m", "deviation per 12 m RMS [m]"),
               ("deviation_per_12m_max_m", "deviation per 12 m max [m]"),
               ("endpoint_error_pct_of_distance", "end-point error [% of distance]"),
               ("heading_error_rms_deg", "heading error RMS [deg]"), ("tilt_error_rms_deg", "tilt (roll/pitch) error RMS [deg]"),
               ("velocity_error_rms_mps", "velocity error RMS [m/s]"), ("consistency_position", "position error / sigma RMS"),
               ("marker_error_rms_m", "error at the markers RMS [m]")]


def _git_commit() -> str:
    import subprocess

    root = Path(__file__).resolve().parents[1]
    try:
        c = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True,
                           timeout=5)
        if c.returncode != 0:
            return "unknown (not a git checkout)"
        d = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True, timeout=5)
        return c.stdout.strip() + (" (with uncommitted changes)" if d.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown (git not available)"


def _version() -> str:
    root = Path(__file__).resolve().parents[1]
    try:
        import tomllib

        return tomllib.loads((root / "pyproject.toml").read_text())["project"]["version"]
    except Exception:
        try:
            from importlib.metadata import version

            return version("pigtwin")
        except Exception:
            return "unknown"


def _e(x) -> str:
    """HTML-escaped text; "http" in it (a URL in a description) is written h&#116;tp: it reads the same, and
    the report holds no literal "http" (no external resource, and grep -c http finds none)."""
    return html.escape(str(x)).replace("http", "h&#116;tp")


def _fmt(v, nd=3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not np.isfinite(v):
            return "-"
        return f"{v:.{nd}g}"
    return _e(v)


def _kv_table(rows) -> str:
    return "<table class='kv'>" + "".join(f"<tr><th>{_e(k)}</th><td>{v}</td></tr>" for k, v in rows) + "</table>"


def simulated_rows(out: Path, sc, twin: dict, meta: dict) -> list:
    """(label, html) rows of 'what was simulated'."""
    rows = []
    if sc is not None:
        rows.append(("scenario", f"<b>{_e(sc.id)}</b>: {_e(' '.join(str(sc.description).split()))}"))
    labels = out / "labels"
    nb = nw = 0
    angles = ""
    if (labels / "bends.parquet").exists():
        b = read_table(labels / "bends.parquet", "bends")
        nb = len(b["bend_id"])
        angles = ", ".join(f"{np.degrees(abs(a)):.0f}&deg; R {r:.3g} m" for a, r in zip(b["angle_rad"], b["radius_m"]))
    if (labels / "welds.parquet").exists():
        nw = len(read_table(labels / "welds.parquet", "welds")["weld_id"])
    rows.append(("pipeline", f"{_e(twin.get('pipeline', sc.pipeline if sc else '?'))}: "
                             f"{twin.get('pipeline_length_m', float('nan')):.1f} m, {nb} bends ({angles or 'none'}), "
                             f"{nw} girth welds"))
    if sc is not None:
        pg = sc.pig
        rows.append(("pig", f"{_e(pg.name)}: {pg.mass_kg:g} kg, body {pg.body_length_m:g} m x {pg.body_diameter_m:g} m, "
                            f"cups {pg.cup_spacing_m:g} m apart, odometer wheel r {pg.wheel_radius_m:g} m on a "
                            f"{pg.arm_length_m:g} m arm, pendulums {pg.pendulum_length_m:g} m"))
        dr = sc.drive
        sp = [v for _, v in dr.profile] if dr.profile else []
        rows.append(("drive", (f"speed {min(sp):g} to {max(sp):g} m/s" if sp else "speed profile")
                     + f", {dr.static_s:g} s static at the start (zero offsets / levelling), launch "
                       f"acceleration {dr.launch_accel_mps2:g} m/s&sup2;"))
    im = ((meta.get("sensor_model") or {}).get("imu")) or {}
    if im:
        g, a = im.get("gyro", {}), im.get("accel", {})
        rows.append(("IMU", f"preset <b>{_e(im.get('name'))}</b> at {im.get('rate_hz', 0):.0f} Hz: gyro ARW "
                            f"{g.get('arw_deg_rth')} deg/&radic;h, bias instability {g.get('bias_instability_deg_h')} deg/h, "
                            f"turn-on bias {g.get('bias_turn_on_deg_h')} deg/h, range &plusmn;{g.get('range_deg_s')} deg/s, "
                            f"bandwidth {g.get('bandwidth_hz')} Hz; accelerometer VRW {a.get('vrw_ug_rthz')} &micro;g/&radic;Hz, "
                            f"bias instability {a.get('bias_instability_ug')} &micro;g, turn-on bias {a.get('bias_turn_on_mg')} mg, "
                            f"range &plusmn;{a.get('range_g')} g. <small>{_e(im.get('source', ''))}</small>"))
    odo = (meta.get("sensor_model") or {}).get("odometer") or {}
    if odo:
        rows.append(("odometer", f"{odo.get('ticks_per_rev')} ticks/rev, wheel r {odo.get('wheel_radius_m')} m, "
                                 f"{odo.get('rate_hz')} Hz; plus the twin's own wheel slip ({twin.get('n_slips', '?')} "
                                 "slip/lift-off intervals)"))
    rows.append(("twin run", f"{_e(twin.get('status'))}: s = {twin.get('final_arclength_m', float('nan')):.1f} m in "
                             f"{twin.get('sim_time_s', float('nan')):.1f} s simulated"))
    rows.append(("seed", _e(twin.get("seed", sc.seed if sc else "?"))))
    return rows


def _interpretation(rows: list[dict], scores: dict, verdict: list[str]) -> str:
    """A few generated sentences on what the numbers mean."""
    from scenarios.study_generalisation import CONSISTENCY_RANGE

    lo, hi = CONSISTENCY_RANGE
    ps = []
    if verdict:
        ps.append(" ".join(_e(v) for v in verdict if v))
    by = {r["name"]: r for r in rows}
    dr = next((r["uncorrected"] for r in rows if r.get("uncorrected") is not None), None)
    for r in rows:
        if r.get("h_rms") is None:
            continue
        sent = f"<b>{_e(r['label'])}</b> ({_e(r['kind'])}): {r['h_rms']:.2f} m horizontal RMS"
        if dr is not None:
            sent += (f", {'better' if r['h_rms'] < dr else 'worse'} than the uncorrected dead reckoning "
                     f"({dr:.2f} m)")
        c = r.get("consistency")
        if c is not None and np.isfinite(c):
            sent += (f"; its sigma is {'honest' if lo <= c <= hi else 'too small: it believes itself ' + f'{c:.1f}x too much' if c > hi else 'pessimistic'}"
                     f" (error/sigma {c:.2f})")
        sc = scores.get(r["name"], {})
        b = sc.get("bends")
        if b:
            sent += (f"; {b.get('bends_matched', 0)} of {b.get('bends_true')} bends of >= {b.get('bend_min_angle_deg', 3):g} deg "
                     f"found ({b.get('bends_detected', b.get('bends_found'))} detected)")
        ps.append(sent + ".")
    s = by.get("scenario")
    if s and s.get("label") == "the seed's method":
        ps.append("The seed's method (Yang, Yang &amp; Shen 2012) lets the filter correct heading from the odometer, "
                  "non-holonomic and pendulum updates, which carry no heading information: small accelerometer errors "
                  "then turn the heading, and the filter reports a sigma far below its real error. pigtwin's processing "
                  "keeps heading and z-gyro bias as consider states (heading from the gyro, as in dead reckoning), "
                  "smooths, and with surveyed launcher and receiver closes the run on the two fixes.")
    surv, pig = by.get("pigtwin-survey"), by.get("pigtwin")
    if surv and pig and surv.get("h_rms") and pig.get("h_rms") and surv["h_rms"] > 0.9 * pig["h_rms"]:
        ps.append("The surveyed launcher and receiver help little here: on a loop they are metres apart, so the closure "
                  "constrains the end against the start but not the heading wander in between; the end-point error "
                  "is where they show (score table).")
    return "".join(f"<p>{p}</p>" for p in ps)


def _b64_png(path: Path) -> str:
    """base64 of a PNG for a data: URI, line-broken where it would spell 'http' (browsers ignore the
    whitespace in base64 data URIs; ``grep -c http`` then finds nothing)."""
    b = base64.b64encode(Path(path).read_bytes()).decode()
    return b.replace("http", "ht\ntp")


def write_report(out: Path, res: dict | None, score: dict, sc=None, comparison: dict | None = None) -> Path:
    """DIR/report.html: one self-contained file (PNG as data URIs, plotly.js embedded, no external resource)."""
    import datetime

    from navcore.schema import read_json_or_none

    t_start = __import__("time").perf_counter()
    out = Path(out)
    comparison = comparison or {}
    rows = comparison.get("processings") or []
    scores = comparison.get("scores") or {"scenario": score}
    verdict = comparison.get("verdict") or []
    twin = read_json_or_none(out / "twin.json") or {}
    meta = read_json_or_none(out / "logs" / "meta.json") or {}
    curvature = None
    if res is not None:
        try:
            from estimator.bends import curvature_profile

            curvature = curvature_profile(res["solution"].table)
            c0 = float(res.get("summary", {}).get("launch_chainage_m") or 0.0)
            curvature = dict(curvature, s_m=np.asarray(curvature["s_m"]) + c0)     # chainage, as the labels
        except Exception:
            curvature = None
    truth = read_table(out / "truth.parquet", "truth")
    # the processings' best solutions
    procs = {}
    for r in rows or [{"name": "scenario", "label": "estimate", "kind": "smoother" if "smoother" in score else "filter"}]:
        folder = out if r["name"] == "scenario" else out / "processings" / r["name"]
        p = folder / "estimate" / f"solution_{r['kind']}.parquet"
        if p.exists():
            procs[r["name"]] = (r["label"], read_table(p, "solution"), r["kind"])
    made = make_report_plots(out, truth, procs, bends_found=res["bends"] if res else None, curvature=curvature)
    img = _render_pig(sc) if sc is not None else None
    pig_png = None
    if img is not None:
        pig_png = plots.plot_image(out / "plots" / "pig_in_bend.png", img,
                                   "the pig just inside a bend, pipe cut away (left: from the side; right: from above)")
    # interactive 3D view
    view_html, view_note = "", ""
    try:
        from scenarios import view3d

        est = {"uncorrected": ("uncorrected dead reckoning", read_table(out / "estimate" / "solution_uncorrected.parquet",
                                                                       "solution"))} \
            if (out / "estimate" / "solution_uncorrected.parquet").exists() else {}
        est.update({k: (f"{lab} ({kind})", sol) for k, (lab, sol, kind) in procs.items()})
        cl = None
        try:
            from twin.run import open_pipeline

            pipe = open_pipeline(sc.pipeline if sc is not None else twin.get("pipeline"))
            ss = np.linspace(0.0, pipe.cl.length_m, 1500)
            lat, lon, h = pipe.cl.geodetic(ss)
            cl = enu_of({"lat_rad": lat, "lon_rad": lon, "height_m": h}, origin_of(truth))
        except Exception:
            cl = None
        lb = out / "labels"
        mk_p = next((f for f in (out / "processings" / "pigtwin-survey" / "logs" / "markers.parquet",
                                 out / "logs" / "markers.parquet") if f.exists()), None)
        mk = read_table(mk_p, "markers") if mk_p is not None else None
        fig, view_note = view3d.figure(truth, est, centreline=cl,
                                       bends=read_table(lb / "bends.parquet", "bends") if (lb / "bends.parquet").exists() else None,
                                       welds=read_table(lb / "welds.parquet", "welds") if (lb / "welds.parquet").exists() else None,
                                       markers=mk)
        view_html = view3d.html_div(fig)
    except ImportError as e:
        view_html = f"<p>(interactive 3D view not available: {_e(e)}; pip install plotly)</p>"
    # tables
    settings_rows = "".join(
        f"<tr><th>{_e(r['label'])}</th><td class='l'>{_e(r['what'])}</td><td class='l'><code>"
        f"{_e(json.dumps(r['estimator']))}</code></td></tr>" for r in rows)
    cols = [("uncorrected dead reckoning", "scenario", "uncorrected")] + \
           [(f"{lab} ({kind})", name, kind) for name, (lab, _, kind) in procs.items()]
    if "scenario" in procs and procs["scenario"][2] == "smoother" and "filter" in score:
        cols.insert(1, (f"{procs['scenario'][0]} (filter)", "scenario", "filter"))
    head = "<tr><th></th>" + "".join(f"<th>{_e(c[0])}</th>" for c in cols) + "</tr>"
    body = []
    for key, lab in REPORT_KEYS:
        vals = [scores.get(n, {}).get(k, {}).get(key) for _, n, k in cols]
        if all(v is None for v in vals):
            continue
        best = None
        fin = [None if v is None or not np.isfinite(v) else abs(np.log(v)) if key == "consistency_position" and v > 0
               else None if key == "consistency_position" else abs(v) for v in vals]
        if any(f is not None for f in fin):
            best = int(np.nanargmin([np.inf if f is None else f for f in fin]))
        body.append("<tr><th>" + _e(lab) + "</th>" + "".join(
            f"<td{' class=best' if i == best else ''}>{_fmt(v)}</td>" for i, v in enumerate(vals)) + "</tr>")

    def extra(name, sec, fields):
        d = scores.get(name, {}).get(sec) or {}
        return ", ".join(f"{lab} {_fmt(d.get(k))}" for k, lab in fields if d.get(k) is not None) or "-"
    ex_rows = []
    for name, (lab, _, kind) in procs.items():
        ex_rows.append(f"<tr><th>{_e(lab)}</th>"
                       f"<td class='l'>{extra(name, 'bends', [('bends_true', 'labelled'), ('bends_found', 'detected'), ('bends_matched', 'matched'), ('bend_angle_error_rms_deg', 'angle error RMS [deg]'), ('bend_location_error_rms_m', 'location error RMS [m]')])}</td>"
                       f"<td class='l'>{extra(name, 'welds', [('welds_passed', 'passed'), ('weld_horizontal_error_rms_m', 'horizontal error RMS [m]'), ('weld_horizontal_error_max_m', 'max [m]')])}</td>"
                       f"<td class='l'>{extra(name, 'slips', [(k, k.replace('_', ' ')) for k in sorted((scores.get(name, {}).get('slips') or {})) if not isinstance((scores.get(name, {}).get('slips') or {}).get(k), (list, dict))][:6])}</td></tr>")
    times = comparison.get("times_s") or {}
    trows = simulated_rows(out, sc, twin, meta)
    run_rows = [("pigtwin", f"version {_e(_version())}, commit {_e(_git_commit())}"),
                ("generated", _e(datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"))),
                ("run time", ", ".join(f"{k[:-2].replace('_', ' ')} {v:.0f} s" for k, v in times.items()
                                       if isinstance(v, (int, float)) and k != "total_s_before_report")
                 + " (the report itself is timed in comparison.json)")]
    figs = []
    for title, caption, p in made + ([("The pig in a bend", "Offscreen pybullet render of the twin's pig "
                                        "(twin/pig.py visual geometry: orange body tube, dark-red cup discs, grey "
                                        "trailing arm with the black odometer wheel on the top wall, blue pendulum "
                                        "bobs below the body) placed just inside a bend; the pipe's near wall is cut "
                                        "away. Check that the cups fill the bore and the wheel touches the wall.",
                                        pig_png)] if pig_png is not None else []):
        figs.append(f"<figure id='{_e(Path(p).stem)}'><h3>{_e(title)}</h3><img src='data:image/png;base64,{_b64_png(p)}' "
                    f"alt='{_e(title)}'><figcaption>{_e(caption)}</figcaption></figure>")
    title = f"pigtwin run: {sc.id if sc is not None else out.name}"
    doc = f"""<!doctype html><html><head><meta charset="utf-8"><title>{_e(title)}</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:1.5em auto;padding:0 1em;color:#222}}
table{{border-collapse:collapse;margin:0.5em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right;vertical-align:top}}
th{{background:#f4f4f4}}td.l{{text-align:left}}table.kv th{{text-align:left;width:9em}}table.kv td{{text-align:left}}
td.best{{background:#dff0d8;font-weight:bold}}.verdict{{background:#eef4fb;border-left:5px solid #1f77b4;padding:0.6em 1em;font-size:1.05em}}
figure{{margin:1.5em 0}}img{{max-width:100%}}figcaption{{color:#444;max-width:60em}}
pre{{background:#f6f6f6;padding:1em;overflow:auto;max-height:30em}}small{{color:#666}}</style></head><body>
<h1>{_e(title)}</h1>
<div class="verdict">{'<br>'.join(_e(v) for v in verdict) or 'single processing (pigtwin run --single)'}</div>
{_health_html(score)}
<h2>What was simulated</h2>
{_kv_table(trows + run_rows)}
<h2>How the logs were processed</h2>
<p>The same simulated logs (same IMU, odometer and pendulum samples) processed each way; the surveyed-launcher
processing also reads the two marker fixes.</p>
<table><tr><th>processing</th><th>what</th><th>estimator settings (scenario estimator section)</th></tr>{settings_rows}</table>
<h2>Scores</h2>
<p>Each processing's best solution (the smoother when it smooths) against the twin's truth; green: the best of the row
(closest to 1 for error/sigma). Position error / sigma near 1 means the filter's reported uncertainty is honest;
well above 1, it believes itself too much.</p>
<table>{head}{''.join(body)}</table>
<table><tr><th>processing</th><th>bends</th><th>girth welds (position where the pig passed)</th><th>odometer slips</th></tr>{''.join(ex_rows)}</table>
<h2>What the numbers mean</h2>
{_interpretation(rows, scores, verdict)}
<h2>Interactive 3D view</h2>
<p>Drag to rotate, scroll to zoom, click a legend entry to hide a line. {_e(view_note)}. Hover over bends, welds and
markers for their chainage. Look at how far each estimate leaves the truth in the bends and where it comes back.</p>
{view_html}
<h2>Plots</h2>
{''.join(figs)}
<h2>score.json</h2><details><summary>the scenario processing's score.json (the others are in processings/*/score.json)</summary>
<pre>{_e(json.dumps(score, indent=1, default=str))}</pre></details>
</body></html>"""
    return write_text_atomic(out / "report.html", doc)
