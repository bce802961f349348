"""The noise-tuning study of issue 18: tuned vs the best hand-made noise file, on lines never seen.

``pigtwin tune --study tune-handmade-v1 --out DIR`` runs it. A study file
(``scenarios/studies/<id>.yaml``, versioned, never edited once released) fixes everything that
decides the result before any held-out number is seen: IMU grades and their hand-made noise files,
training and held-out runs, estimator configurations, the tuner's settings, the adaptive policy's
settings and the criterion. Per estimator configuration and grade the study

1. tunes (CMA-ES, ``scenarios.tune.tune``) ONE noise model + gates on the training runs, starting at
   the hand-made file (action 0), with the objective ``mean over runs of ln(horizontal RMS) + the
   innovation penalty + consistency_weight x (ln(c / hi)+ + ln(lo / c)+)``, c a run's err/sigma RMS
   (``gym_env.horizontal_consistency``) and [lo, hi] the study's training band: tuning may not buy
   accuracy with overconfidence (or with sigmas so large they say nothing);
2. evaluates the hand-made and the tuned model on the held-out runs (whole-run forward filter, the
   ``pigtwin estimate`` default);
3. for the adaptive configuration, trains a PPO policy (stable-baselines3, optional extra ``rl``) on
   the per-segment environment whose action 0 is the tuned model, and evaluates it and the tuned
   model with the same segmentation on the same held-out runs.

Criterion (study file ``criterion``), over all held-out runs of both grades pooled: the geometric
mean of the per-run horizontal RMS error, tuned / hand-made <= ``geometric_mean_ratio_max``; tuned
better on >= ``better_fraction_min`` of the runs; tuned err/sigma RMS pooled over the epochs of the
runs valid for their IMU (``scenarios.tune.SATURATION_RULE``, from the logs only) inside
``consistency_band``. The adaptive policy is judged by the same three numbers against the tuned
model.

Outputs in DIR: ``tuned-<estimator>-<grade>.yaml`` (noise file with an ``estimator:`` gate section,
read by ``pigtwin estimate --noise``), ``report.json``, ``report.md``, ``heldout.png``; stage
results under ``DIR/stages/`` make an interrupted study resume where it stopped (a stage is reused
only when the study file's sha256 matches).
"""
from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from navcore.errors import InputError

__all__ = ["Study", "load_study", "study_ids", "run_study", "compare", "STUDIES", "NOISE_DIR"]

STUDIES = Path(__file__).resolve().parent / "studies"
NOISE_DIR = Path(__file__).resolve().parent / "noise"


@dataclass(frozen=True)
class Study:
    id: str
    path: Path
    sha256: str
    spec: dict

    @property
    def grades(self) -> list:
        return list(self.spec["grades"])

    def handmade_path(self, grade: dict) -> Path:
        h = str(grade["handmade"])
        p = Path(h)
        return p if p.suffix in (".yaml", ".yml", ".json") and p.is_file() else NOISE_DIR / f"{h}.yaml"

    def runs(self, which: str, grade: dict) -> list:
        """[(source reference with the grade's IMU override, index), ...] of 'train' or 'holdout'."""
        out = []
        for item in self.spec[which]:
            ref = str(item["source"])
            if grade.get("imu"):
                ref = f"{ref}[imu={grade['imu']}]"
            out += [(ref, int(i)) for i in item["indices"]]
        return out


def study_ids() -> list:
    return sorted(p.stem for p in STUDIES.glob("*.yaml"))


_KEYS = {"study", "description", "grades", "train", "holdout", "family_seed", "estimators", "tune", "adaptive",
         "criterion"}


def load_study(ref) -> Study:
    """A study by id (``scenarios/studies/<id>.yaml``) or path; checked before any work starts."""
    from navcore.yamlio import read_yaml_file

    p = Path(str(ref))
    if not (p.suffix in (".yaml", ".yml") and p.is_file()):
        p = STUDIES / f"{ref}.yaml"
        if not p.is_file():
            raise InputError(f"unknown study {ref!r} (known: {', '.join(study_ids())})", field="--study")
    d = read_yaml_file(p, "study file")
    if not isinstance(d, dict):
        raise InputError("expected a mapping", path=p)
    missing = sorted(_KEYS - {"description", "family_seed", "adaptive"} - set(d))
    if missing:
        raise InputError(f"missing key(s): {', '.join(missing)}", path=p, field=missing[0])
    for k in d:
        if k not in _KEYS:
            raise InputError(f"unknown key (expected one of: {', '.join(sorted(_KEYS))})", path=p, field=k)
    for i, g in enumerate(d["grades"]):
        if not isinstance(g, dict) or "name" not in g or "handmade" not in g:
            raise InputError("expected {name, imu, handmade}", path=p, field=f"grades[{i}]")
    for which in ("train", "holdout"):
        for i, item in enumerate(d[which]):
            if not isinstance(item, dict) or "source" not in item or not item.get("indices"):
                raise InputError("expected {source, indices}", path=p, field=f"{which}[{i}]")
    if d.get("adaptive") and d["adaptive"].get("estimator") not in d["estimators"]:
        raise InputError("must name one of the study's estimators", path=p, field="adaptive.estimator")
    st = Study(str(d["study"]), p, hashlib.sha256(p.read_bytes()).hexdigest(), d)
    for g in st.grades:
        hp = st.handmade_path(g)
        if not hp.is_file():
            raise InputError("hand-made noise file not found", path=hp, field=f"grades.{g['name']}.handmade")
    from scenarios.runs import resolve_sources
    for g in st.grades:
        for which in ("train", "holdout"):
            resolve_sources(sorted({r for r, _ in st.runs(which, g)}), int(d.get("family_seed", 1)))
    return st


# ----------------------------------------------------------------------------- evaluation
def _env(study, grade, which, est, base_noise, *, params=None, log10_range=2.0, segment_s=None, band=None,
         weight=2.0, gates=None, cache_dir=None):
    from scenarios.gym_env import NoiseTuningEnv

    runs = study.runs(which, grade)
    refs = list(dict.fromkeys(r for r, _ in runs))
    seeds = sorted({i for _, i in runs})
    env = NoiseTuningEnv(scenarios=refs, seeds=seeds, segment_s=segment_s, base_noise=base_noise,
                         estimator={**est, **(gates or {})}, family_seed=int(study.spec.get("family_seed", 1)),
                         log10_range=log10_range, consistency_band=band, consistency_weight=weight, cache_dir=cache_dir,
                         **({"params": params} if params is not None else {}))
    return env, [(refs.index(r), i) for r, i in runs]


def _episode(env, src, idx, action_fn, options=None):
    """One episode's row: horizontal RMS and err/sigma over its segments (weighted by their epochs)."""
    from scenarios.tune import run_episode

    _, infos = run_episode(env, src, idx, action_fn, options)
    n = np.array([max(x.get("n_epochs", 0), 0) for x in infos], float)
    rms = np.array([x["horizontal_rms_m"] for x in infos], float)
    cons = np.array([x["consistency"] for x in infos], float)
    w = n if n.sum() > 0 else np.ones_like(n)
    ok = np.isfinite(cons)
    return {"run": list(env.get_run(src, idx).label),
            "horizontal_rms_m": float(np.sqrt(np.sum(w * rms ** 2) / np.sum(w))),
            "horizontal_max_m": float(max(x["horizontal_max_m"] for x in infos)),
            "consistency": float(np.sqrt(np.sum(w[ok] * cons[ok] ** 2) / np.sum(w[ok]))) if ok.any() else float("nan"),
            "n_epochs": int(n.sum()), "diverged": bool(any(x["diverged"] for x in infos)), "nis": infos[-1]["nis"]}


def evaluate_fixed(env, runs, noise, gates=None) -> list:
    zero = np.zeros(env.action_space.shape, np.float32)
    return [_episode(env, s, i, lambda _o: zero, {"noise": noise, "gates": gates or {}}) for s, i in runs]


def compare(base_rows, new_rows, valid, criterion) -> dict:
    """The criterion's three numbers for ``new`` against ``base`` (same runs, same order)."""
    b = np.array([r["horizontal_rms_m"] for r in base_rows], float)
    n = np.array([r["horizontal_rms_m"] for r in new_rows], float)
    ratio = float(np.exp(np.mean(np.log(n)) - np.mean(np.log(b))))
    better = float(np.mean(n < b))
    ok = np.array([v is not False for v in valid], bool)
    c = np.array([r["consistency"] for r in new_rows], float)
    w = np.array([r["n_epochs"] for r in new_rows], float)
    m = ok & np.isfinite(c)
    cons = float(np.sqrt(np.sum(w[m] * c[m] ** 2) / np.sum(w[m]))) if m.any() else float("nan")
    m_all = np.isfinite(c)
    cons_all = float(np.sqrt(np.sum(w[m_all] * c[m_all] ** 2) / np.sum(w[m_all]))) if m_all.any() else float("nan")
    lo, hi = criterion["consistency_band"]
    holds = {"geometric_mean_ratio": ratio <= criterion["geometric_mean_ratio_max"],
             "better_fraction": better >= criterion["better_fraction_min"],
             "consistency": bool(lo <= cons <= hi)}
    return {"geometric_mean_ratio": ratio, "better_fraction": better, "n_runs": int(len(n)),
            "n_better": int(np.sum(n < b)), "consistency_valid_runs": cons, "consistency_all_runs": cons_all,
            "n_valid": int(ok.sum()), "holds": holds, "all_hold": bool(all(holds.values()))}


# ----------------------------------------------------------------------------- stages (resumable)
def _stage(out: Path, name: str, study: Study, fn, log, walls: dict):
    """The result of stage ``name``: computed by ``fn`` and saved, or reused from ``out/stages``; its wall
    time (when it was computed) goes to ``walls[name]`` for the report."""
    from navcore.schema import write_json_atomic

    p = out / "stages" / f"{name}.json"
    if p.is_file():
        try:
            d = json.loads(p.read_text())
            if d.get("study_sha256") == study.sha256:
                log(f"tune: stage {name}: reused ({p})")
                walls[name] = float(d.get("wall_s", float("nan")))
                return d["result"]
        except (OSError, ValueError):
            pass
    t0 = time.perf_counter()
    res = fn()
    walls[name] = time.perf_counter() - t0
    write_json_atomic(p, {"study_sha256": study.sha256, "wall_s": walls[name], "result": res})
    return res


def write_noise_file(path: Path, noise, gates: dict, header: str) -> None:
    import yaml

    from navcore.schema import write_text_atomic
    body = yaml.safe_dump({"noise": noise.to_dict(), "estimator": {k: float(v) for k, v in gates.items()}},
                          sort_keys=True)
    write_text_atomic(path, "".join(f"# {line}\n" for line in header.splitlines()) + body)


def _study_params(study, est: dict) -> tuple:
    """The parameters the study tunes for the estimator configuration ``est`` (gym_env.tunable_params)."""
    from scenarios.estimator_cfg import config_from_dict
    from scenarios.gym_env import tunable_params
    return tunable_params(config_from_dict(dict(est), where="estimator"),
                          gates=bool(study.spec["tune"].get("gates", True)))


def _tune_stage(study, grade, est_name, log, cache_dir=None):
    from estimator.config import NoiseModel
    from scenarios.gym_env import gates_from_action
    from scenarios.tune import tune

    tcfg = study.spec["tune"]
    est = study.spec["estimators"][est_name]
    hand = NoiseModel.from_file(study.handmade_path(grade))
    params = _study_params(study, est)
    env, runs = _env(study, grade, "train", est, hand, params=params, log10_range=float(tcfg["log10_range"]),
                     band=tuple(tcfg["consistency_band"]), weight=float(tcfg["consistency_weight"]), cache_dir=cache_dir)
    for s, i in runs:
        env.get_run(s, i)
    log(f"tune: [{est_name} / {grade['name']}] {len(runs)} training runs, {len(params)} parameters")
    res = tune(env, runs, int(tcfg["budget"]), sigma0=float(tcfg["sigma0"]), popsize=tcfg.get("popsize"),
               seed=int(tcfg["seed"]), log=log)
    gates = gates_from_action(env.cfg, res.action, params, env.log10_range)
    zero = np.zeros(len(params))
    train_hand = [_episode(env, s, i, lambda _o: zero) for s, i in runs]
    best = np.asarray(res.action)
    train_tuned = [_episode(env, s, i, lambda _o: best) for s, i in runs]
    return {"params": list(params), "action": list(res.action), "noise": res.noise.to_dict(), "gates": gates,
            "objective": res.objective, "start_objective": res.start_objective, "n_evals": res.n_evals,
            "wall_s": res.wall_s, "history": list(res.history), "train_handmade": train_hand,
            "train_tuned": train_tuned,
            "multipliers_vs_handmade": {p: (getattr(res.noise, p) / getattr(hand, p) if getattr(hand, p) else None)
                                        if p not in gates else gates[p] / float(getattr(env.cfg, p))
                                        for p in params}}


def _holdout_fixed_stage(study, grade, est_name, tuned, log, cache_dir=None):
    from estimator.config import NoiseModel
    from scenarios.tune import imu_range_check

    est = study.spec["estimators"][est_name]
    hand = NoiseModel.from_file(study.handmade_path(grade))
    env, runs = _env(study, grade, "holdout", est, hand, cache_dir=cache_dir)
    log(f"tune: [{est_name} / {grade['name']}] held-out evaluation on {len(runs)} runs (simulated on a cache miss)")
    t0 = time.perf_counter()
    rows_h = evaluate_fixed(env, runs, hand)
    rows_t = evaluate_fixed(env, runs, NoiseModel.from_dict(tuned["noise"]), tuned["gates"])
    valid = [imu_range_check(env.get_run(s, i).logs)["valid"] for s, i in runs]
    return {"handmade": rows_h, "tuned": rows_t, "valid": valid, "wall_s": time.perf_counter() - t0}


def _adaptive_stage(study, grade, tuned, log, cache_dir=None):
    """PPO on the per-segment environment around the tuned model; held-out: policy vs tuned, same segments."""
    import stable_baselines3 as sb3
    import torch

    from estimator.config import NoiseModel

    a = study.spec["adaptive"]
    est = study.spec["estimators"][a["estimator"]]
    tcfg = study.spec["tune"]
    torch.set_num_threads(1)
    base = NoiseModel.from_dict(tuned["noise"])
    params = _study_params(study, est)
    kw = dict(params=params, log10_range=float(a["log10_range"]), segment_s=float(a["segment_s"]),
              band=tuple(tcfg["consistency_band"]), weight=float(tcfg["consistency_weight"]), gates=tuned["gates"],
              cache_dir=cache_dir)
    env, _ = _env(study, grade, "train", est, base, **kw)
    env.reset(seed=int(a["seed"]))
    t0 = time.perf_counter()
    algo = getattr(sb3, a.get("algo", "PPO"))
    model = algo("MlpPolicy", env, seed=int(a["seed"]), verbose=0, n_steps=int(a["n_steps"]),
                 batch_size=int(a["batch_size"]), device="cpu")
    from stable_baselines3.common.logger import Logger
    model.set_logger(Logger(folder=None, output_formats=[]))   # no log folders in /tmp
    steps = int(a["timesteps"])
    done = 0
    while done < steps:
        chunk = min(steps - done, max(int(a["n_steps"]) * 8, 1))
        model.learn(total_timesteps=chunk, reset_num_timesteps=False)
        done += chunk
        log(f"tune: [adaptive / {grade['name']}] PPO {done}/{steps} steps, {time.perf_counter() - t0:6.1f} s")
    train_s = time.perf_counter() - t0
    henv, hruns = _env(study, grade, "holdout", est, base, **kw)
    zero = np.zeros(len(params), np.float32)
    rows_fixed = [_episode(henv, s, i, lambda _o: zero) for s, i in hruns]
    # what the policy did: its mean (signed) action per parameter over the segments of the first 4
    # held-out runs, recorded while it is evaluated
    acts = []

    def policy(o, record):
        act = model.predict(o, deterministic=True)[0]
        if record:
            acts.append(np.asarray(act, float))
        return act

    rows_pol = [_episode(henv, s, i, lambda o, rec=k < 4: policy(o, rec)) for k, (s, i) in enumerate(hruns)]
    acts = np.array(acts)
    return {"tuned_segmented": rows_fixed, "adaptive": rows_pol, "train_wall_s": train_s, "timesteps": steps,
            "action_mean": dict(zip(params, acts.mean(0).tolist())), "action_std": dict(zip(params, acts.std(0).tolist()))}


# ----------------------------------------------------------------------------- the study
def run_study(ref, out, *, adaptive: bool = True, log=print, cache_dir=None, only=None) -> dict:
    """Run (or resume) the study into ``out``; ``only``: compute just these estimator configurations'
    stages (for running them in parallel processes on the same ``out``; the report is then partial and
    a last run without ``only`` reuses every stage and writes the whole report)."""
    from navcore.schema import check_out_dir, write_json_atomic, write_text_atomic

    study = load_study(ref)
    out = Path(out)
    if not out.exists():
        check_out_dir(out)
    out.mkdir(parents=True, exist_ok=True)
    have_sb3 = True
    if adaptive and study.spec.get("adaptive"):
        try:
            import stable_baselines3  # noqa: F401
            import torch  # noqa: F401
        except ImportError:
            have_sb3 = False
            log("tune: stable-baselines3 / torch not installed: the adaptive policy is skipped "
                "(pip install torch==2.13.0 stable-baselines3, or the 'rl' extra)")
    t0 = time.perf_counter()
    walls: dict = {}
    crit = study.spec["criterion"]
    report = {"study": study.id, "study_file": str(study.path), "study_sha256": study.sha256,
              "criterion": crit, "estimators": {}, "notes": []}
    names = list(study.spec["estimators"])
    if only:
        bad = [n for n in only if n not in names]
        if bad:
            raise InputError(f"unknown estimator configuration(s) {bad} (the study has: {', '.join(names)})",
                             field="--study-estimator")
        names = [n for n in names if n in only]
    for est_name in names:
        per = {}
        for g in study.grades:
            tag = f"{est_name}-{g['name']}"
            tuned = _stage(out, f"tune-{tag}", study, lambda: _tune_stage(study, g, est_name, log, cache_dir),
                           log, walls)
            from estimator.config import NoiseModel
            write_noise_file(out / f"tuned-{tag}.yaml", NoiseModel.from_dict(tuned["noise"]), tuned["gates"],
                             f"pigtwin tune --study {study.id}: tuned noise for the {g['name']} grade, estimator "
                             f"'{est_name}' {study.spec['estimators'][est_name]}\n(what the filter assumes; SI units;"
                             f" the estimator: section sets its gates). Use: pigtwin estimate LOGS --noise THIS")
            ho = _stage(out, f"holdout-{tag}", study,
                        lambda: _holdout_fixed_stage(study, g, est_name, tuned, log, cache_dir), log, walls)
            per[g["name"]] = {"tuned": tuned, "holdout": ho}
        rows_h = [r for g in per.values() for r in g["holdout"]["handmade"]]
        rows_t = [r for g in per.values() for r in g["holdout"]["tuned"]]
        valid = [v for g in per.values() for v in g["holdout"]["valid"]]
        entry = {"grades": per, "tuned_vs_handmade": compare(rows_h, rows_t, valid, crit),
                 "per_grade": {k: compare(v["holdout"]["handmade"], v["holdout"]["tuned"], v["holdout"]["valid"], crit)
                               for k, v in per.items()}}
        entry["handmade_consistency"] = compare(rows_t, rows_h, valid, crit)["consistency_valid_runs"]
        report["estimators"][est_name] = entry
        log(f"tune: [{est_name}] tuned / hand-made {entry['tuned_vs_handmade']['geometric_mean_ratio']:.3f}, better on "
            f"{entry['tuned_vs_handmade']['n_better']}/{entry['tuned_vs_handmade']['n_runs']}, err/sigma "
            f"{entry['tuned_vs_handmade']['consistency_valid_runs']:.2f}")
    a = study.spec.get("adaptive")
    if a and a["estimator"] not in names:
        a = None
    if a and adaptive and have_sb3:
        est_name = a["estimator"]
        ad = {}
        for g in study.grades:
            tag = f"{est_name}-{g['name']}"
            tuned = report["estimators"][est_name]["grades"][g["name"]]["tuned"]
            ad[g["name"]] = _stage(out, f"adaptive-{tag}", study,
                                   lambda: _adaptive_stage(study, g, tuned, log, cache_dir), log, walls)
        rows_f = [r for v in ad.values() for r in v["tuned_segmented"]]
        rows_p = [r for v in ad.values() for r in v["adaptive"]]
        valid = [v for g in report["estimators"][est_name]["grades"].values() for v in g["holdout"]["valid"]]
        report["adaptive"] = {"estimator": est_name, "grades": ad, "adaptive_vs_tuned": compare(rows_f, rows_p, valid, crit),
                              "per_grade": {k: compare(v["tuned_segmented"], v["adaptive"],
                                                       report["estimators"][est_name]["grades"][k]["holdout"]["valid"], crit)
                                            for k, v in ad.items()}}
    elif a:
        report["adaptive"] = {"skipped": "stable-baselines3 not installed" if adaptive else "--no-adaptive"}
    report["wall_s"] = time.perf_counter() - t0
    report["stage_wall_s"] = walls
    report["stages_wall_sum_s"] = float(sum(report["stage_wall_s"].values()))
    write_json_atomic(out / "report.json", report)
    from scenarios.plots import plot_tuning_heldout
    plot_tuning_heldout(out / "heldout.png", report)
    write_text_atomic(out / "report.md", report_md(report))
    log(f"tune: wrote {out / 'report.json'}, {out / 'report.md'}, {out / 'heldout.png'} "
        f"({report['wall_s']:.0f} s)")
    return report


def _fmt_cmp(c) -> str:
    h = c["holds"]
    ok = lambda b: "holds" if b else "FAILS"  # noqa: E731
    return (f"geometric-mean ratio {c['geometric_mean_ratio']:.3f} ({ok(h['geometric_mean_ratio'])}), better on "
            f"{c['n_better']}/{c['n_runs']} = {c['better_fraction']:.2f} ({ok(h['better_fraction'])}), err/sigma RMS "
            f"{c['consistency_valid_runs']:.2f} on the {c['n_valid']} IMU-valid runs ({ok(h['consistency'])}; "
            f"all runs {c['consistency_all_runs']:.2f})")


def report_md(rep: dict) -> str:
    c = rep["criterion"]
    L = [f"# Noise-tuning study {rep['study']}", "",
         f"Study file `{rep['study_file']}` (sha256 {rep['study_sha256'][:12]}), wall time {rep['wall_s']:.0f} s for this "
         f"run; the stages' own wall times add up to {rep.get('stages_wall_sum_s', float('nan')):.0f} s (stages computed "
         f"by earlier or parallel runs are reused; per stage in report.json `stage_wall_s`).", "",
         "What was run: per estimator configuration and IMU grade, CMA-ES tuning of one noise model + gates on the "
         "training runs starting from the grade's hand-made noise file, then the hand-made and the tuned model on "
         "held-out runs of other lines (forward UKF over the whole run); the adaptive policy (PPO) against the "
         "tuned model with the same segmentation.", "",
         f"Criterion (fixed in the study file before the results): tuned / hand-made geometric mean of the per-run "
         f"horizontal RMS error <= {c['geometric_mean_ratio_max']}, tuned better on >= {c['better_fraction_min']:.0%} "
         f"of the runs, tuned err/sigma RMS (pooled over the epochs of the IMU-valid held-out runs) in "
         f"[{c['consistency_band'][0]}, {c['consistency_band'][1]}]; err/sigma is the horizontal error over the "
         f"filter's horizontal sigma (1 = consistent, > 1 overconfident).", ""]
    for en, e in rep["estimators"].items():
        L += [f"## Estimator `{en}`", "", "All held-out runs, both grades: " + _fmt_cmp(e["tuned_vs_handmade"]) +
              f". Hand-made err/sigma: {e['handmade_consistency']:.2f}.", ""]
        for gn, pg in e["per_grade"].items():
            L += [f"- {gn}: " + _fmt_cmp(pg)]
        L += ["", "| grade | held-out run | valid | hand-made RMS [m] | tuned RMS [m] | hand-made err/sigma | tuned err/sigma |",
              "|---|---|---|---:|---:|---:|---:|"]
        for gn, g in e["grades"].items():
            for rh, rt, v in zip(g["holdout"]["handmade"], g["holdout"]["tuned"], g["holdout"]["valid"]):
                L.append(f"| {gn} | {rh['run'][0]} #{rh['run'][1]} | {'no' if v is False else 'yes'} | "
                         f"{rh['horizontal_rms_m']:.3f} | {rt['horizontal_rms_m']:.3f} | {rh['consistency']:.2f} | "
                         f"{rt['consistency']:.2f} |")
        L += ["", "Tuned multipliers of the hand-made values (gates: of the default gate):", ""]
        for gn, g in e["grades"].items():
            m = g["tuned"]["multipliers_vs_handmade"]
            L.append(f"- {gn}: " + ", ".join(f"{k} x{v:.3g}" for k, v in m.items() if v is not None) +
                     f" (training objective {g['tuned']['start_objective']:.3f} -> {g['tuned']['objective']:.3f}, "
                     f"{g['tuned']['n_evals']} evaluations, {g['tuned']['wall_s']:.0f} s)")
        L.append("")
    a = rep.get("adaptive") or {}
    if "skipped" in a:
        L += ["## Adaptive policy", "", f"Skipped: {a['skipped']}.", ""]
    elif a:
        L += [f"## Adaptive policy (PPO, estimator `{a['estimator']}`)", "",
              "All held-out runs, adaptive against the tuned model (same segments): " + _fmt_cmp(a["adaptive_vs_tuned"]) + ".", ""]
        for gn, pg in a["per_grade"].items():
            L += [f"- {gn}: " + _fmt_cmp(pg) + f"; PPO {a['grades'][gn]['timesteps']} steps in "
                  f"{a['grades'][gn]['train_wall_s']:.0f} s"]
        L += ["", "| grade | held-out run | tuned (segmented) RMS [m] | adaptive RMS [m] | tuned err/sigma | adaptive err/sigma |",
              "|---|---|---:|---:|---:|---:|"]
        for gn, g in a["grades"].items():
            for rf, rp in zip(g["tuned_segmented"], g["adaptive"]):
                L.append(f"| {gn} | {rf['run'][0]} #{rf['run'][1]} | {rf['horizontal_rms_m']:.3f} | "
                         f"{rp['horizontal_rms_m']:.3f} | {rf['consistency']:.2f} | {rp['consistency']:.2f} |")
        L.append("")
    L += ["Plot: `heldout.png` (held-out error per run: hand-made, tuned, adaptive)."]
    return "\n".join(L) + "\n"
