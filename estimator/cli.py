"""``pigtwin estimate LOGS --out DIR [--filter ukf|ekf] [--smooth] [--no-aiding] [--initial FILE] [--noise FILE]``

LOGS is a log folder (or run folder with logs/), a raw ADC log folder, or a KF-GINS text IMU
file. Writes DIR/solution.parquet, DIR/bends.parquet, DIR/strain.parquet (issue 16; docs/estimator-io.md
"Bends and bending strain"), DIR/curvature.csv, DIR/centreline.geojson, DIR/centreline.kml,
DIR/centreline.csv, DIR/welds.parquet and DIR/slips.parquet (girth welds and the slips from the joint
lengths; ``--no-welds`` / ``--no-slips``) and DIR/estimate.json (what was read, initialised, warned).
Heavy imports (numba kernels, the filter) happen only inside ``run``.

Exit codes: 0 done (estimator health ``ok``, or ``suspect`` with one warning line on stderr);
4 (``estimator.health.EXIT_HEALTH_FAILED``) every output was written but the aided filter's health
verdict is ``failed`` (one line on stderr, reasons in ``estimate.json["health"]``); 2 bad input.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from navcore.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("logs", metavar="LOGS", help="log folder, run folder, raw ADC folder or KF-GINS IMU text file")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--filter", choices=("ukf", "ekf"), default="ukf", help="aided filter (default ukf)")
    p.add_argument("--smooth", action="store_true", help="fixed-interval smoothing of the aided solution")
    p.add_argument("--no-aiding", action="store_true", help="pure strapdown mechanization (no odometer/pendulum)")
    p.add_argument("--initial", metavar="FILE", help="one-row CSV: time_s, lat_deg, lon_deg, height_m, vel_e, "
                                                     "vel_n, vel_u, roll_deg, pitch_deg, heading_deg")
    p.add_argument("--noise", metavar="FILE", help="filter noise model (estimator.config.NoiseModel file)")
    p.add_argument("--calibration", metavar="FILE", help="ADC calibration JSON for a raw ADC log")
    p.add_argument("--static-s", type=float, default=None, help="length of the static segment at the start [s]")
    p.add_argument("--max-gap-s", type=float, default=None, help="longest IMU gap bridged by interpolation [s]")
    p.add_argument("--rate-hz", type=float, default=100.0, help="output rate of a --no-aiding solution [Hz]")
    p.add_argument("--spacing-m", type=float, default=0.5, help="station spacing of the GIS exports [m]")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (also off when stderr is not a terminal)")
    add_bend_arguments(p)
    add_pipeline_arguments(p)


def add_bend_arguments(p: argparse.ArgumentParser) -> None:
    """Issue 16: bend detection and the bending-strain profile (docs/estimator-io.md)."""
    p.add_argument("--no-bends", action="store_true", help="no bend detection (no bends.parquet, no bend points)")
    p.add_argument("--no-gyro-bend-angles", action="store_true",
                   help="bend angles from the solution's attitude instead of the gyros across each bend")
    p.add_argument("--no-strain", action="store_true", help="no bending-strain profile (no strain.parquet)")
    p.add_argument("--pipe-od-m", type=float, default=None,
                   help="pipe outer diameter for the bending strain [m] (default: meta.json pipe_outer_diameter_m, "
                        "else 0.3239 m, NPS 12)")


def add_pipeline_arguments(p: argparse.ArgumentParser) -> None:
    """Girth welds, joint lengths and slips (issue 16; docs/estimator-io.md)."""
    g = p.add_argument_group("girth welds, joint lengths and slips")
    g.add_argument("--no-welds", action="store_true",
                   help="no weld tally (welds.parquet), hence no joint lengths and no slips.parquet")
    g.add_argument("--no-slips", action="store_true", help="no slips.parquet (slips found from the joint lengths)")
    g.add_argument("--joint-length", action="store_true",
                   help="joint-length observation in the aided filter: the odometer rescaled per joint to "
                        "its reference length (off by default)")
    g.add_argument("--joint-length-m", type=float, default=None, metavar="L",
                   help="nominal joint length from the pipeline spec [m] (default: learned from the run)")
    g.add_argument("--straight-joint", action="store_true",
                   help="straight-joint constraint in the aided filter: the y / z gyro biases from runs of straight "
                        "joints between the weld shocks (off by default; docs/estimator-io.md)")
    g.add_argument("--joint-dogleg-deg", type=float, default=None, metavar="SIGMA",
                   help="angular misalignment at one girth weld, one sigma, from the line's construction records "
                        "[deg] (default 0.1, an assumption; 0 = perfectly aligned joints)")
    g.add_argument("--pipe-tally", metavar="FILE", default=None,
                   help="pipe tally CSV: joint lengths in line order (length_m[, sigma_m]); overrides "
                        "--joint-length-m")


class _FilterProgress:
    """A tqdm bar over the forward filter (estimator.runner.run_filter runs it in pieces and reports the
    fraction done); update is None when not shown, which runs the filter in one piece."""

    def __init__(self, show: bool):
        self.bar = None
        if show:
            from tqdm import tqdm
            self.bar = tqdm(total=1000, desc="filter", unit="", file=sys.stderr, leave=False,
                            bar_format="{desc}: {percentage:3.0f}% |{bar}| {elapsed} < {remaining}")
        self.update = self._update if self.bar is not None else None

    def _update(self, fraction: float) -> None:
        self.bar.update(int(round(1000 * fraction)) - self.bar.n)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False


def _warn(msg: str) -> None:
    print(f"pigtwin: warning: {msg}", file=sys.stderr)


def _noise(path):
    if path is None:
        return None
    try:
        from .config import NoiseModel
    except ImportError:
        raise InputError("--noise needs estimator.config, which is not available", path=path) from None
    return NoiseModel.from_file(path)


def _noise_gates(path) -> dict:
    """The optional ``estimator:`` section of a noise file (``pigtwin tune``'s tuned files): gate settings."""
    if path is None:
        return {}
    from .config import gates_from_noise_file
    return gates_from_noise_file(path)


def _check_finite(table: dict, what: str) -> None:
    import numpy as np

    for k, v in table.items():
        a = np.asarray(v)
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            i = int(np.argmax(~np.isfinite(a)))
            raise InputError(f"the {what} diverged (non-finite {k} at row {i}, t={float(table['time_s'][i]):.3f} s); "
                             "check the IMU units/axes and the initial state", field=k)


def _bends_and_strain(args, logs, table, out, info, joints=None):
    """bends (or None with --no-bends), curvature.csv and strain.parquet (unless --no-strain), in pipeline
    chainage when the log says where the pig started; returns (bends, profile)."""
    import io

    import numpy as np

    from navcore.schema import write_table, write_text_atomic

    from .bends import bends_from_logs
    from .io import meta_value
    from .strain import DEFAULT_OD_M, strain_profile

    arw = None
    noise = getattr(args, "_noise_model", None)
    if noise is not None:
        arw = noise.gyro_arw_radps_rthz
    od = args.pipe_od_m if getattr(args, "pipe_od_m", None) is not None else \
        meta_value(logs.meta, "pipe_outer_diameter", "m", None) or DEFAULT_OD_M
    if not (math.isfinite(od) and 0 < od <= 5.0):
        raise InputError(f"must be a pipe outer diameter in (0, 5] m, got {od}", field="--pipe-od-m")
    notes = []
    bends, prof = bends_from_logs(table, logs, gyro_arw_radps_rthz=arw, outer_diameter_m=od,
                                  gyro_angles=not getattr(args, "no_gyro_bend_angles", False), notes=notes,
                                  joints=joints)
    info["bend_notes"] = notes
    chainage0 = meta_value(logs.meta, "launch_chainage", "m", 0.0)
    if chainage0:
        for c in ("s_start_m", "s_end_m"):
            bends[c] = bends[c] + chainage0
        prof = dict(prof, s_m=prof["s_m"] + chainage0)
        info["launch_chainage_m"] = chainage0
    # the curvature profile at the GIS station spacing (at most 0.1 m): s, |kappa|, its left/up parts
    ds = float(prof["s_m"][1] - prof["s_m"][0]) if len(prof["s_m"]) > 1 else 1.0
    step = max(1, int(round(min(args.spacing_m, 0.1) / ds))) if args.spacing_m > 0 else 1
    cols = [prof[c][::step] for c in ("s_m", "curvature_1pm", "kappa_left_1pm", "kappa_up_1pm", "time_s")]
    buf = io.StringIO()
    buf.write("s_m,curvature_1pm,kappa_left_1pm,kappa_up_1pm,time_s\n")
    np.savetxt(buf, np.column_stack(cols), fmt=["%.3f", "%.6g", "%.6g", "%.6g", "%.4f"], delimiter=",")
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "curvature.csv", buf.getvalue())
    if not getattr(args, "no_strain", False):
        st = strain_profile(prof, od)
        write_table(out / "strain.parquet", "strain", st, metadata={"outer_diameter_m": float(od)})
        info["strain"] = {"outer_diameter_m": float(od), "max_total": float(np.max(st["strain_total"]))}
    return (None if getattr(args, "no_bends", False) else bends), prof


def _pipeline_options(args) -> dict:
    """EstimatorConfig fields of the weld / joint-length options (checked: exit 2 on bad input)."""
    L = getattr(args, "joint_length_m", None)
    if L is not None and not (math.isfinite(L) and L > 0):
        raise InputError(f"must be a positive length in metres, got {L}", field="--joint-length-m")
    if getattr(args, "no_welds", False) and getattr(args, "joint_length", False):
        raise InputError("needs the weld tally: drop --no-welds", field="--joint-length")
    dog = getattr(args, "joint_dogleg_deg", None)
    if dog is not None and not (math.isfinite(dog) and 0 <= dog <= 10):
        raise InputError(f"must be a dogleg sigma in [0, 10] degrees, got {dog}", field="--joint-dogleg-deg")
    if getattr(args, "no_welds", False) and getattr(args, "straight_joint", False):
        raise InputError("needs the weld shocks: drop --no-welds", field="--straight-joint")
    kw = {"use_joint_length": bool(getattr(args, "joint_length", False)), "joint_length_m": L,
          "use_straight_joint": bool(getattr(args, "straight_joint", False))}
    if getattr(args, "pipe_tally", None):
        from .joints import read_pipe_tally

        tally = read_pipe_tally(args.pipe_tally)
        kw.update(pipe_tally_m=tuple(tally["length_m"]), pipe_tally_sigma_m=tuple(tally["sigma_m"]))
    return kw


def _write_pipeline_features(args, logs, opts: dict, out, info: dict, sol=None):
    """welds.parquet and slips.parquet (estimator.export.write_pipeline_outputs) and their estimate.json
    entries, unless --no-welds; returns the joint table (None with --no-welds)."""
    if getattr(args, "no_welds", False):
        return None
    from types import SimpleNamespace

    from .export import write_pipeline_outputs

    cfg = SimpleNamespace(pipe_tally_m=opts.get("pipe_tally_m"), pipe_tally_sigma_m=opts.get("pipe_tally_sigma_m"),
                          joint_length_m=opts.get("joint_length_m"))
    keep = {}
    res = write_pipeline_outputs(out, logs, cfg, sol, slips=not getattr(args, "no_slips", False), keep=keep)
    info.setdefault("outputs", {}).update(res.pop("outputs"))
    info.update(res)
    return keep.get("joints")


def run(args) -> int:
    import io

    import numpy as np

    from navcore.schema import write_json_atomic, write_text_atomic

    from .export import write_solution
    from .init import initialize
    from .io import DEFAULT_MAX_GAP_S, imu_arrays, load_logs

    t_start = time.perf_counter()
    for name in ("static_s", "max_gap_s", "rate_hz", "spacing_m"):
        v = getattr(args, name)
        if v is not None and not (math.isfinite(v) and v >= 0):
            raise InputError(f"must be a non-negative number, got {v}", field=f"--{name.replace('_', '-')}")
    od = getattr(args, "pipe_od_m", None)
    if od is not None and not (math.isfinite(od) and 0 < od <= 5.0):
        raise InputError(f"must be a pipe outer diameter in (0, 5] m, got {od}", field="--pipe-od-m")
    if args.rate_hz is not None and args.rate_hz <= 0:
        raise InputError("must be positive", field="--rate-hz")
    from navcore.schema import check_out_dir

    out = check_out_dir(args.out)
    noise = _noise(args.noise)
    args._noise_model = noise
    pipe_opts = _pipeline_options(args)
    logs = load_logs(args.logs, calibration=args.calibration,
                     max_gap_s=DEFAULT_MAX_GAP_S if args.max_gap_s is None else args.max_gap_s,
                     static_s=args.static_s)
    for w in logs.warnings:
        _warn(w)
    init = initialize(logs, static_s=args.static_s, initial_csv=args.initial)
    for n in init.notes:
        if n.startswith("WARNING: "):
            _warn(n[len("WARNING: "):])
    t, dth, dv = imu_arrays(logs)
    k0 = init.start_index
    if len(t) - k0 < 3:
        raise InputError("fewer than 3 IMU samples after the initial state", path=args.logs, field="time_s")
    info = {"source": str(logs.source), "format": logs.format, "imu_samples": int(len(t)),
            "imu_rate_hz": float(logs.imu_rate_hz), "warnings": list(logs.warnings), "init_notes": list(init.notes),
            "static_end_index": init.static_end_index, "start_index": k0,
            "static_segment": {"source": getattr(init, "static_source", ""), "duration_s": getattr(init, "static_s", None),
                               "detected_s": getattr(init, "detected_static_s", None)},
            "gyro_bias_radps": init.gyro_bias.tolist(), "accel_bias_mps2": init.accel_bias.tolist(),
            "initial_state": {"time_s": init.state.time_s, "lat_rad": init.state.lat_rad,
                              "lon_rad": init.state.lon_rad, "height_m": init.state.height_m,
                              "vel_n": init.state.vel_n.tolist(), "q_nb": init.state.q_nb.tolist()}}
    if args.no_aiding:
        from .mechanization import unaided_solution

        sigma_kw = None
        if noise is not None:
            sigma_kw = {"gyro_arw": noise.gyro_arw_radps_rthz, "accel_vrw": noise.accel_vrw_mps2_rthz,
                        "gyro_bias": noise.gyro_bias_sigma_radps, "accel_bias": noise.accel_bias_sigma_mps2}
        table = unaided_solution(t[k0:], dth[k0:], dv[k0:], init.state, init.gyro_bias, init.accel_bias,
                                 output_rate_hz=args.rate_hz, sigma_kw=sigma_kw)
        info["mode"] = "unaided strapdown mechanization"
    else:
        try:
            from .config import EstimatorConfig
            from .runner import estimate
        except ImportError as e:
            raise InputError(f"aided estimation is not available ({e}); use --no-aiding", field="--filter") from None
        kw = {"filter": args.filter, "smooth": bool(args.smooth), **pipe_opts}
        if noise is not None:
            kw["noise"] = noise
            kw["auto_noise"] = False
            kw.update(_noise_gates(args.noise))
        cfg = EstimatorConfig(**kw)
        if getattr(args, "joint_dogleg_deg", None) is not None:     # a construction record, kept by the datasheet rule
            import dataclasses

            cfg = cfg.replace(noise=dataclasses.replace(cfg.noise, joint_dogleg_rad=math.radians(args.joint_dogleg_deg)))
        with _FilterProgress(not getattr(args, "no_progress", False) and sys.stderr.isatty()) as bar:
            sol = estimate(logs, init, cfg, progress=bar.update)
        table = sol.table
        info["mode"] = f"aided {args.filter}{' + smoother' if args.smooth else ''}"
        info["notes"] = [str(n) for n in getattr(sol, "notes", [])]
        from .health import health_report

        info["health"] = health_report(sol)
    _check_finite(table, "solution")
    joints = _write_pipeline_features(args, logs, pipe_opts, out, info, sol=None if args.no_aiding else sol)
    bends, prof = _bends_and_strain(args, logs, table, out, info,
                                    joints=joints if pipe_opts.get("use_joint_length") else None)
    meta = {"source": str(logs.source), "format": logs.format, "mode": info["mode"]}
    paths = write_solution(out, table, bends=bends, metadata=meta, spacing_m=args.spacing_m)
    info.setdefault("outputs", {}).update({k: str(v) for k, v in paths.items()})
    info["bends_found"] = int(len(bends["bend_id"])) if bends is not None else None
    info["length_m"] = float(table["arclength_m"][-1] - table["arclength_m"][0])
    info["runtime_s"] = time.perf_counter() - t_start
    write_json_atomic(out / "estimate.json", info)
    print(f"pigtwin estimate: {logs.format} log, {len(t)} IMU samples, {info['mode']}: "
          f"{info['length_m']:.1f} m, {info['bends_found'] if bends is not None else 'no'} bends -> {out} ({info['runtime_s']:.1f} s)")
    h = info.get("health")
    if h is not None and h["verdict"] != "ok":
        from .health import EXIT_HEALTH_FAILED, one_line

        if h["verdict"] == "suspect":
            _warn(one_line(h) + f" (see {out / 'estimate.json'})")
        else:
            print(f"pigtwin: estimate: {one_line(h)} (outputs written to {out}; exit {EXIT_HEALTH_FAILED})",
                  file=sys.stderr)
            return EXIT_HEALTH_FAILED
    return 0
