"""In-process interleaved A/B of twin settings: K twins in one process stepped alternately in blocks of N steps
(threads with a turnstile, one runs at a time), so that the shared host's load drift hits all of them alike.

    python benchmarks/ab_twin.py '{"T": 110, "v": 1.0}' '{"twin": {"contact_processing_threshold_m": 0}}' '{}'
    python benchmarks/ab_twin.py '{"T": 300, "scenario": "hilly-10km-v1"}' '{"twin": {...}}' '{"pipeline": "DIR"}'

First argument: the common case (scenario, T = max simulated s (0 = whole line), v = constant speed override,
N = block length); then one JSON object per variant ("twin": TwinConfig overrides, "pipeline": a built pipeline
folder). Prints per variant the pybullet step time (floor) and the loop time per step, both as ratios to the
first variant, and the raw record's differences to the first (positions, attitude, first differing step, wheel
angle at the end, bit identity). "tree": a checkout of other code (its twin package: Twin, pipeline), e.g.

    python benchmarks/ab_twin.py '{"T": 110, "v": 1.0}' '{"tree": "/tmp/pigtwin-base6e"}' '{}'    # base vs this code
 Used for issue 19 (benchmarks/results/twin_ab.json holds the runs quoted)."""
import sys, time, json, os, threading
from dataclasses import replace
sys.path.insert(0, os.environ.get("ROOT", os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
import numpy as np
from scenarios.spec import resolve_scenario
from twin.run import open_pipeline
import twin.world as W
import pybullet as p
base = json.loads(sys.argv[1]); vars_ = [json.loads(x) for x in sys.argv[2:]]
N = base.get("N", 250)
orig_step = p.stepSimulation
pc = time.perf_counter

def _tree_twin(tree, tag):
    """The twin package of another checkout (e.g. a worktree of the base commit) as package ``tag``: its
    relative imports resolve inside it (world, pipeline, run of that tree), absolute ones to this tree."""
    import importlib.util
    pkg = os.path.join(tree, "twin")
    spec = importlib.util.spec_from_file_location(tag, os.path.join(pkg, "__init__.py"),
                                                  submodule_search_locations=[pkg])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[tag] = mod
    spec.loader.exec_module(mod)
    return importlib.import_module(tag + ".world"), importlib.import_module(tag + ".run")

def make(var, i=0):
    a = dict(base, **var)
    world, run_mod = W, None
    if a.get("tree"):                      # code A/B: the Twin and pipeline of that checkout
        world, run_mod = _tree_twin(a["tree"], f"twin_tree{i}")
    sc = resolve_scenario(a.get("scenario", "yang2012-track-v1"))
    if a.get("v"):
        sc = replace(sc, drive=replace(sc.drive, profile=((0.0, a["v"]),)))
    sc = replace(sc, twin=replace(sc.twin, max_time_s=a.get("T", 60.0), **a.get("twin", {})))
    if a.get("pipeline"):
        sc = replace(sc, pipeline=a["pipeline"])
    pipe = (run_mod.open_pipeline if run_mod else open_pipeline)(sc.pipeline)
    tw = world.Twin(pipe.cl, pipe.sections, sc.pig, sc.twin, sc.drive, sc.seed, pipe.bore_inscribed_m)
    return tw, pipe

twins = [make(v, i) for i, v in enumerate(vars_)]
cid = {tw.c: i for i, (tw, _) in enumerate(twins)}
K = len(twins)
floor = [0.0] * K; steps = [0] * K; loop = [0.0] * K
cv = threading.Condition(); state = {"turn": 0, "done": set()}
t_res = [0.0] * K
def nxt(i):
    j = (i + 1) % K
    while j in state["done"] and j != i:
        j = (j + 1) % K
    return j
def step(c):
    i = cid[c]
    t = pc(); orig_step(c); floor[i] += pc() - t; steps[i] += 1
    if steps[i] % N == 0:
        loop[i] += pc() - t_res[i]
        with cv:
            state["turn"] = nxt(i); cv.notify_all()
            cv.wait_for(lambda: state["turn"] == i)
        t_res[i] = pc()
p.stepSimulation = step
results = [None] * K
def worker(i):
    with cv:
        cv.wait_for(lambda: state["turn"] == i)
    t_res[i] = pc()
    results[i] = twins[i][0].run()
    loop[i] += pc() - t_res[i]
    with cv:
        state["done"].add(i); state["turn"] = nxt(i); cv.notify_all()
ths = [threading.Thread(target=worker, args=(i,)) for i in range(K)]
def stat():
    v = [int(x) for x in open("/proc/stat").readline().split()[1:]]
    return sum(v[:8]), v[7]
s0 = stat(); l0 = os.getloadavg()[0]
for t in ths: t.start()
for t in ths: t.join()
s1 = stat()
out = []
for i, (tw, pipe) in enumerate(twins):
    tw.close()
    r = results[i]
    out.append(dict(var=vars_[i], steps=r.steps, floor_us=round(1e6 * floor[i] / steps[i], 2),
                    loop_us=round(1e6 * loop[i] / steps[i], 2), status=r.status))
    if base.get("save"):
        np.save(f"{base['save']}_{i}.npy", r.raw)
for o in out:
    o["floor_ratio"] = round(o["floor_us"] / out[0]["floor_us"], 4); o["loop_ratio"] = round(o["loop_us"] / out[0]["loop_us"], 4)
    print(json.dumps(o))
from navcore.rotations import quat_conj, quat_multiply
for i in range(1, K):
    a, b = results[0].raw, results[i].raw
    n = min(len(a), len(b))
    dp = np.linalg.norm(a[:n, 1:4] - b[:n, 1:4], axis=1)
    dq = quat_multiply(quat_conj(a[:n, 4:8]), b[:n, 4:8])
    ang = np.degrees(2 * np.arctan2(np.linalg.norm(dq[:, :3], axis=1), np.abs(dq[:, 3])))
    first = int(np.argmax(np.any(a[:n] != b[:n], axis=1))) if not np.array_equal(a[:n], b[:n]) else -1
    print(i, vars_[i], "pos diff max %.5f" % dp.max(), "att diff max %.4f deg" % ang.max(), "first differing step", first,
          "wheel angle end diff %.5f rad" % (a[n-1, 9] - b[n-1, 9]), "identical", bool(n == len(a) == len(b) and np.array_equal(a, b)))
print("load", l0, os.getloadavg()[0], "steal", (s1[1] - s0[1]) / max(1, s1[0] - s0[0]))
