"""Derivative-free tuning of the filter's noise model (CMA-ES, the ``cma`` package) on the
``pigtwin/NoiseTuning-v0`` environment, and held-out evaluation.

The optimiser searches the environment's action space (log-scale multipliers of a start noise
model, [-1, 1]^d, CMA-ES with box bounds) for ONE constant action. The objective of an action is
minus the mean per-step reward over a fixed list of training runs (each run an episode, every step
with the same action); with whole-run episodes (the default of ``pigtwin tune``) that is the mean
over runs of ln(horizontal RMS error [m]) plus the environment's consistency penalty, i.e. the
geometric mean of the training errors. The start point (action 0) is evaluated first and counts in
the budget; the result is the best action seen (never worse than the start on the training runs).

Budget = number of objective evaluations; one evaluation runs the estimator once per training
run, so wall time ~ budget x training runs x (one estimator run).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["TuneResult", "run_episode", "episode_cost", "objective", "tune", "evaluate_noise", "heldout_table", "imu_range_check",
           "heldout_aggregates", "SATURATION_FRAC", "SATURATION_RULE"]

# Held-out validity rule (a fixed rule on the LOGS only, never on the estimator's results): a run
# is invalid for its IMU when any gyro or accelerometer axis of the logged imu table has a sample AT
# ITS RANGE LIMIT: |x| >= SATURATION_FRAC x range (the true sensor model's range, meta.json
# sensor_model.imu.gyro.range_deg_s / accel.range_g) and exactly equal to the previous sample of
# that axis (a clipped output is held constant; noise makes unclipped samples differ). The margin
# covers the logger's static zero-offset removal (seed eq. 32: the clipped +-range is logged shifted
# by minus the turn-on bias, 0.5 deg/s / 10 mg 1-sigma on the seed's IMU); the "held" condition
# keeps a true rate that peaks just under the range (gym-bends-1mps-v1: 147.6 of 150 deg/s) valid.
SATURATION_FRAC = 0.95
SATURATION_RULE = ("invalid for the sensor: a logged gyro or accelerometer sample at its range limit, i.e. "
                   f"|x| >= {SATURATION_FRAC:g} x range (meta.json sensor_model.imu) and held (equal to the "
                   "previous sample of the axis)")


@dataclass(frozen=True)
class TuneResult:
    noise: object                 # estimator.config.NoiseModel (tuned)
    start_noise: object
    action: tuple                 # best action (multiplier exponents / log10_range)
    objective: float              # best objective (training)
    start_objective: float
    n_evals: int
    wall_s: float
    history: tuple = field(default=())   # per evaluation: {eval, generation, objective, best}


def run_episode(env, source: int, index: int, action_fn, options=None) -> tuple[list, list]:
    """(rewards, infos) of one episode on run (source, index); ``action_fn(observation)`` gives each
    step's action; ``options``: further ``reset`` options (``noise``, ``gates``)."""
    obs, _ = env.reset(options={"source": source, "index": index, **(options or {})})
    rewards, infos = [], []
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(action_fn(obs))
        rewards.append(r)
        infos.append(info)
        done = term or trunc
    return rewards, infos


def episode_cost(env, action, source: int, index: int) -> tuple[float, list]:
    """-mean reward of one episode on run (source, index) with a constant action; and the step infos."""
    rewards, infos = run_episode(env, source, index, lambda _o: action)
    return -float(np.mean(rewards)), infos


def objective(env, action, runs) -> float:
    """Mean episode cost over ``runs`` = [(source, index), ...]."""
    return float(np.mean([episode_cost(env, action, s, i)[0] for s, i in runs]))


def tune(env, runs, budget: int, *, sigma0: float = 0.3, popsize: int | None = None, seed: int = 1,
         log=print) -> TuneResult:
    """CMA-ES over the constant action of ``env`` (a NoiseTuningEnv) on the training ``runs``."""
    import cma

    from scenarios.gym_env import noise_from_action

    if budget < 1:
        raise ValueError("budget must be >= 1")
    d = env.action_space.shape[0]
    t0 = time.perf_counter()
    x0 = np.zeros(d)
    f0 = objective(env, x0, runs)
    best_x, best_f = x0.copy(), f0
    hist = [{"eval": 1, "generation": 0, "objective": f0, "best": f0}]
    log(f"tune: start objective {f0:.4f} (exp = {math.exp(f0):.3f} m: the geometric-mean horizontal RMS times the "
        f"penalties' factor, on "
        f"{len(runs)} training run(s)); budget {budget} evaluations")
    n = 1
    if budget > 1:
        opts = {"bounds": [-1.0, 1.0], "seed": int(seed), "verbose": -9, "maxfevals": budget - 1}
        if popsize:
            opts["popsize"] = int(popsize)
        es = cma.CMAEvolutionStrategy(x0, float(sigma0), opts)
        gen = 0
        while not es.stop() and n < budget:
            gen += 1
            X = es.ask()
            X = X[:budget - n]
            F = []
            for x in X:
                f = objective(env, np.asarray(x), runs)
                if not math.isfinite(f):
                    f = 1e6
                F.append(f)
                n += 1
                if f < best_f:
                    best_f, best_x = f, np.asarray(x, float).copy()
                hist.append({"eval": n, "generation": gen, "objective": f, "best": best_f})
            if len(X) == es.popsize:
                es.tell(X, F)
            log(f"tune: generation {gen:3d}  evals {n:4d}/{budget}  gen best {min(F):.4f}  best {best_f:.4f} "
                f"(exp {math.exp(best_f):.3f} m)  {time.perf_counter() - t0:6.1f} s")
            if len(X) < es.popsize:
                break
    base = env.base_noise(env.get_run(*runs[0]))
    return TuneResult(noise=noise_from_action(base, best_x, env.params, env.log10_range), start_noise=base,
                      action=tuple(float(v) for v in best_x), objective=best_f, start_objective=f0, n_evals=n,
                      wall_s=time.perf_counter() - t0, history=tuple(hist))


def evaluate_noise(env, noise, runs) -> list[dict]:
    """Per-run errors of a fixed noise model (an episode with ``reset(options={"noise": ...})``).

    ``noise``: a NoiseModel, or ``"matched"`` (each run's own matched model, scenarios.matched)."""
    from scenarios.matched import matched_noise_from_meta

    rows = []
    for s, i in runs:
        run = env.get_run(s, i)
        nm = matched_noise_from_meta(run.logs.meta, update_rate_hz=env.cfg.update_rate_hz) \
            if isinstance(noise, str) and noise == "matched" else noise
        zero = np.zeros(env.action_space.shape, np.float32)
        rewards, infos = run_episode(env, s, i, lambda _o: zero, {"noise": nm})
        e2 = [x["horizontal_rms_m"] ** 2 for x in infos]
        rows.append({"run": list(run.label), "horizontal_rms_m": float(math.sqrt(np.mean(e2))) if len(infos) > 1
                     else infos[-1]["horizontal_rms_m"], "horizontal_max_m": max(x["horizontal_max_m"] for x in infos),
                     "nis": infos[-1]["nis"], "cost": -float(np.mean(rewards))})
    return rows


def imu_range_check(logs, frac: float = SATURATION_FRAC) -> dict:
    """Samples of the logged gyro / accelerometer at the true sensor's range limit (the validity rule above).

    ``logs``: estimator.io.Logs (``imu`` table and ``meta``). Returns ``{"valid", "gyro_at_limit",
    "accel_at_limit", "gyro_range_radps", "accel_range_mps2", "max_abs_gyro_radps", "max_abs_accel_mps2"}``;
    without a true sensor model in the meta (a real log) the check cannot be made and ``valid`` is None."""
    imu_m = ((logs.meta or {}).get("sensor_model") or {}).get("imu") or {}
    out = {"valid": None}
    for kind, key, unit, col in (("gyro", "range_deg_s", math.pi / 180.0, "gyro_{}_radps"),
                                 ("accel", "range_g", 9.80665, "accel_{}_mps2")):
        rng = (imu_m.get(kind) or {}).get(key)
        cols = [col.format(a) for a in "xyz"]
        if rng is None or not all(c in logs.imu for c in cols):
            return {"valid": None}
        x = np.stack([np.asarray(logs.imu[c], float) for c in cols], 1)
        lim = float(rng) * unit
        at = np.abs(x[1:]) >= frac * lim
        held = x[1:] == x[:-1]
        name = "gyro_range_radps" if kind == "gyro" else "accel_range_mps2"
        out.update({f"{kind}_at_limit": int(np.count_nonzero(at & held)), name: lim,
                    f"max_abs_{kind}_{'radps' if kind == 'gyro' else 'mps2'}": float(np.abs(x).max())})
    out["valid"] = out["gyro_at_limit"] == 0 and out["accel_at_limit"] == 0
    return out


def _gmean(x):
    return float(np.exp(np.mean(np.log(x)))) if len(x) else float("nan")


def heldout_aggregates(results: dict, valid=None) -> dict:
    """Per configuration: geometric mean and median over ALL held-out runs, arithmetic mean over the
    runs valid for the sensor (``valid[k]`` not False) and over all runs. ``valid``: one flag per run."""
    out = {}
    for n, rows in results.items():
        e = np.array([r["horizontal_rms_m"] for r in rows], float)
        ok = np.array([v is not False for v in (valid or [None] * len(e))], bool)
        out[n] = {"geometric_mean_m": _gmean(e), "median_m": float(np.median(e)),
                  "mean_valid_m": float(np.mean(e[ok])) if ok.any() else float("nan"),
                  "mean_all_m": float(np.mean(e)), "n_runs": int(len(e)), "n_valid": int(ok.sum())}
    return out


def heldout_table(results: dict, valid=None) -> str:
    """Markdown table: one row per held-out run (invalid runs marked), one column per configuration,
    then median and geometric mean (all runs) and the arithmetic mean (valid runs; all runs)."""
    names = list(results)
    runs = [tuple(r["run"]) for r in results[names[0]]]
    valid = list(valid) if valid is not None else [None] * len(runs)
    lines = ["| held-out run | " + " | ".join(f"{n} RMS [m]" for n in names) + " |",
             "|---|" + "---:|" * len(names)]
    for k, run in enumerate(runs):
        mark = " (invalid: IMU at range limit)" if valid[k] is False else ""
        lines.append(f"| {run[0]} #{run[1]}{mark} | " + " | ".join(f"{results[n][k]['horizontal_rms_m']:.3f}"
                                                                 for n in names) + " |")
    agg = heldout_aggregates(results, valid)
    n_inv = sum(v is False for v in valid)
    rows = [("median", "median_m", True), ("geometric mean", "geometric_mean_m", True)]
    if n_inv:
        rows += [(f"mean (valid runs, {len(runs) - n_inv} of {len(runs)})", "mean_valid_m", False),
                 ("mean (all runs)", "mean_all_m", False)]
    else:
        rows += [("mean", "mean_all_m", False)]
    for label, key, bold in rows:
        b = "**" if bold else ""
        lines.append(f"| {b}{label}{b} | " + " | ".join(f"{b}{agg[n][key]:.3f}{b}" for n in names) + " |")
    return "\n".join(lines)
