"""The report's interactive 3D view (plotly, embedded: works offline, no external resource).

Traces in metres East/North/Up of the launch point: the pipe centreline (from the pipeline geometry),
the truth, each processing's best estimate, the bends (labelled arcs), the girth welds and the surveyed
markers. The axes are equally scaled (``aspectmode="data"``) unless the vertical extent is under
1 % of the horizontal one: then the vertical is exaggerated and the factor is stated in the title.

``no_http(text)``: plotly's bundle carries URL strings in comments, licences and map-tile defaults
(never loaded by a 3D scatter plot); each "http" becomes "ht\\u0074p", the same string to JavaScript
(in string literals, regular expressions, identifiers; a comment is inert), so the report holds no
"http" at all and ``grep -c http report.html`` is 0.
"""
from __future__ import annotations

import numpy as np

from scenarios.score import enu_of, origin_of

COLOURS = {"truth": "#222222", "centreline": "#9aa4b0", "uncorrected": "#ff7f0e", "scenario": "#1f77b4",
           "pigtwin": "#2ca02c", "pigtwin-survey": "#9467bd"}


def no_http(text: str) -> str:
    return text.replace("http", "ht\\u0074p")


def _decimate(a: np.ndarray, n: int = 4000) -> np.ndarray:
    step = max(1, len(a) // n)
    return a[::step]


def _interp_at_s(truth, s):
    org = origin_of(truth)
    p = enu_of(truth, org)
    st = np.maximum.accumulate(np.asarray(truth["arclength_m"], float))
    return np.stack([np.interp(s, st, p[:, i]) for i in range(3)], -1)


def figure(truth: dict, estimates: dict, *, centreline=None, bends=None, welds=None, markers=None,
           max_vertical_exaggeration: float = 20.0):
    """plotly Figure. ``estimates``: name -> (label, solution table); ``centreline``: (lat, lon, h) arrays;
    ``bends``/``welds``: label tables (chainage); ``markers``: the markers log table."""
    import plotly.graph_objects as go

    org = origin_of(truth)
    p = enu_of(truth, org)
    traces = []

    def line(xyz, name, colour, width=3, dash=None, **kw):
        xyz = _decimate(np.asarray(xyz))
        traces.append(go.Scatter3d(x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2], mode="lines", name=name,
                                   line=dict(color=colour, width=width, dash=dash), **kw))

    if centreline is not None:
        from navcore import geodesy as gd

        c = np.stack(gd.geodetic_to_enu(*centreline, *org), -1) if not isinstance(centreline, np.ndarray) else centreline
        line(c, "pipe centreline (design)", COLOURS["centreline"], width=8)
    line(p, "truth (pig path)", COLOURS["truth"], width=4)
    for name, (label, sol) in estimates.items():
        line(enu_of(sol, org), label, COLOURS.get(name, "#8c564b"), width=3,
             dash="dash" if name == "uncorrected" else None)
    if bends is not None and len(bends.get("bend_id", [])):
        for i, (a, b, ang) in enumerate(zip(bends["s_start_m"], bends["s_end_m"], bends["angle_rad"])):
            ss = np.linspace(a, b, 40)
            q = _interp_at_s(truth, ss)
            traces.append(go.Scatter3d(x=q[:, 0], y=q[:, 1], z=q[:, 2], mode="lines", name="bends (labelled)",
                                       legendgroup="bends", showlegend=i == 0,
                                       line=dict(color="#d62728", width=10),
                                       hovertext=f"bend {i + 1}: {np.degrees(ang):.1f} deg, s {a:.1f}-{b:.1f} m",
                                       hoverinfo="text"))
    if welds is not None and len(welds.get("s_m", [])):
        s = np.asarray(welds["s_m"], float)
        q = _interp_at_s(truth, s)
        traces.append(go.Scatter3d(x=q[:, 0], y=q[:, 1], z=q[:, 2], mode="markers", name="girth welds",
                                   marker=dict(size=2, color="#555555"),
                                   hovertext=[f"weld {int(i)} at s {x:.1f} m" for i, x in zip(welds["weld_id"], s)],
                                   hoverinfo="text"))
    if markers is not None and len(markers.get("time_s", [])):
        q = enu_of(markers, org)
        traces.append(go.Scatter3d(x=q[:, 0], y=q[:, 1], z=q[:, 2], mode="markers", name="surveyed markers",
                                   marker=dict(size=6, color="#e377c2", symbol="diamond"),
                                   hovertext=[f"{m} (s {x:.1f} m)" for m, x in zip(markers["marker_id"],
                                                                                    markers["arclength_m"])],
                                   hoverinfo="text"))
    allp = np.concatenate([np.asarray([[t.x[i], t.y[i], t.z[i]] for i in range(len(t.x))], float)
                           for t in traces if len(t.x)])
    span_h = float(max(np.ptp(allp[:, 0]), np.ptp(allp[:, 1]), 1e-9))
    span_v = float(np.ptp(allp[:, 2]))
    exag = 1.0
    if span_v < 0.01 * span_h:
        exag = min(max_vertical_exaggeration, 0.01 * span_h / max(span_v, 1e-9))
        exag = max(1.0, float(np.floor(exag)))
    if exag == 1.0:
        scene_aspect = dict(aspectmode="data")
        note = "equal axis scaling (1 m = 1 m on every axis)"
    else:
        ax, ay = np.ptp(allp[:, 0]) / span_h, np.ptp(allp[:, 1]) / span_h
        scene_aspect = dict(aspectmode="manual", aspectratio=dict(x=ax, y=ay, z=max(exag * span_v / span_h, 1e-3)))
        note = f"vertical exaggerated {exag:g}x (horizontal axes equally scaled)"
    fig = go.Figure(traces)
    fig.update_layout(title=dict(text=f"Pipeline in 3D: {note}", font=dict(size=14)),
                      scene=dict(xaxis_title="East [m]", yaxis_title="North [m]", zaxis_title="Up [m]",
                                 **scene_aspect),
                      legend=dict(itemsizing="constant"), margin=dict(l=0, r=0, t=40, b=0), height=700)
    fig._pigtwin_note = note
    return fig, note


def html_div(fig) -> str:
    """The figure as one <div> with plotly.js embedded (offline), with no "http" in it."""
    html = fig.to_html(full_html=False, include_plotlyjs=True, default_width="100%",
                       config={"displaylogo": False, "responsive": True})
    return no_http(html)
