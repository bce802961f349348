"""Issue 15 evidence: weld shocks and cup-wall vibration as the IMU logs them.

Short twin runs (1 s static, then a constant speed) on 40 m test lines with girth welds every 1.5 m
(bead 1, 2, 3 mm, 20 mm wide), each with the model on and off (same seed: the physics run is the same,
the difference is what the model added). Prints and writes benchmarks/results/weldshock.json:

* peak shock at the IMU vs speed (0.5, 1, 2, 3 m/s) and bead height: the labels' added peak (truth,
  band-limited to 0.4 x 200 Hz), the model's full-bandwidth peak, and the logged peak of the seed's
  analog IMU (yang2012-mems, 40 Hz, +-1.7 g) and of stim300-like (integrating, no filter), log on - log off;
* RMS vibration vs speed (vibration only, body-frame specific force added to the truth and logged);
* fraction of saturated IMU samples per preset at 1 and 3 m/s (2 mm beads; on the 1.5 m test spacing and
  scaled to 12 m joints), with the high band (truth_hf at --hf-rate, default 2000 Hz: the model above the
  truth's band, sampled by each sensor through its bandwidth and range) and without it (truth band only),
  and the fraction of log intervals in which an instantaneous high-band sample exceeded the range;
* twin wall time with the model on / off (same runs);
* figures: benchmarks/results/weldshock_spectrum.png (logged accelerometer PSD: model off, truth band only,
  with the high band; the alias of the 80-800 Hz content below 100 Hz shows where the high band lifts the
  curve) and benchmarks/results/weldshock_zoom.png (one weld crossing: model at the simulation rate, truth,
  200 Hz logs with and without the high band).

    python benchmarks/bench_weldshock.py [--quick]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sensors.imu_errors import synthesize_imu  # noqa: E402
from sensors.logs import imu_model_from_cfg  # noqa: E402
from sensors.presets import PRESETS  # noqa: E402
from twin.config import DriveConfig, TwinConfig  # noqa: E402
from twin.pig import load_pig  # noqa: E402
from twin.pipeline import build_pipeline  # noqa: E402
from twin.run import open_pipeline, simulate  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
SPACING = 1.5
SEED = 11


def line(tmp: Path, bead_mm: float) -> Path:
    d = tmp / f"line-{bead_mm:g}mm"
    if not (d / "built" / "pipeline.json").exists():
        d.mkdir(parents=True, exist_ok=True)
        spec = {"name": f"weld-test-{bead_mm:g}mm", "inner_diameter_m": 0.3,
                "launch": {"lat_deg": 41.7, "lon_deg": 123.2, "h_m": 10.0, "heading_deg": 90.0},
                "segments": [{"type": "straight", "length_m": 40.0}],
                "welds": {"spacing_m": SPACING, "bead_height_m": bead_mm * 1e-3, "offset_m": 3.0}}
        (d / "spec.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
        build_pipeline(d / "spec.yaml", d / "built")
    return d / "built"


HF_RATE = 2000.0


def run(pipe_dir, v, weld, vib, n_welds=5):
    t_max = 1.0 + v / 2.0 + (3.0 + SPACING * (n_welds + 0.5)) / v
    pipe = open_pipeline(pipe_dir)
    t0 = time.perf_counter()
    hf = HF_RATE if (weld or vib) else 0.0
    res, truth, _e, _s, diag = simulate(pipe, load_pig("default"),
                                        TwinConfig(max_time_s=t_max, weld_response=weld, vibration=vib,
                                                   imu_hf_rate_hz=hf),
                                        DriveConfig(profile=((0.0, v),), static_s=1.0, launch_accel_mps2=2.0), SEED)
    return truth, diag, time.perf_counter() - t0


def body_f(truth):
    """Body-frame specific force of the truth (flat-world approximation, enough for differences)."""
    from navcore.rotations import dcm_from_quat
    q = np.c_[truth["q_x"], truth["q_y"], truth["q_z"], truth["q_w"]]
    a = np.c_[truth["acc_e_mps2"], truth["acc_n_mps2"], truth["acc_u_mps2"]] + np.array([0, 0, 9.80665])
    return np.einsum("nji,nj->ni", dcm_from_quat(q), a)


def logged(truth, preset, hf=None, info=False):
    """The preset's 200 Hz log of ``truth`` (and of the high band ``hf``: diag['truth_hf'], None = truth band only)."""
    model = imu_model_from_cfg(preset, 200.0)
    imu, real = synthesize_imu(truth, model, SEED, hf=hf, return_info=True)
    out = (np.c_[[imu[f"accel_{a}_mps2"] for a in "xyz"]].T, np.c_[[imu[f"gyro_{a}_radps"] for a in "xyz"]].T, model)
    return out + (real.get("high_band", {}),) if info else out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 mm beads only, 1 and 3 m/s")
    ap.add_argument("--tmp", default="/tmp/pigtwin-bench-weldshock")
    args = ap.parse_args(argv)
    tmp = Path(args.tmp)
    speeds = (1.0, 3.0) if args.quick else (0.5, 1.0, 2.0, 3.0)
    beads = (2.0,) if args.quick else (1.0, 2.0, 3.0)
    shock_rows, vib_rows, sat_rows = [], [], []
    wall_on = wall_off = 0.0
    keep = {}
    for h in beads:
        pd = line(tmp, h)
        for v in speeds:
            tr_on, dg, w1 = run(pd, v, 1, 1)
            tr_off, _dg0, w0 = run(pd, v, 0, 0)
            wall_on += w1
            wall_off += w0
            wc = dg["weld_crossings"]
            ok = wc["speed_mps"] > 0.9 * v
            row = {"speed_mps": v, "bead_mm": h, "n_crossings": int(ok.sum()),
                   "label_peak_median_mps2": float(np.median(wc["peak_f_mps2"][ok])),
                   "label_peak_max_mps2": float(wc["peak_f_mps2"][ok].max()),
                   "model_full_band_peak_median_mps2": float(np.median(wc["peak_f_raw_mps2"][ok]))}
            hf = dg["truth_hf"]
            for preset in ("yang2012-mems", "stim300-like"):
                a0, _g0, _m = logged(tr_off, preset)
                t = tr_on["time_s"]
                for tag, band in (("", hf), ("_truth_band_only", None)):
                    a1, _g1, _m = logged(tr_on, preset, band)
                    peaks = []
                    for tc in wc["time_s"][ok]:
                        m = (t >= tc - 0.01) & (t <= tc + 0.25)
                        peaks.append(np.linalg.norm(a1[m] - a0[m], axis=1).max())
                    row[f"logged_peak_median_{preset}{tag}_mps2"] = float(np.median(peaks))
            shock_rows.append(row)
            if h == 2.0:
                keep[v] = (tr_on, tr_off, dg)
                cruise = tr_on["time_s"] > 1.0 + v / 2.0 + 0.5
                for preset, model in PRESETS.items():
                    a1, g1, mdl, hb = logged(tr_on, preset, hf, info=True)
                    a2, _g2, _m = logged(tr_on, preset, None)
                    ra, rg = mdl.accel.si()["range"], mdl.gyro.si()["range"]
                    sa = np.any(np.abs(a1[cruise]) >= 0.999 * ra, axis=1)
                    sg = np.any(np.abs(g1[cruise]) >= 0.999 * rg, axis=1)
                    s2 = np.any(np.abs(a2[cruise]) >= 0.999 * ra, axis=1)
                    sat_rows.append({"preset": preset, "speed_mps": v, "accel_range_g": ra / 9.80665,
                                     "accel_saturated_frac": float(sa.mean()), "gyro_saturated_frac": float(sg.mean()),
                                     "accel_saturated_frac_12m_joints": float(sa.mean() * SPACING / 12.0),
                                     "accel_saturated_frac_truth_band_only": float(s2.mean()),
                                     "accel_saturated_within_frac": hb["accel_rows_saturated_within"] / max(hb["rows"], 1),
                                     "accel_sampling": hb["accel_sampling"]})
    # vibration only, by speed (2 mm line; welds off)
    pd = line(tmp, 2.0)
    for v in speeds:
        tr_v, _d, _w = run(pd, v, 0, 1)
        tr_0 = keep[v][1]
        cruise = tr_v["time_s"] > 1.0 + v / 2.0 + 0.5
        df = (body_f(tr_v) - body_f(tr_0))[cruise]
        hfv = _d["truth_hf"]
        a1, _g, _m = logged(tr_v, "yang2012-mems", hfv)
        a0, _g, _m = logged(tr_0, "yang2012-mems")
        dl = (a1 - a0)[cruise]
        hv = np.c_[[hfv[f"f_hf_{a}_mps2"] for a in "xyz"]].T
        hv = hv[hfv["time_s"] > 1.0 + v / 2.0 + 0.5]
        vib_rows.append({"speed_mps": v, "truth_rms_y_mps2": float(np.sqrt(np.mean(df[:, 1] ** 2))),
                         "truth_rms_z_mps2": float(np.sqrt(np.mean(df[:, 2] ** 2))),
                         "high_band_rms_z_mps2": float(np.sqrt(np.mean(hv[:, 2] ** 2))),
                         "total_rms_z_mps2": float(np.sqrt(np.mean(df[:, 2] ** 2) + np.mean(hv[:, 2] ** 2))),
                         "logged_yang2012_rms_z_mps2": float(np.sqrt(np.mean(dl[:, 2] ** 2)))})
    # ---- print
    print("peak shock at the IMU [m/s^2] (median over crossings; label = added to the truth, band 80 Hz;\n"
          f"logged = 200 Hz log on - off with the high band at {HF_RATE:g} Hz, in brackets truth band only)")
    print(f"{'v m/s':>6} {'bead mm':>7} {'n':>3} {'label med':>9} {'label max':>9} {'model full':>10} "
          f"{'log yang (band only)':>21} {'log stim (band only)':>21}")
    for r in shock_rows:
        print(f"{r['speed_mps']:6.1f} {r['bead_mm']:7.0f} {r['n_crossings']:3d} {r['label_peak_median_mps2']:9.2f} "
              f"{r['label_peak_max_mps2']:9.2f} {r['model_full_band_peak_median_mps2']:10.2f} "
              f"{r['logged_peak_median_yang2012-mems_mps2']:12.2f} ({r['logged_peak_median_yang2012-mems_truth_band_only_mps2']:5.2f}) "
              f"{r['logged_peak_median_stim300-like_mps2']:12.2f} ({r['logged_peak_median_stim300-like_truth_band_only_mps2']:5.2f})")
    print("\nRMS cup-wall vibration (welds off) [m/s^2]")
    for r in vib_rows:
        print(f"  {r['speed_mps']:.1f} m/s: truth band y {r['truth_rms_y_mps2']:.3f}, z {r['truth_rms_z_mps2']:.3f}; "
              f"high band z {r['high_band_rms_z_mps2']:.3f}; total z {r['total_rms_z_mps2']:.3f}; "
              f"logged yang2012-mems z {r['logged_yang2012_rms_z_mps2']:.3f}")
    print("\nsaturated samples (any axis, |y| >= 0.999 range; welds every 1.5 m, and scaled to 12 m joints;\n"
          "'within': log intervals in which an instantaneous high-band sample exceeded the range)")
    for r in sat_rows:
        print(f"  {r['preset']:>17} {r['speed_mps']:.1f} m/s: accel {r['accel_saturated_frac']:.4f} "
              f"(12 m joints {r['accel_saturated_frac_12m_joints']:.5f}; truth band only "
              f"{r['accel_saturated_frac_truth_band_only']:.4f}; within {r['accel_saturated_within_frac']:.4f}), "
              f"gyro {r['gyro_saturated_frac']:.4f} [range {r['accel_range_g']:.1f} g, {r['accel_sampling']}]")
    print(f"\ntwin wall time (simulate: physics + truth), model on {wall_on:.1f} s, off {wall_off:.1f} s "
          f"({wall_on / wall_off:.2f}x)")
    OUT.mkdir(parents=True, exist_ok=True)
    res = {"shock": shock_rows, "vibration": vib_rows, "saturation": sat_rows, "twin_wall_on_s": wall_on,
           "twin_wall_off_s": wall_off, "weld_spacing_m": SPACING, "seed": SEED, "quick": bool(args.quick),
           "imu_hf_rate_hz": HF_RATE}
    (OUT / "weldshock.json").write_text(json.dumps(res, indent=1))
    plots(keep)
    print(f"wrote {OUT / 'weldshock.json'}, weldshock_spectrum.png, weldshock_zoom.png")


def plots(keep):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.signal import welch

    fig, axs = plt.subplots(1, 2, figsize=(13, 5), sharey=True)
    for ax, v in zip(axs, (1.0, 3.0)):
        if v not in keep:
            continue
        tr_on, tr_off, dg = keep[v]
        cruise = tr_on["time_s"] > 1.0 + v / 2.0 + 0.5
        styles = (("model off", tr_off, None, "0.55"), ("model on, truth band only", tr_on, None, "C0"),
                  (f"model on + high band ({HF_RATE:g} Hz)", tr_on, dg["truth_hf"], "C3"))
        for preset, ls in (("yang2012-mems", "-"), ("stim300-like", "--")):
            for lab, tr, hf, col in styles:
                a, _g, _m = logged(tr, preset, hf)
                f, p = welch(a[cruise, 2] - a[cruise, 2].mean(), fs=200.0, nperseg=256)
                ax.semilogy(f, p, ls, color=col, lw=1.1, label=f"{preset}, {lab}")
        ax.set_title(f"logged accel z PSD (200 Hz log), {v:g} m/s, 2 mm beads every {SPACING} m", fontsize=10)
        ax.set_xlabel("Hz")
        ax.grid(True, which="both", alpha=0.3)
    axs[0].set_ylabel("(m/s^2)^2/Hz")
    axs[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "weldshock_spectrum.png", dpi=110)
    plt.close(fig)

    v = 1.0 if 1.0 in keep else sorted(keep)[0]
    tr_on, tr_off, dg = keep[v]
    wc = dg["weld_crossings"]
    i = int(np.flatnonzero(wc["cup"] == "front")[1])
    tc = wc["time_s"][i]
    fine = [f for f in dg["weld_fine"] if f[0][0] <= tc <= f[0][-1]][0]
    tt, a_raw, a_add = fine
    fig, ax = plt.subplots(figsize=(11, 5))
    m = (tt > tc - 0.03) & (tt < tc + 0.7)
    ax.plot(tt[m] - tc, a_raw[m, 2], color="0.6", lw=0.8, label=f"model, full band ({len(tt) / (tt[-1] - tt[0]):.0f} Hz grid)")
    ax.plot(tt[m] - tc, a_add[m, 2], color="C0", lw=1.2, label="added to the truth (0.4 x 200 Hz band, > 10 Hz)")
    t = tr_on["time_s"]
    mt = (t > tc - 0.03) & (t < tc + 0.7)
    df = body_f(tr_on) - body_f(tr_off)
    ax.plot(t[mt] - tc, df[mt, 2], "o", ms=3, color="C2", label="truth on - off, 200 Hz samples")
    hf = dg["truth_hf"]
    th = hf["time_s"]
    mh = (th > tc - 0.03) & (th < tc + 0.7)
    ax.plot(th[mh] - tc, np.interp(th[mh], t, df[:, 2]) + hf["f_hf_z_mps2"][mh], color="C4", lw=0.6,
            label=f"truth + high band ({HF_RATE:g} Hz table, what the sensor samples)")
    for preset, col in (("yang2012-mems", "C3"), ("stim300-like", "C1")):
        a0, _g, _m = logged(tr_off, preset)
        for band, ls, tag in ((hf, "-", "with the high band"), (None, ":", "truth band only")):
            a1, _g, _m = logged(tr_on, preset, band)
            ax.step(t[mt] - tc, (a1 - a0)[mt, 2], ls, where="post", color=col, label=f"logged {preset} on - off, {tag}")
    ax.axvline(0, color="k", lw=0.5)
    ax.axvline(0.5 / v, color="k", lw=0.5, ls=":")
    ax.set_xlabel(f"s after the front cup reaches weld {int(wc['weld_id'][i])} (rear cup at the dotted line), {v:g} m/s")
    ax.set_ylabel("body z specific force added [m/s^2]")
    ax.set_title("one weld crossing (2 mm bead): model at the simulation rate vs truth vs 200 Hz logs", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT / "weldshock_zoom.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
