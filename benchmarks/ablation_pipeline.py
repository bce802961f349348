"""Ablation of estimator settings on one simulated run (issue 16: the pipeline-aware observations on / off).

    python benchmarks/ablation_pipeline.py RUN {scenario|pigtwin|survey} VARIANT_JSON [VARIANT_JSON ...]

RUN: a `pigtwin run` folder (truth.parquet, logs/, scenario.yaml, processings/pigtwin-survey/logs).
Processings: scenario = RUN's scenario estimator section; pigtwin = EKF + smoother + heading consider,
datasheet noise, no survey (scenarios.study_generalisation.ESTIMATOR); survey = pigtwin + the surveyed launcher
and receiver as a closure adjustment. Each VARIANT is a JSON dict of estimator settings merged on top
(e.g. '{"use_straight_joint": true, "noise": {"joint_dogleg_rad": 0.0}}'; a "noise" override keeps the
processing's noise source: the noise file, or the datasheet rule). Prints per variant the filter's and the
smoother's horizontal RMS, p95, max, vertical RMS, deviation per 12 m max, along- and cross-track RMS [m].
Results: benchmarks/results/pipeline_ablation.txt.
"""
import json
import sys
import time

sys.path.insert(0, __import__('os').path.dirname(__import__('os').path.dirname(__import__('os').path.abspath(__file__))))
from pathlib import Path
import numpy as np, yaml
from estimator.init import initialize
from estimator.io import load_logs
from estimator.runner import estimate
from navcore.schema import read_table
from scenarios import study_generalisation as study
from scenarios.estimator_cfg import config_from_dict
from scenarios.score import score_solution
if len(sys.argv) < 4 or sys.argv[2] not in ("scenario", "pigtwin", "survey"):
    print(__doc__)
    sys.exit(2)
run = Path(sys.argv[1]); which = sys.argv[2]; variants = sys.argv[3:]
if which == "pigtwin":
    base, ld = {**study.run_estimator(False), "use_markers": False}, run / "logs"
elif which == "survey":
    base, ld = study.run_estimator(True), run / "processings" / "pigtwin-survey" / "logs"
else:
    base, ld = dict(yaml.safe_load((run / "scenario.yaml").read_text()).get("estimator") or {}), run / "logs"
logs = load_logs(ld); init = initialize(logs)
truth = read_table(run / "truth.parquet", "truth")
keys = ("horizontal_error_rms_m", "horizontal_error_p95_m", "horizontal_error_max_m", "vertical_error_rms_m", "deviation_per_12m_max_m", "along_track_error_rms_m", "cross_track_error_rms_m")
for v in variants:
    extra = json.loads(v)
    if "noise" in extra and "noise_file" in base:
        from estimator.config import NoiseModel
        import dataclasses
        nm = NoiseModel.from_file(base["noise_file"])
        extra = dict(extra); nm = dataclasses.replace(nm, **extra.pop("noise"))
        cfg = dataclasses.replace(config_from_dict({**base, **extra}), noise=nm)
    else:
        auto = config_from_dict(base).auto_noise       # a noise override must not switch the datasheet rule off
        cfg = config_from_dict({**base, **extra, **({"auto_noise": auto} if "noise" in extra else {})})
    t0 = time.perf_counter(); sol = estimate(logs, init, cfg); wall = time.perf_counter() - t0
    kinds = (("filter", sol.filter_table),) + ((("smoother", sol.table),) if cfg.smooth else ())
    row = []
    for kind, tab in kinds:
        s = score_solution(truth, tab)
        row.append(kind + " " + " ".join(f"{s[k]:.3f}" for k in keys))
    print(f"{run.name} {which} {v} {wall:.1f}s | " + " | ".join(row), flush=True)
