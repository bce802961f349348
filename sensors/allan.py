"""Overlapping Allan deviation, a three-term noise fit and a plot.

``allan_deviation(x, fs)`` works on any log channel sampled at ``fs`` (rates: rad/s, m/s^2, ...).
It integrates once (cumulative sum, O(N)) and evaluates the overlapping estimator

    avar(tau = m / fs) = sum_k (Theta_{k+2m} - 2 Theta_{k+m} + Theta_k)^2 / (2 tau^2 (N - 2m))

at log-spaced cluster sizes m (O(N) each).

``fit_noise(taus, adev, n_clusters)`` fits avar = N^2 / tau + (0.664 B)^2 + K^2 tau / 3 (IEEE Std
952 white noise N, flicker bias instability B, random walk K; optionally with the exact shape of
the bias term) by maximum likelihood: iteratively reweighted non-negative least squares with the
equivalent degrees of freedom of the overlapping estimator (``edf_overlapping``, Howe-Allan-Barnes
/ NIST SP 1065) for the noise mix at each tau, residuals relative to the model. It returns
N [unit*sqrt(s)], B [unit], K [unit/sqrt(s)].

``noise_crb(N, B, K, T, fs)`` is the Cramer-Rao bound of the relative 1-sigma error of N, B, K
that ANY estimator can reach from a record of T seconds (Whittle likelihood of the rate PSD
S(f) = N^2 + B^2 / (2 pi f) + K^2 / (2 pi f)^2 at f = k / T): it tells a statistics limit
(record too short) from a method error. On the presets the Allan fit reaches 1.0-1.4x the bound
for B and K (tests/test_sensors_allan.py has the numbers).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import nnls

from .models import BIAS_FLOOR


def allan_deviation(x, fs: float, taus=None, points_per_decade: int = 10, max_fraction: float = 0.25):
    """(taus [s], adev [unit of x], n_clusters) of the overlapping Allan deviation of ``x``."""
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    if n < 8:
        raise ValueError("allan_deviation needs at least 8 samples")
    theta = np.empty(n + 1)
    theta[0] = 0.0
    np.cumsum(x - x.mean(), out=theta[1:])
    theta /= fs
    if taus is None:
        m_max = max(1, int(n * max_fraction))
        ms = np.unique(np.round(np.logspace(0, np.log10(m_max), int(np.log10(m_max) * points_per_decade) + 1))
                       .astype(np.int64))
    else:
        ms = np.unique(np.maximum(1, np.round(np.asarray(taus) * fs).astype(np.int64)))
        ms = ms[2 * ms < n]
    adev = np.empty(len(ms))
    for i, m in enumerate(ms):
        d = theta[2 * m:] - 2.0 * theta[m:-m] + theta[:-2 * m]
        tau = m / fs
        adev[i] = np.sqrt(np.dot(d, d) / (2.0 * tau * tau * len(d)))
    return ms / fs, adev, (n / ms).astype(float)


def edf_overlapping(n_clusters):
    """Equivalent degrees of freedom of the overlapping Allan variance, per noise type.

    ``n_clusters`` = N / m (samples per averaging time) of ONE record. Columns: white rate noise
    (white FM), flicker (bias instability, flicker FM), rate random walk (RW FM); the large-N forms
    of the Howe-Allan-Barnes formulas (NIST SP 1065, Table 5 / IEEE Std 1139):
    white 3(N/m)/2 - 2, flicker 5 (N/m)^2 / (4 (N/m + 3)), random walk N/m - 3 + 4 m/N.
    The confidence interval of avar is then avar * edf / chi2(edf).
    """
    nc = np.maximum(np.asarray(n_clusters, dtype=float), 2.0)
    white = np.maximum(1.5 * nc - 2.0, 1.0)
    flicker = 5.0 * nc**2 / (4.0 * (nc + 3.0))
    rw = np.maximum(nc - 3.0 + 4.0 / nc, 1.0)
    return np.stack([white, flicker, rw], axis=-1)


def fit_noise(taus, adev, n_clusters=None, tau_min: float | None = None, tau_max: float | None = None, *,
              n_records: int = 1, bias_avar=None, max_iter: int = 50) -> dict:
    """Fit white noise N, bias instability B and random walk K to an Allan deviation curve.

    Returns {"N": .., "B": .., "K": .., "rms_rel": ..} (units: x*sqrt(s), x, x/sqrt(s)).

    The model is avar = N^2 / tau + (0.664 B)^2 s(tau) + K^2 tau / 3 with s = 1 (IEEE Std 952 flat
    flicker floor) unless ``bias_avar`` gives the shape of the bias-instability term (array over
    ``taus`` or callable of tau, normalised so its floor is 1 - e.g. the Gauss-Markov-sum flicker
    the simulator synthesises; it carries no magnitude, only the shape).

    With ``n_clusters`` (from ``allan_deviation``; summed over records if ``adev`` is the mean of
    ``n_records`` independent records) the fit is the maximum-likelihood fit of independent
    chi-square distributed estimates: iteratively reweighted non-negative least squares of
    (avar - model) / model weighted by the equivalent degrees of freedom of the overlapping
    estimator (``edf_overlapping``) for the noise mix the current model predicts at each tau.
    Dividing by the model, not by the measured value, avoids the downward bias of weighting
    by the data. Without ``n_clusters``: unweighted relative least squares (exact curves).
    """
    taus = np.asarray(taus, dtype=float)
    avar = np.asarray(adev, dtype=float) ** 2
    if bias_avar is None:
        shape = np.ones_like(taus)
    elif callable(bias_avar):
        shape = np.asarray(bias_avar(taus), dtype=float)
    else:
        shape = np.asarray(bias_avar, dtype=float)
    m = np.ones(len(taus), dtype=bool)
    if tau_min is not None:
        m &= taus >= tau_min
    if tau_max is not None:
        m &= taus <= tau_max
    taus, avar, shape = taus[m], avar[m], shape[m]
    basis = np.stack([1.0 / taus, shape, taus / 3.0], axis=-1)
    edf = None
    if n_clusters is not None:
        nc = np.asarray(n_clusters, float)[m] / n_records
        edf = n_records * edf_overlapping(nc)
    model = avar.copy()
    coef = None
    for _ in range(max_iter if edf is not None else 1):
        if edf is None:
            e = np.ones(len(taus))
        elif coef is None:
            e = edf.min(axis=-1)
        else:
            # relative std of a sum of independent noise estimates <= sum of fraction / sqrt(edf)
            frac = basis * coef / model[:, None]
            e = 1.0 / np.sum(frac / np.sqrt(edf), axis=-1) ** 2
        w = np.sqrt(e) / model
        a = basis * w[:, None]
        scale = np.sqrt(np.sum(a * a, axis=0))
        scale[scale == 0] = 1.0
        c, _ = nnls(a / scale, avar * w)
        c = c / scale
        done = coef is not None and np.allclose(c, coef, rtol=1e-7, atol=0.0)
        coef, model = c, np.maximum(basis @ c, np.finfo(float).tiny)
        if done:
            break
    return {"N": float(np.sqrt(coef[0])), "B": float(np.sqrt(coef[1]) / BIAS_FLOOR), "K": float(np.sqrt(coef[2])),
            "rms_rel": float(np.sqrt(np.mean((model / avar - 1.0) ** 2)))}


def noise_crb(N: float, B: float, K: float, T: float, fs: float, n_records: int = 1):
    """Relative 1-sigma Cramer-Rao bounds (N, B, K) from ``n_records`` independent records of T s at fs Hz.

    Whittle approximation: the periodogram of the rate at f_k = k / T (k = 1 .. T fs / 2) is
    S(f_k) * chi2_2 / 2, so the Fisher information of (ln N^2, ln B^2, ln K^2) is
    n_records * sum_k d_i d_j with d_i = S_i / S the share of each term. Terms that are zero get
    an infinite bound. The bound for ln x^2 is halved for x.
    """
    f = np.arange(1, int(T * fs / 2) + 1) / float(T)
    comps = np.stack([np.full_like(f, N**2), B**2 / (2 * np.pi * f), (K / (2 * np.pi * f)) ** 2])
    live = np.array([N > 0, B > 0, K > 0])
    out = np.full(3, np.inf)
    d = comps[live] / comps.sum(axis=0)
    cov = np.linalg.inv(n_records * d @ d.T)
    out[live] = 0.5 * np.sqrt(np.diag(cov))
    return out


def fit_curve(taus, fit: dict):
    """The fitted Allan deviation at ``taus``."""
    taus = np.asarray(taus, dtype=float)
    return np.sqrt(fit["N"] ** 2 / taus + (BIAS_FLOOR * fit["B"]) ** 2 + fit["K"] ** 2 * taus / 3.0)


def plot_allan(path, curves: dict, fits: dict | None = None, unit: str = "", title: str = "") -> Path:
    """Write a log-log Allan plot PNG. ``curves``: label -> (taus, adev); ``fits``: label -> fit dict."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from navcore.schema import atomic_path

    fig, ax = plt.subplots(figsize=(7, 5), dpi=110)
    for i, (label, (taus, adev)) in enumerate(curves.items()):
        line, = ax.loglog(taus, adev, "o-", ms=3, lw=1, label=label)
        if fits and label in fits:
            f = fits[label]
            tt = np.logspace(np.log10(taus[0]), np.log10(taus[-1]), 200)
            ax.loglog(tt, fit_curve(tt, f), "--", color=line.get_color(), lw=1,
                      label=f"fit: N={f['N']:.3g}, B={f['B']:.3g}, K={f['K']:.3g}")
    ax.set_xlabel("averaging time tau [s]")
    ax.set_ylabel(f"Allan deviation [{unit}]" if unit else "Allan deviation")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path


# the fit starts at this many periods of the sensor's bandwidth: shorter taus see the anti-alias filter, not
# the noise (yang2012-mems static log, 40 Hz: from tau = 0.005 s N came out at 0.03-0.05x and B at 9-21x the
# preset's values; from 0.5 s = 20 / 40 Hz within 6 %)
BANDWIDTH_TAUS = 20.0


def sensor_bandwidth_hz(log_path, column: str) -> float | None:
    """The bandwidth of the sensor behind ``column`` from the log's meta.json (next to the Parquet file):
    ``sensor_model.imu.gyro/accel.bandwidth_hz`` (the twin's logs) or ``imu_datasheet``; None if not given."""
    import json

    p = Path(log_path).parent / "meta.json"
    try:
        meta = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    part = "gyro" if column.startswith(("gyro", "dtheta")) else "accel" if column.startswith(("accel", "dv")) else None
    if part is None or not isinstance(meta, dict):
        return None
    for imu in ((meta.get("sensor_model") or {}).get("imu"), meta.get("imu_datasheet")):
        if isinstance(imu, dict) and isinstance(imu.get(part), dict):
            bw = imu[part].get("bandwidth_hz")
            if isinstance(bw, (int, float)) and np.isfinite(bw) and bw > 0:
                return float(bw)
    return None


def main(argv=None) -> int:
    """``python -m sensors.allan LOG.parquet --columns gyro_x_radps,... --out allan.png [--tau-min S] [--tau-max S]``"""
    import argparse
    import json
    import sys

    from navcore.errors import InputError
    from navcore.schema import read_table

    ap = argparse.ArgumentParser(prog="python -m sensors.allan",
                                 description="Overlapping Allan deviation, N/B/K fit and plot of log channels")
    ap.add_argument("log", type=Path, help="a Parquet log (e.g. DIR/logs/imu.parquet)")
    ap.add_argument("--columns", default="gyro_x_radps,gyro_y_radps,gyro_z_radps",
                    help="comma-separated column names")
    ap.add_argument("--out", type=Path, default=Path("allan.png"), help="PNG to write")
    ap.add_argument("--t-max", type=float, default=None, help="use samples with time_s <= T only (static part)")
    ap.add_argument("--tau-min", type=float, default=None,
                    help=f"shortest tau of the fit [s] (default: {BANDWIDTH_TAUS:g} / the sensor bandwidth when the "
                         "log's meta.json gives it, else every tau)")
    ap.add_argument("--tau-max", type=float, default=None, help="longest tau of the fit [s] (default: every tau)")
    args = ap.parse_args(argv)
    try:
        for name in ("tau_min", "tau_max"):
            v = getattr(args, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise InputError(f"must be a positive number, got {v}", field=f"--{name.replace('_', '-')}")
        if args.tau_min is not None and args.tau_max is not None and args.tau_max <= args.tau_min:
            raise InputError("must be larger than --tau-min", field="--tau-max")
        tab = read_table(args.log)
        t = np.asarray(tab["time_s"], float)
        keep = np.ones(len(t), bool) if args.t_max is None else t <= args.t_max
        fs = 1.0 / float(np.median(np.diff(t[keep])))
        curves, fits = {}, {}
        for c in [x.strip() for x in args.columns.split(",") if x.strip()]:
            if c not in tab:
                raise InputError(f"no such column (have: {', '.join(sorted(tab))})", path=args.log, field=c)
            taus, adev, nc = allan_deviation(np.asarray(tab[c], float)[keep], fs)
            curves[c] = (taus, adev)
            tmin = args.tau_min
            if tmin is None:
                bw = sensor_bandwidth_hz(args.log, c)
                tmin = BANDWIDTH_TAUS / bw if bw else None
            sel = (taus >= (tmin or 0.0)) & (taus <= (args.tau_max or np.inf))
            if sel.sum() < 3:
                raise InputError(f"fewer than 3 taus in [{tmin}, {args.tau_max}] s (the log spans taus "
                                 f"{taus[0]:.3g}..{taus[-1]:.3g} s)", field="--tau-min")
            fits[c] = fit_noise(taus, adev, nc, tau_min=tmin, tau_max=args.tau_max)
            fits[c]["tau_range_s"] = [tmin, args.tau_max]
        plot_allan(args.out, curves, fits, title=str(args.log))
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(json.dumps({"fs_hz": fs, "fits": fits, "plot": str(args.out)}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
