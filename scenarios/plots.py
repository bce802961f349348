"""PNG plots of a run folder (matplotlib, Agg backend). Each function writes one file and returns its path.

Inputs are the tables of a run: truth, solutions by kind (``filter``, ``smoother``, ``unaided``, ``uncorrected``),
IMU log, labels. Horizontal positions are shown in metres East/North of the launch point.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from navcore.schema import atomic_path
from scenarios.score import enu_of, origin_of

COLORS = {"truth": "k", "unaided": "tab:red", "uncorrected": "tab:orange", "filter": "tab:blue",
          "smoother": "tab:green"}
LABELS = {"truth": "truth", "unaided": "unaided (free inertial)", "uncorrected": "uncorrected (odometer + gyro DR)",
          "filter": "corrected (filter)", "smoother": "corrected (smoother)"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    _plt().close(fig)
    return path




COLORS.update({"scenario": "tab:blue", "pigtwin": "tab:green", "pigtwin-survey": "tab:purple"})


def _colour(kind):
    return COLORS.get(kind, "tab:brown")


def plot_track(path, truth, sols: dict, *, title="Horizontal track"):
    """``sols``: kind -> (label, solution table). Legend and off-scale notes below the axes (never on the data)."""
    plt = _plt()
    org = origin_of(truth)
    fig, ax = plt.subplots(figsize=(10, 9))
    p = enu_of(truth, org)
    ax.plot(p[:, 0], p[:, 1], color="0.45", lw=4, alpha=0.6, label="truth")
    lo, hi = p[:, :2].min(axis=0), p[:, :2].max(axis=0)
    span = max(hi - lo) if np.all(np.isfinite(hi - lo)) else 1.0
    off = []
    for kind, (label, sol) in sols.items():
        q = enu_of(sol, org)
        ax.plot(q[:, 0], q[:, 1], color=_colour(kind), lw=1.3, ls="--" if kind in ("unaided", "uncorrected") else "-",
                label=label)
        far = np.max(np.linalg.norm(q[:, :2] - p[0, :2], axis=1))
        if far > 3 * span + 50:
            off.append(f"{label} leaves the frame ({far / 1000:.1f} km from launch)")
    ax.plot([p[0, 0]], [p[0, 1]], "k^", ms=8, label="launch")
    pad = 0.15 * span + 5
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_xlabel("East of launch [m]")
    ax.set_ylabel("North of launch [m]")
    ax.set_aspect("equal", adjustable="box")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=9, frameon=False)
    if off:
        fig.text(0.5, 0.005, "; ".join(off), ha="center", fontsize=8, color="0.3")
    ax.set_title(title)
    return _save(fig, path)


def _shade_bends(ax, bends, s0_m=0.0):
    if bends is None:
        return
    for i, (a, b) in enumerate(zip(bends["s_start_m"], bends["s_end_m"])):
        ax.axvspan(a - s0_m, b - s0_m, color="0.5", alpha=0.15, lw=0, label="labelled bend" if i == 0 else None)


def plot_error_vs_distance(path, evd: dict, *, bends=None, s0_m: float = 0.0, title="Position error along the run"):
    """``evd``: kind -> (label, output of scenarios.score.error_vs_distance). Three panels: horizontal error with
    the 3-sigma band, along-track and cross-track error (signed, along the truth's direction of travel);
    labelled bends shaded (chainage - ``s0_m`` = distance from launch)."""
    plt = _plt()
    fig, axs = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    tops = []
    for kind, (label, d) in evd.items():
        c = _colour(kind)
        ls = "--" if kind in ("unaided", "uncorrected") else "-"
        axs[0].plot(d["distance_m"], d["horizontal_m"], color=c, lw=1.0, ls=ls, label=label)
        if "sigma_h_m" in d and np.any(d["sigma_h_m"] > 0):
            axs[0].fill_between(d["distance_m"], 0, 3 * d["sigma_h_m"], color=c, alpha=0.12)
        if kind != "unaided":
            tops.append(np.max(d["horizontal_m"]))
        e = d["est_enu"][:, :2] - d["true_enu"][:, :2]
        tt = np.gradient(d["true_enu"][:, :2], axis=0)
        n = np.linalg.norm(tt, axis=1, keepdims=True)
        tt = np.where(n > 1e-9, tt / np.maximum(n, 1e-12), np.nan)
        tt = _ffill(tt)
        along = np.sum(e * tt, axis=1)
        cross = tt[:, 0] * e[:, 1] - tt[:, 1] * e[:, 0]      # positive: estimate to the left of the truth
        axs[1].plot(d["distance_m"], along, color=c, lw=1.0, ls=ls)
        axs[2].plot(d["distance_m"], cross, color=c, lw=1.0, ls=ls)
    if "unaided" in evd and tops:
        axs[0].set_ylim(0, 1.3 * max(tops))
        axs[0].text(0.01, 0.97, f"unaided reaches {np.max(evd['unaided'][1]['horizontal_m']):.1f} m (off scale)",
                    transform=axs[0].transAxes, va="top", fontsize=8, color=COLORS["unaided"])
    for ax in axs:
        _shade_bends(ax, bends, s0_m)
        ax.grid(alpha=0.3)
    axs[0].set_ylabel("horizontal error [m]\n(shaded: 3-sigma)")
    axs[1].set_ylabel("along-track error [m]\n(+ ahead of the pig)")
    axs[2].set_ylabel("cross-track error [m]\n(+ left of the pig)")
    axs[1].axhline(0, color="k", lw=0.5)
    axs[2].axhline(0, color="k", lw=0.5)
    axs[2].set_xlabel("true distance from launch [m]")
    h, lab = axs[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=3, fontsize=9, frameon=False, bbox_to_anchor=(0.5, -0.02))
    axs[0].set_title(title)
    fig.subplots_adjust(bottom=0.1)
    return _save(fig, path)


def _ffill(a):
    a = np.array(a, float)
    for j in range(a.shape[1]):
        col = a[:, j]
        ok = np.isfinite(col)
        if ok.any():
            idx = np.where(ok, np.arange(len(col)), 0)
            np.maximum.accumulate(idx, out=idx)
            col[:] = col[idx]
            first = np.argmax(ok)
            col[:first] = col[first]
    return np.nan_to_num(a)


def plot_height(path, truth, sols: dict):
    """Heights against the truth's distance from launch at each solution time (every curve ends where the truth
    ends: an estimate's own path length would run longer by its noise)."""
    from scenarios.score import align

    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 3.8))
    org = origin_of(truth)
    pt = enu_of(truth, org)
    dist = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pt, axis=0), axis=1))]
    ax.plot(dist, truth["height_m"], color="0.45", lw=3, alpha=0.6, label="truth")
    tt = np.asarray(truth["time_s"], float)
    for kind, (label, sol) in sols.items():
        m, tr = align(truth, sol)
        d = np.interp(tr["time_s"], tt, dist)
        ax.plot(d, np.asarray(sol["height_m"])[m], color=_colour(kind), lw=1,
                ls="--" if kind in ("unaided", "uncorrected") else "-", label=label)
    ax.set_xlim(0, dist[-1])
    ax.set_xlabel("true distance from launch [m]")
    ax.set_ylabel("ellipsoidal height [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3, frameon=False)
    ax.set_title("Height profile")
    return _save(fig, path)


def plot_image(path, img, title: str):
    plt = _plt()
    h, w = img.shape[:2]
    fig, ax = plt.subplots(figsize=(w / 110, h / 110 + 0.4))
    ax.imshow(img)
    ax.set_axis_off()
    ax.set_title(title, fontsize=9)
    return _save(fig, path)


def plot_imu(path, imu: dict, *, title="IMU data (seed Fig. 4)"):
    plt = _plt()
    t = imu["time_s"]
    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for a, c in zip("xyz", ("tab:red", "tab:green", "tab:blue")):
        axs[0].plot(t, np.rad2deg(imu[f"gyro_{a}_radps"]), color=c, lw=0.5, label=f"gyro {a}")
        axs[1].plot(t, imu[f"accel_{a}_mps2"], color=c, lw=0.5, label=f"accel {a}")
    axs[0].set_ylabel("angular rate [deg/s]")
    axs[1].set_ylabel("specific force [m/s^2]")
    axs[1].set_xlabel("time [s]")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=3, loc="upper right")
    axs[0].set_title(title)
    return _save(fig, path)


ERROR_STATE_AXES = {"attitude_deg": (("roll", "pitch", "heading"), "attitude error [deg]"),
                    "velocity_mps": (("E", "N", "U"), "velocity error [m/s]"),
                    "position_m": (("E", "N", "U"), "position error [m]"),
                    "gyro_bias_degps": (("x", "y", "z"), "gyro bias [deg/s]"),
                    "accel_bias_mg": (("x", "y", "z"), "accel. bias [mg]")}


def plot_error_states(path, states: dict, *, title="Estimated error states (seed Fig. 5)"):
    """``states``: dict with time_s and arrays attitude_deg (N,3: roll, pitch, heading), velocity_mps (N,3),
    position_m (N,3), optionally gyro_bias_degps (N,3), accel_bias_mg (N,3), their 1-sigma ``*_sigma`` and the
    true biases ``*_true`` (dashed)."""
    plt = _plt()
    groups = [k for k in ERROR_STATE_AXES if k in states]
    fig, axs = plt.subplots(len(groups), 1, figsize=(10, 2.4 * len(groups)), sharex=True)
    axs = np.atleast_1d(axs)
    t = states["time_s"]
    for ax, g in zip(axs, groups):
        names, ylabel = ERROR_STATE_AXES[g]
        y = np.asarray(states[g])
        for i, c in enumerate(("tab:red", "tab:green", "tab:blue")):
            ax.plot(t, y[:, i], color=c, lw=0.8, label=names[i] + (" estimated" if f"{g}_true" in states else ""))
            if f"{g}_sigma" in states:
                s = np.asarray(states[f"{g}_sigma"])[:, i]
                ax.fill_between(t, -s, s, color=c, alpha=0.1)
            if f"{g}_true" in states:
                ax.plot(t, np.asarray(states[f"{g}_true"])[:, i], color=c, lw=1.0, ls="--", label=f"{names[i]} true")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=6 if f"{g}_true" in states else 3, loc="upper left", bbox_to_anchor=(1.0, 1.0),
                  frameon=False)
    axs[-1].set_xlabel("time [s]")
    axs[0].set_title(title + " (shaded: filter 1-sigma)")
    return _save(fig, path)


def plot_bends(path, true_bends: dict, found: dict | None, curvature: dict | None = None):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 4.2))
    if curvature is not None:
        cs, ck = np.asarray(curvature["s_m"]), np.asarray(curvature["curvature_1pm"])
        ds = np.median(np.diff(cs)) if cs.size > 1 else 1.0
        w = max(1, int(round(1.0 / ds)) | 1)   # 1 m centred moving average for display
        ck = np.convolve(ck, np.ones(w) / w, mode="same") if ck.size > w else ck
        ax.plot(cs, ck, color="tab:blue", lw=0.8, label="estimated curvature (1 m average)")
        # labelled curvature 1/R inside each bend
        xs, ys = [cs[0]], [0.0]
        for a, b, r in sorted(zip(true_bends["s_start_m"], true_bends["s_end_m"], true_bends["radius_m"])):
            xs += [a, a, b, b]
            ys += [0.0, 1.0 / r, 1.0 / r, 0.0]
        xs.append(max(cs[-1], xs[-1]))
        ys.append(0.0)
        ax.plot(xs, ys, color="k", lw=1.0, label="labelled curvature 1/R")
    for i, (a, b, ang, r) in enumerate(zip(true_bends["s_start_m"], true_bends["s_end_m"], true_bends["angle_rad"],
                                            true_bends["radius_m"])):
        ax.axvspan(a, b, color="k", alpha=0.08, label="labelled bend" if i == 0 else None)
        ax.text(0.5 * (a + b), 1.02, f"{np.rad2deg(ang):.0f}", transform=ax.get_xaxis_transform(), ha="center",
                fontsize=7)
    if found is not None and len(found.get("s_start_m", [])):
        for i, (a, b, ang) in enumerate(zip(found["s_start_m"], found["s_end_m"], found["angle_rad"])):
            ax.axvspan(a, b, ymin=0, ymax=0.06, color="tab:orange", alpha=0.9, label="detected bend" if i == 0 else None)
            ax.text(0.5 * (a + b), 0.075, f"{np.rad2deg(abs(ang)):.0f}", transform=ax.get_xaxis_transform(),
                    ha="center", fontsize=7, color="tab:orange")
    ax.set_xlabel("chainage [m]")
    ax.set_ylabel("curvature [1/m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=4, frameon=False)
    ax.set_title("Bends: detected (orange, estimated angle) vs labelled (grey, angle on top) in degrees", pad=14)
    return _save(fig, path)


def plot_tuning_heldout(path, report: dict):
    """Issue 18's study plot: held-out horizontal RMS error (log scale) and err/sigma per run, one column
    per IMU grade, one row pair per estimator configuration; hand-made vs tuned vs adaptive."""
    plt = _plt()
    ests = list(report["estimators"])
    grades = list(report["estimators"][ests[0]]["grades"])
    ad = report.get("adaptive") or {}
    fig, axes = plt.subplots(2 * len(ests), len(grades), figsize=(6.5 * len(grades), 3.2 * 2 * len(ests)),
                             squeeze=False)
    for ei, en in enumerate(ests):
        for gi, gn in enumerate(grades):
            ho = report["estimators"][en]["grades"][gn]["holdout"]
            labels = [f"{r['run'][0].split('[')[0].replace('-family', '').replace('-v1', '').replace('-v3', '')} "
                      f"#{r['run'][1]}{'*' if v is False else ''}" for r, v in zip(ho["handmade"], ho["valid"])]
            x = np.arange(len(labels))
            series = [("hand-made", ho["handmade"], "o", "#7f7f7f"), ("tuned", ho["tuned"], "s", "#1f77b4")]
            if "grades" in ad and ad.get("estimator") == en:
                series.append(("adaptive (PPO)", ad["grades"][gn]["adaptive"], "^", "#d62728"))
            ax, axc = axes[2 * ei, gi], axes[2 * ei + 1, gi]
            for k, (name, rows, mk, col) in enumerate(series):
                dx = (k - (len(series) - 1) / 2) * 0.18
                ax.semilogy(x + dx, [r["horizontal_rms_m"] for r in rows], mk, color=col, label=name, ms=6)
                axc.semilogy(x + dx, [r["consistency"] for r in rows], mk, color=col, ms=6)
            lo, hi = report["criterion"]["consistency_band"]
            axc.axhspan(lo, hi, color="#2ca02c", alpha=0.12, label=f"criterion band [{lo}, {hi}]")
            axc.axhline(1.0, color="k", lw=0.6)
            ax.set_title(f"{gn}, estimator '{en}': held-out horizontal RMS")
            ax.set_ylabel("horizontal RMS [m]")
            axc.set_ylabel("err / sigma RMS")
            for a_ in (ax, axc):
                a_.set_xticks(x)
                a_.set_xticklabels(labels, rotation=35, ha="right", fontsize=7)
                a_.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
            axc.legend(fontsize=7, loc="best")
    fig.text(0.01, 0.003, "* run invalid for its IMU (a logged sample held at the range limit; scenarios.tune."
             "SATURATION_RULE)", fontsize=7)
    fig.tight_layout(rect=(0, 0.015, 1, 1))
    return _save(fig, Path(path))
