"""Twin speed benchmark: the pybullet floor, the physics loop, the whole `simulate` command, before/after.

    python benchmarks/bench_twin.py --quick                       # yang2012 @ 1 m/s, hilly-10km head (300 s), 0.3 vs 10 km
    python benchmarks/bench_twin.py --quick --before /tmp/twin-base   # ... and the same cases run by the code at
                                                                  # /tmp/twin-base (a worktree of the base commit), interleaved
    python benchmarks/bench_twin.py                               # + the physics-step sweep (odometer accuracy vs cost)
    python benchmarks/bench_twin.py --only-sweep                  # only the sweep (updates twin.json)
    python benchmarks/bench_twin.py --only-variants               # only cheaper settings vs the default: RTF, truth
                                                                  # differences, odometer on bends-v1 (updates twin.json)

Per case and code tree ("after" = this tree, "before" = --before DIR), in separate processes, alternating
after/before per case so that a drift of the machine's load hits both:

* **floor**: the same world (pipe window, pig, drive, the same trajectory) with pybullet's own work timed
  alone: every ``stepSimulation`` call of the twin's run is timed (perf_counter around the call, no
  other Python work inside the timed span), floor RTF = simulated s / sum of the step times. The
  instrumented run also times its own loop, so ``frac_floor`` = step time / loop time is measured in
  one process (robust to load drift). ``floor_static_us`` cross-checks with a bare loop of
  stepSimulation calls on the same world after the run (pig coasting to rest at its last position).
* **physics loop**: RTF of ``Twin.run`` (simulated s per wall s; "cpu" per CPU s of the process).
* **in-process A/B** (with ``--before``): benchmarks/ab_twin.py runs both trees' ``Twin`` in one process, alternating
  in 250-step blocks: the loop and step time ratios of the change itself, free of the host's swings between
  processes, and whether the raw records are bit-identical (``--no-ab`` skips it).
* **whole command**: ``simulate_scenario`` with the sensor logs, as ``pigtwin simulate`` runs it, split
  into setup (pipeline open), physics, truth (``make_truth``), sensors (``write_logs``) and files;
  ``rtf_command`` divides by the wall time of the whole child process (interpreter start and imports
  included). One untimed warm-up simulate per tree first fills numba's and Python's caches.

Timings depend on the load of the 2-core machine (other jobs): compare the ratios measured within one
run. The CPU model and the 1-min load average (before and after each case) are recorded with every
figure. Writes benchmarks/results/twin.json.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "twin.json"

CHILD = r"""
import json, os, resource, sys, time, tempfile
t_start = time.perf_counter()
args = json.loads(sys.argv[1])
sys.path.insert(0, args["root"])
from dataclasses import replace
from pathlib import Path
from scenarios.spec import resolve_scenario
from scenarios.simulate_cli import simulate_scenario
from twin.run import open_pipeline
def _cpu_stat():
    try:
        with open("/proc/stat") as fh:
            v = [int(x) for x in fh.readline().split()[1:]]
        return sum(v[:8]), v[7]                 # all jiffies (user..steal), steal
    except (OSError, ValueError, IndexError):
        return 0, 0
load0 = os.getloadavg()[0]
stat0 = _cpu_stat()
t0 = time.perf_counter()
sc = resolve_scenario(args["scenario"])
if args.get("pipeline"):
    sc = replace(sc, pipeline=args["pipeline"])
if args.get("profile"):
    sc = replace(sc, drive=replace(sc.drive, profile=tuple(tuple(p) for p in args["profile"])))
tw = {}
if args.get("max_time_s"):
    tw["max_time_s"] = args["max_time_s"]
if args.get("physics_dt_s"):
    tw["physics_dt_s"] = args["physics_dt_s"]
tw.update(args.get("twin") or {})
if args.get("static_s") is not None:
    sc = replace(sc, drive=replace(sc.drive, static_s=args["static_s"]))
sc = replace(sc, twin=replace(sc.twin, **tw))
pipe = open_pipeline(sc.pipeline)            # builds on-demand pipelines (setup, timed separately)
t_setup = time.perf_counter() - t0
out = dict(case=args["name"], tree=args.get("tree", "after"), scenario=sc.id, pipeline_length_m=pipe.cl.length_m,
           physics_dt_s=sc.twin.physics_dt_s, n_sections=len(pipe.sections), setup_s=t_setup, load_start=load0)
if args.get("solver_stats"):
    # where the floor goes: pybullet's own solver analytics (iterations used per step against the cap, residual
    # left), on the same world and trajectory; not timed (the analytics cost time inside stepSimulation)
    import numpy as np
    import pybullet
    from twin.world import Twin
    orig = pybullet.stepSimulation
    its, resid = [], []
    def counted(*a, **k):
        r = orig(*a, **k)
        if r:
            its.append(sum(d["numIterationsUsed"] for d in r))
            resid.append(max(d["remainingResidual"] for d in r))
        return r
    tw_ = Twin(pipe.cl, pipe.sections, sc.pig, sc.twin, sc.drive, sc.seed, pipe.bore_inscribed_m)
    pybullet.setPhysicsEngineParameter(reportSolverAnalytics=1, physicsClientId=tw_.c)
    pybullet.stepSimulation = counted
    try:
        res = tw_.run()
    finally:
        pybullet.stepSimulation = orig
    tw_.close()
    its = np.array(its)
    out.update(status=res.status, sim_time_s=res.steps * sc.twin.physics_dt_s, steps=res.steps,
               solver_iterations_cap=sc.twin.solver_iterations, solver_iterations_mean=float(its.mean()),
               solver_frac_at_cap=float(np.mean(its >= sc.twin.solver_iterations)),
               solver_residual_median=float(np.median(resid)))
elif args.get("floor"):
    # the same run with every stepSimulation call timed: the pybullet floor of this world and trajectory
    import pybullet
    from twin.world import Twin
    orig = pybullet.stepSimulation
    acc = [0.0, 0]
    pc = time.perf_counter
    def timed(*a, **k):
        t = pc()
        orig(*a, **k)
        acc[0] += pc() - t
        acc[1] += 1
    tw_ = Twin(pipe.cl, pipe.sections, sc.pig, sc.twin, sc.drive, sc.seed, pipe.bore_inscribed_m)
    pybullet.stepSimulation = timed
    try:
        t1 = pc()
        res = tw_.run()
        loop_all = pc() - t1          # settle + recorded loop, the same span as the timed steps
    finally:
        pybullet.stepSimulation = orig
    n_static = 2000
    t1 = pc()
    for _ in range(n_static):
        orig(physicsClientId=tw_.c)
    static = pc() - t1
    tw_.close()
    sim_s = res.steps * sc.twin.physics_dt_s
    out.update(status=res.status, sim_time_s=sim_s, steps=res.steps, step_calls=acc[1],
               floor_step_us=1e6 * acc[0] / acc[1], floor_rtf=sc.twin.physics_dt_s * acc[1] / acc[0],
               instr_loop_us=1e6 * loop_all / acc[1], frac_floor=acc[0] / loop_all,
               floor_static_us=1e6 * static / n_static)
else:
    import twin.run as tr
    import twin.truth as tt
    import scenarios.simulate_cli as scli
    captured = {"truth_s": 0.0, "sensors_s": 0.0}
    orig_run, orig_truth, orig_logs = tr.run_twin, tt.make_truth, scli._write_logs
    def spy_run(*a, **k):
        r = orig_run(*a, **k)
        captured["res"] = r
        return r
    def spy_truth(*a, **k):
        t = time.perf_counter()
        r = orig_truth(*a, **k)
        captured["truth_s"] += time.perf_counter() - t
        return r
    def spy_logs(*a, **k):
        t = time.perf_counter()
        r = orig_logs(*a, **k)
        captured["sensors_s"] += time.perf_counter() - t
        return r
    tr.run_twin, tt.make_truth, scli._write_logs = spy_run, spy_truth, spy_logs
    with tempfile.TemporaryDirectory() as d:
        t1 = time.perf_counter()
        c1 = time.process_time()
        summ = simulate_scenario(sc, Path(d) / "out", log=lambda *a: None, sensor_logs=not args.get("no_sensors"))
        t_total = time.perf_counter() - t1
        cpu_total = time.process_time() - c1
        if args.get("save_truth"):
            import shutil
            shutil.copyfile(Path(d) / "out" / "truth.parquet", args["save_truth"])
    res = captured["res"]
    sim_s = res.steps * sc.twin.physics_dt_s
    files_s = t_total - res.wall_s - captured["truth_s"] - captured["sensors_s"]
    out.update(status=summ["status"], final_arclength_m=summ["final_arclength_m"], sim_time_s=sim_s, steps=res.steps,
               wall_physics_s=res.wall_s, rtf_physics=sim_s / res.wall_s, cpu_physics_s=res.info["cpu_s"],
               rtf_physics_cpu=sim_s / res.info["cpu_s"], us_per_step=1e6 * res.wall_s / res.steps,
               us_per_step_cpu=1e6 * res.info["cpu_s"] / res.steps,
               truth_s=captured["truth_s"], sensors_s=captured["sensors_s"], files_s=files_s,
               wall_simulate_s=t_total, rtf_simulate=sim_s / t_total, cpu_simulate_s=cpu_total,
               max_sections_loaded=res.info["max_sections_loaded"],
               peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
    if args.get("wheel_check"):
        import numpy as np
        truth, ev, slips, diag = orig_truth(res, pipe.cl, sc.pig, sc.twin, pipe.bore_inscribed_m)
        sw, D, R = diag["s_wheel_phys"], diag["dist_phys"], diag["rolled_phys"]
        cl = pipe.cl; fz = cl.friction_zones
        edges = np.cumsum([0.0] + [g.length_m for g in cl.spec.segments]); worst = 0.0
        for g, a, b in zip(cl.spec.segments, edges[:-1], edges[1:]):
            if g.kind != "straight" or b - a < 8.0:
                continue
            for x, y in ((a + 1.5, min(b - 1.5, fz["s_start_m"][0] - 1)), (max(a + 1.5, fz["s_end_m"][0] + 1), b - 1.5)):
                if y - x < 3.0:
                    continue
                i, j = np.searchsorted(sw, [x, y])
                if j < len(sw) and sw[i] >= sc.twin.start_s_m + 1.0:
                    worst = max(worst, abs((R[j] - R[i]) / (D[j] - D[i]) - 1.0))
        out["wheel_straight_worst_err"] = worst
out["load_end"] = os.getloadavg()[0]
stat1 = _cpu_stat()
out["steal_frac"] = (stat1[1] - stat0[1]) / max(1, stat1[0] - stat0[0])   # /proc/stat steal over the case, all CPUs
out["child_in_process_s"] = time.perf_counter() - t_start
print("RESULT " + json.dumps(out))
"""


def run_case(root: Path | None = None, tree: str = "after", **args) -> dict:
    root = Path(root or ROOT)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               NUMBA_NUM_THREADS="1", PYTHONPATH=str(root))
    args = dict(args, root=str(root), tree=tree)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", CHILD, json.dumps(args)], capture_output=True, text=True, env=env,
                       cwd=str(root))
    wall = time.perf_counter() - t0
    for line in p.stdout.splitlines():
        if line.startswith("RESULT "):
            r = json.loads(line[7:])
            r["process_wall_s"] = wall
            if "wall_simulate_s" in r:
                r["rtf_command"] = r["sim_time_s"] / wall
            return r
    raise RuntimeError(f"case {args['name']} ({tree}) failed:\n{p.stdout[-2000:]}\n{p.stderr[-4000:]}")


def straight_spec(tmp: Path, length_m: float) -> Path:
    """A straight pipe like the head of hilly-10km-v1 (same ID, heading, welds), of the given length."""
    import yaml

    d = tmp / f"straight-{int(length_m)}m"
    d.mkdir(parents=True, exist_ok=True)
    spec = {"name": f"straight-{int(length_m)}m", "inner_diameter_m": 0.3, "wall_friction": 1.0,
            "launch": {"lat_deg": 41.736, "lon_deg": 123.244, "h_m": 120.0, "heading_deg": 45.0},
            "segments": [{"type": "straight", "length_m": float(length_m)}],
            "welds": {"spacing_m": 12.0, "bead_height_m": 0.002}}
    p = d / "spec.yaml"
    p.write_text(yaml.safe_dump(spec, sort_keys=False))
    return p


def machine() -> dict:
    model = platform.processor() or ""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
            if line.startswith("Hypervisor vendor:"):
                model += f" ({line.split(':', 1)[1].strip()} guest)"
    except OSError:
        pass
    try:
        import pybullet  # noqa: F401  (version from the package metadata)
        from importlib.metadata import version

        pbv = version("pybullet")
    except Exception:
        pbv = "?"
    return {"cpu_model": model, "cpus": os.cpu_count(), "python": platform.python_version(), "pybullet": pbv,
            "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def _proc_stat():
    """(all jiffies, steal jiffies) of /proc/stat's cpu line (0, 0 where unreadable)."""
    try:
        with open("/proc/stat") as fh:
            v = [int(x) for x in fh.readline().split()[1:]]
        return sum(v[:8]), v[7]
    except (OSError, ValueError, IndexError):
        return 0, 0


def in_process_ab(common: dict, before: Path) -> dict:
    """benchmarks/ab_twin.py on ``common`` with the before tree's code first and this tree's second: loop and
    pybullet-step time per step of each, their ratios (after / before) and whether the raw records are identical."""
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               NUMBA_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "ab_twin.py"), json.dumps(common),
                        json.dumps({"tree": str(before)}), "{}"], capture_output=True, text=True, env=env, cwd=str(ROOT))
    rows = [json.loads(ln) for ln in p.stdout.splitlines() if ln.startswith("{")]
    ident = [ln for ln in p.stdout.splitlines() if ln.startswith("1 ")]
    load = [ln for ln in p.stdout.splitlines() if ln.startswith("load ")]
    if p.returncode != 0 or len(rows) != 2 or not ident:
        raise RuntimeError(f"ab_twin {common} failed:\n{p.stdout[-2000:]}\n{p.stderr[-4000:]}")
    return {"common": common, "steps": rows[1]["steps"], "loop_us_before": rows[0]["loop_us"],
            "loop_us_after": rows[1]["loop_us"], "floor_us_before": rows[0]["floor_us"],
            "floor_us_after": rows[1]["floor_us"], "loop_ratio": rows[1]["loop_ratio"],
            "floor_ratio": rows[1]["floor_ratio"], "raw_identical": ident[0].rstrip().endswith("identical True"),
            "load": [float(x) for x in load[0].split()[1:3]] if load else [float("nan")] * 2}


def compare_truth(a_path, b_path) -> dict:
    """Truth of two runs of one scenario (before/after): final arclength and pose differences."""
    import numpy as np

    from navcore.rotations import quat_conj, quat_multiply
    from navcore.schema import read_table

    a, b = read_table(a_path, "truth"), read_table(b_path, "truth")
    n = min(len(a["time_s"]), len(b["time_s"]))
    out = {"n_samples": [len(a["time_s"]), len(b["time_s"])], "t_end_s": [float(a["time_s"][-1]), float(b["time_s"][-1])],
           "arclength_end_m": [float(a["arclength_m"][-1]), float(b["arclength_m"][-1])],
           "wheel_rolled_end_m": [float(a["wheel_rolled_m"][-1]), float(b["wheel_rolled_m"][-1])],
           "bit_identical": bool(n == len(a["time_s"]) == len(b["time_s"]) and all(
               np.array_equal(np.asarray(a[k]), np.asarray(b[k])) for k in a if k in b))}
    P = np.c_[a["pos_e_m"][:n] - b["pos_e_m"][:n], a["pos_n_m"][:n] - b["pos_n_m"][:n], a["pos_u_m"][:n] - b["pos_u_m"][:n]]
    qa = np.c_[a["q_x"][:n], a["q_y"][:n], a["q_z"][:n], a["q_w"][:n]]
    qb = np.c_[b["q_x"][:n], b["q_y"][:n], b["q_z"][:n], b["q_w"][:n]]
    dq = quat_multiply(quat_conj(qa), qb)           # rotation from a to b; angle = 2 atan2(|vec|, |w|)
    ang = np.degrees(2.0 * np.arctan2(np.linalg.norm(dq[:, :3], axis=1), np.abs(dq[:, 3])))
    dpos = np.linalg.norm(P, axis=1)
    out.update(max_pos_diff_m=float(dpos.max()), max_att_diff_deg=float(ang.max()),
               max_arclength_diff_m=float(np.max(np.abs(a["arclength_m"][:n] - b["arclength_m"][:n]))),
               frac_samples_pos_over_1cm=float(np.mean(dpos > 0.01)),
               frac_samples_att_over_0p1deg=float(np.mean(ang > 0.1)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="no physics-step sweep")
    ap.add_argument("--only-sweep", action="store_true", help="only the physics-step sweep (updates twin.json)")
    ap.add_argument("--before", type=Path, default=None,
                    help="a tree of the base code (git worktree add /tmp/twin-base 84b1dd6): same cases, interleaved")
    ap.add_argument("--hilly-s", type=float, default=300.0, help="simulated seconds of the hilly-10km head (0 = whole line)")
    ap.add_argument("--variants", action="store_true",
                    help="also measure cheaper settings (20 solver iterations, friction pyramid) against the default: "
                         "RTF, truth differences, odometer on bends-v1")
    ap.add_argument("--only-variants", action="store_true", help="only the --variants runs (updates twin.json)")
    ap.add_argument("--no-breakdown", action="store_true", help="skip the solver-iteration / cost breakdown runs")
    ap.add_argument("--no-truth-compare", action="store_true", help="skip the before/after truth comparison")
    ap.add_argument("--no-ab", action="store_true",
                    help="skip the in-process A/B of the two trees (benchmarks/ab_twin.py, run with --before)")
    ap.add_argument("--truth-only", metavar="SCENARIO", default=None,
                    help="only run SCENARIO (as released) in both trees (needs --before) and compare the truth")
    a = ap.parse_args(argv)
    import tempfile

    sys.path.insert(0, str(ROOT))
    from navcore.schema import write_json_atomic

    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    if a.only_sweep:
        sweep = dt_sweep()
        _print_sweep(sweep)
        old = json.loads(RESULTS.read_text()) if RESULTS.is_file() else {}
        old["dt_sweep"] = sweep
        write_json_atomic(RESULTS, old)
        print(f"updated {RESULTS} (dt_sweep)")
        return 0
    if a.only_variants:
        mach = machine()
        print(f"CPU {mach['cpu_model']}, {mach['cpus']} cpus; pybullet {mach['pybullet']}; load {os.getloadavg()}")
        s0 = _proc_stat()
        with tempfile.TemporaryDirectory() as vtmp:
            rows = variants(Path(vtmp))
        s1 = _proc_stat()
        _print_variants(rows)
        old = json.loads(RESULTS.read_text()) if RESULTS.is_file() else {}
        old["variants"] = rows
        old["variants_machine"] = dict(mach, loadavg_1min_end=os.getloadavg()[0],
                                       steal_frac=(s1[1] - s0[1]) / max(1, s1[0] - s0[0]))
        write_json_atomic(RESULTS, old)
        print(f"updated {RESULTS} (variants)")
        return 0
    trees = [("after", ROOT)] + ([("before", a.before.resolve())] if a.before else [])
    if a.truth_only:
        if not a.before:
            ap.error("--truth-only needs --before")
        with tempfile.TemporaryDirectory() as tmp:
            for name, root in trees:
                r = run_case(root, name, name=a.truth_only, scenario=a.truth_only,
                             save_truth=str(Path(tmp) / f"truth_{name}.parquet"))
                print(f"{name}: {r['status']} at s = {r['final_arclength_m']:.4f} m, t = {r['sim_time_s']:.1f} s, "
                      f"physics RTF {r['rtf_physics']:.1f} (load {r['load_end']:.2f})")
            cmp = compare_truth(Path(tmp) / "truth_before.parquet", Path(tmp) / "truth_after.parquet")
        print(json.dumps(cmp, indent=1))
        return 0
    t0 = time.time()
    mach = machine()
    print(f"CPU {mach['cpu_model']}, {mach['cpus']} cpus; pybullet {mach['pybullet']}; load {os.getloadavg()}")
    stat_start = _proc_stat()
    rows = []
    truth_cmp = None
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, root in trees:                  # untimed warm-up: numba / bytecode caches of each tree
            run_case(root, name, name="warm-up", scenario="yang2012-track-v1", max_time_s=2.0, static_s=1.0)
        one_mps = [[0.0, 1.0]]
        cases = [dict(name="yang2012-track-v1 @ 1 m/s", scenario="yang2012-track-v1", profile=one_mps),
                 dict(name="hilly-10km-v1" + (f" (first {a.hilly_s:g} s)" if a.hilly_s > 0 else ""),
                      scenario="hilly-10km-v1", max_time_s=a.hilly_s if a.hilly_s > 0 else None)]
        for i, case in enumerate(cases):
            order = trees if i % 2 == 0 else trees[::-1]
            for name, root in order:
                extra = {}
                if i == 0 and len(trees) > 1 and not a.no_truth_compare:
                    extra["save_truth"] = str(tmp / f"truth_{name}.parquet")
                rows.append(run_case(root, name, **case, **extra))
                rows.append(run_case(root, name, floor=True, **case))
        if len(trees) > 1 and not a.no_truth_compare:
            truth_cmp = compare_truth(tmp / "truth_before.parquet", tmp / "truth_after.parquet")
        breakdown = []
        if not a.no_breakdown:
            # where the time goes (this tree): solver iterations used, and the floor with one solver iteration
            # (collision detection + dynamics + one sweep; a different trajectory, only its cost is of interest)
            for case in cases:
                st = run_case(ROOT, "after", solver_stats=True, **case)
                f1 = run_case(ROOT, "after", floor=True, twin={"solver_iterations": 1}, **case)
                full = next(r for r in rows if r["case"] == case["name"] and r["tree"] == "after" and "floor_rtf" in r)
                breakdown.append({"case": case["name"], "solver_iterations_cap": st["solver_iterations_cap"],
                                  "solver_iterations_mean": st["solver_iterations_mean"],
                                  "solver_frac_at_cap": st["solver_frac_at_cap"],
                                  "solver_residual_median": st["solver_residual_median"],
                                  "floor_step_us": full["floor_step_us"], "floor_step_us_1_iteration": f1["floor_step_us"],
                                  "loop_step_us": full["instr_loop_us"],
                                  "loads": [st["load_start"], st["load_end"], f1["load_start"], f1["load_end"]]})
        # length independence (this tree): the same 120 s (240 m of straight at 2 m/s) on a 0.3 km and the 10 km line
        short = straight_spec(tmp, 300.0)
        c_short = run_case(ROOT, "after", name="0.3 km straight, 120 s @ 2 m/s", scenario="hilly-10km-v1",
                           pipeline=str(short), max_time_s=120.0, no_sensors=True)
        c_long = run_case(ROOT, "after", name="10 km hilly head, 120 s @ 2 m/s", scenario="hilly-10km-v1",
                          max_time_s=120.0, no_sensors=True)
    ab_rows = []
    if a.before and not a.no_ab:
        # the change itself: both trees' Twin in one process, alternating in 250-step blocks (benchmarks/ab_twin.py),
        # so that the host's swings between processes (+-25 % on this shared 2-core guest) hit both alike
        for case in cases:
            common = {"T": case.get("max_time_s") or 0, "scenario": case["scenario"]}
            if case.get("profile"):
                common["v"] = case["profile"][0][1]
            ab_rows.append(dict(case=case["name"], **in_process_ab(common, a.before)))
    sweep = [] if a.quick else dt_sweep()
    var_rows = []
    if a.variants:
        with tempfile.TemporaryDirectory() as vtmp:
            var_rows = variants(Path(vtmp))
    ratio = c_long["cpu_physics_s"] / c_short["cpu_physics_s"]      # same simulated duration
    table = summarize(rows)
    _print(table)
    print(f"\ntime per simulated second, 10 km / 0.3 km (same local pipe, CPU time): {ratio:.3f}")
    for b in breakdown:
        print(f"where the time goes, {b['case']}: loop {b['loop_step_us']:.0f} us/step = pybullet step "
              f"{b['floor_step_us']:.0f} (of which {b['floor_step_us'] - b['floor_step_us_1_iteration']:.0f} us solver "
              f"iterations 2..{b['solver_iterations_cap']}: {b['solver_iterations_mean']:.1f} used on average, at the cap "
              f"in {100 * b['solver_frac_at_cap']:.0f} % of steps, median residual left {b['solver_residual_median']:.1e}; "
              f"{b['floor_step_us_1_iteration']:.0f} us collision + dynamics + one sweep) + "
              f"{b['loop_step_us'] - b['floor_step_us']:.0f} us Python and the other pybullet calls")
    for r in ab_rows:
        print(f"in-process A/B, {r['case']}: loop after/before {r['loop_ratio']:.3f}, pybullet step {r['floor_ratio']:.3f} "
              f"(loop before {r['loop_us_before']:.1f}, after {r['loop_us_after']:.1f} us per step; raw record "
              f"{'bit-identical' if r['raw_identical'] else 'DIFFERS'}; load {r['load'][0]:.2f}-{r['load'][1]:.2f})")
    if truth_cmp:
        print("truth before/after (yang2012-track-v1 @ 1 m/s): " + json.dumps(truth_cmp))
    if sweep:
        _print_sweep(sweep)
    if var_rows:
        _print_variants(var_rows)
    print(f"target: RTF >= 20 (physics loop) and >= 15 (whole command) on an idle machine of this kind; "
          f"load now {os.getloadavg()[0]:.2f} (1-min, 2 cores shared)")
    stat_end = _proc_stat()
    steal = (stat_end[1] - stat_start[1]) / max(1, stat_end[0] - stat_start[0])
    print(f"/proc/stat steal over the whole benchmark: {100 * steal:.2f} % of all CPU time")
    write_json_atomic(RESULTS, {"machine": mach, "steal_frac_bench": steal, "summary": table, "runs": rows, "truth_before_after": truth_cmp, "breakdown": breakdown, "variants": var_rows,
                                "ab_in_process": ab_rows,
                                "length_cases": [c_short, c_long], "length_ratio_10km_over_0p3km": ratio,
                                "dt_sweep": sweep, "quick": a.quick, "before_tree": str(a.before) if a.before else None,
                                "loadavg_1min_end": os.getloadavg()[0], "bench_wall_s": time.time() - t0})
    print(f"wrote {RESULTS}")
    return 0


def summarize(rows) -> list[dict]:
    """One row per (case, tree): the simulate run and the floor run merged."""
    out = {}
    for r in rows:
        key = (r["case"], r["tree"])
        d = out.setdefault(key, {"case": r["case"], "tree": r["tree"], "loads": []})
        d["loads"] += [r["load_start"], r["load_end"]]
        d["steal_max"] = max(d.get("steal_max", 0.0), r.get("steal_frac", 0.0))
        if "floor_rtf" in r:
            d.update(floor_rtf=r["floor_rtf"], floor_step_us=r["floor_step_us"], frac_floor=r["frac_floor"],
                     floor_static_us=r["floor_static_us"])
        else:
            d.update({k: r[k] for k in ("sim_time_s", "status", "final_arclength_m", "rtf_physics", "rtf_physics_cpu",
                                        "us_per_step", "us_per_step_cpu", "rtf_simulate", "rtf_command",
                                        "setup_s", "wall_physics_s", "truth_s", "sensors_s", "files_s",
                                        "wall_simulate_s", "process_wall_s", "peak_rss_mb")})
    res = list(out.values())
    for d in res:
        d["load_max"] = max(d.pop("loads"))
        if "floor_rtf" in d and "rtf_physics" in d:
            d["rtf_over_floor"] = d["rtf_physics"] / d["floor_rtf"]     # across the two processes
        base = out.get((d["case"], "before"))
        if d["tree"] == "after" and base is not None and "rtf_physics" in base:
            d["speedup_physics"] = d["rtf_physics"] / base["rtf_physics"]
            d["speedup_physics_cpu"] = d["rtf_physics_cpu"] / base["rtf_physics_cpu"]
            d["speedup_command"] = d["rtf_command"] / base["rtf_command"]
    return res


VARIANTS = {"default": {}, "20 solver iterations": {"solver_iterations": 20},
            "friction pyramid": {"cone_friction": 0},
            "friction pyramid + 20 iterations": {"cone_friction": 0, "solver_iterations": 20}}


def variants(tmp: Path) -> list[dict]:
    """Settings that cost less per step, against the default, in this tree: yang2012-track-v1 @ 1 m/s (loop RTF
    and floor, interleaved per variant; truth against the default's), and the odometer on bends-v1 (the worst
    straight of the full 3 m/s run, the 45 deg straight at 0.5 m/s: the odometer Must-show cases of dt_sweep)."""
    out = []
    case = dict(name="yang2012-track-v1 @ 1 m/s", scenario="yang2012-track-v1", profile=[[0.0, 1.0]])
    for name, tw in VARIANTS.items():
        r = run_case(ROOT, "after", twin=tw, save_truth=str(tmp / f"truth_variant_{len(out)}.parquet"), **case)
        fl = run_case(ROOT, "after", twin=tw, floor=True, **case)
        w3 = run_case(name=f"bends-v1 @ 3 m/s {name}", scenario="bends-v1-3mps-v1", wheel_check=True,
                      no_sensors=True, twin=tw)
        w05 = run_case(name=f"bends-v1 45deg straight @ 0.5 {name}", scenario="bends-v1-0p5mps-v1",
                       wheel_check=True, max_time_s=32.0, twin=dict({"start_s_m": 163.0}, **tw), static_s=0.5,
                       no_sensors=True)
        d = {"variant": name, "twin": tw, "rtf_physics": r["rtf_physics"], "rtf_command": r["rtf_command"],
             "us_per_step": r["us_per_step"], "floor_step_us": fl["floor_step_us"], "floor_rtf": fl["floor_rtf"],
             "final_arclength_m": r["final_arclength_m"], "wheel_err_bends_3mps": w3["wheel_straight_worst_err"],
             "wheel_err_45deg_0p5mps": w05["wheel_straight_worst_err"], "status_bends_3mps": w3["status"],
             "loads": [x[k] for x in (r, fl, w3, w05) for k in ("load_start", "load_end")],
             "steal_max": max(x.get("steal_frac", 0.0) for x in (r, fl, w3, w05))}
        if out:
            d["truth_vs_default"] = compare_truth(tmp / "truth_variant_0.parquet",
                                                  tmp / f"truth_variant_{len(out)}.parquet")
        out.append(d)
    base = out[0]
    for d in out:
        d["speedup_physics"] = d["rtf_physics"] / base["rtf_physics"]
        d["floor_ratio"] = d["floor_step_us"] / base["floor_step_us"]
    return out


def _print_variants(rows) -> None:
    print(f"\n{'variant (this tree)':34s} {'RTF':>5s} {'x':>5s} {'floor':>6s} {'xfl':>5s} {'s_end':>9s} {'d_end':>7s} "
          f"{'pos>1cm':>7s} {'maxpos':>7s} {'maxatt':>7s} {'odo 3':>6s} {'odo .5':>6s} {'load':>5s}")
    for d in rows:
        tc = d.get("truth_vs_default") or {}
        print(f"{d['variant'][:34]:34s} {d['rtf_physics']:5.1f} {d['speedup_physics']:5.2f} {d['floor_rtf']:6.1f} "
              f"{1 / d['floor_ratio']:5.2f} {d['final_arclength_m']:9.3f} "
              f"{d['final_arclength_m'] - rows[0]['final_arclength_m']:+7.3f} "
              f"{100 * tc.get('frac_samples_pos_over_1cm', 0.0):6.1f}% {tc.get('max_pos_diff_m', 0.0):7.3f} "
              f"{tc.get('max_att_diff_deg', 0.0):7.3f} {100 * d['wheel_err_bends_3mps']:5.2f}% "
              f"{100 * d['wheel_err_45deg_0p5mps']:5.2f}% {max(d['loads']):5.2f}")
    print("RTF/x = physics-loop RTF and its ratio to the default; floor/xfl = pybullet-only RTF and its ratio; d_end ="
          " final arclength - the default's [m]; pos>1cm, maxpos [m], maxatt [deg] = truth against the default's;"
          " odo = worst odometer error on the bends-v1 straights (3 m/s full run; 45 deg straight at 0.5 m/s)")


def dt_sweep() -> list[dict]:
    """Physics step vs cost and odometer accuracy: full bends-v1 at 3 m/s, and its 45 deg straight at 0.5 m/s."""
    out = []
    for dt in (1 / 240, 1 / 360, 1 / 500):
        out.append(run_case(name=f"bends-v1 @ 3 m/s, dt=1/{round(1 / dt)}", scenario="bends-v1-3mps-v1",
                            physics_dt_s=dt, wheel_check=True, no_sensors=True))
        out.append(run_case(name=f"bends-v1 45deg straight @ 0.5, dt=1/{round(1 / dt)}",
                            scenario="bends-v1-0p5mps-v1", physics_dt_s=dt, wheel_check=True, max_time_s=32.0,
                            twin={"start_s_m": 163.0}, static_s=0.5, no_sensors=True))
    return out


def _print(table) -> None:
    hdr = (f"{'case':34s} {'tree':>6s} {'sim s':>6s} {'floor':>6s} {'loop':>6s} {'cpu':>6s} {'frac':>5s} "
           f"{'us/st':>6s} {'fl us':>6s} {'simul':>6s} {'cmd':>6s} {'truth':>6s} {'sens':>6s} {'files':>6s} "
           f"{'x phys':>6s} {'x cmd':>6s} {'load':>5s} {'steal':>5s}")
    print(hdr)
    print("-" * len(hdr))
    for d in table:
        g = d.get
        print(f"{d['case'][:34]:34s} {d['tree']:>6s} {g('sim_time_s', 0):6.0f} {g('floor_rtf', 0):6.1f} "
              f"{g('rtf_physics', 0):6.1f} {g('rtf_physics_cpu', 0):6.1f} {g('frac_floor', 0):5.2f} "
              f"{g('us_per_step', 0):6.0f} {g('floor_step_us', 0):6.0f} {g('rtf_simulate', 0):6.1f} "
              f"{g('rtf_command', 0):6.1f} {g('truth_s', 0):6.1f} {g('sensors_s', 0):6.1f} {g('files_s', 0):6.1f} "
              f"{g('speedup_physics', float('nan')):6.2f} {g('speedup_command', float('nan')):6.2f} "
              f"{d['load_max']:5.2f} {100 * d.get('steal_max', 0.0):4.1f}%")
    print("floor = RTF of the twin's own stepSimulation calls alone (same world, same trajectory); loop/cpu = RTF of"
          " Twin.run per wall/CPU s; frac = step time / loop time (one process); us/st, fl us = wall us per step of"
          " the loop / of stepSimulation; simul = RTF of simulate_scenario (physics + truth + sensors + files),"
          " cmd = per wall s of the whole process; truth/sens/files in s; x = after/before RTF; load = max 1-min"
          " load average seen during the case; steal = max /proc/stat steal share during the case")


def _print_sweep(sweep) -> None:
    print(f"\n{'sweep case':48s} {'status':>8s} {'RTF':>6s} {'us/step':>8s} {'wheel err':>9s}")
    for c in sweep:
        print(f"{c['case']:48s} {c['status']:>8s} {c['rtf_physics']:6.1f} {c['us_per_step']:8.0f} "
              f"{100 * c.get('wheel_straight_worst_err', float('nan')):8.2f}%")


if __name__ == "__main__":
    raise SystemExit(main())
