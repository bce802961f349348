"""Simulated runs for tuning: resolve scenario / family references, simulate once, cache, load.

A *run reference* is ``(source, index)``:

- ``source`` a library scenario id or scenario YAML path: the twin runs once per scenario (with the
  scenario's own seed; the truth is cached), and ``index`` is the *sensor seed* of the logs
  (``sensors.logs.write_logs(truth, sc.sensors, index, ...)``), so different indices are independent
  noise realisations of the same physical run (index == the scenario seed gives exactly the logs of
  ``pigtwin simulate``);
- ``source`` a scenario family id or family YAML path (``scenarios.family``): ``index`` is the run
  index of the study with seed ``family_seed`` (``family.draw_run``): a new pipeline, drive, pig and
  sensor draw per index.

Cache layout (``cache_dir``, default ``$PIGTWIN_CACHE`` or ``~/.cache/pigtwin/gym``)::

    <cache>/<scenario-id>-<sha256[:12] of the resolved scenario + simulator code>/truth.parquet, twin.json, ...
    <cache>/<scenario-id>-<hash>/sensors-<index>/logs/*.parquet, meta.json
    <cache>/family-<name>-s<seed>-<hash[:12]>/run-<index>-<hash>/...   (family runs: scenario + pipeline spec)

The hash includes the source of ``twin/`` and ``sensors/`` (``code_hash``), so a change to the
simulator re-simulates instead of serving stale runs.

pybullet only runs on a cache miss; every file is written atomically (navcore.schema), so two
processes missing the same run at once write identical files and the last rename wins.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from navcore.errors import InputError

__all__ = ["default_cache_dir", "RunSource", "resolve_sources", "run_folder", "load_run_logs"]


def default_cache_dir() -> Path:
    env = os.environ.get("PIGTWIN_CACHE")
    return Path(env) / "gym" if env else Path.home() / ".cache" / "pigtwin" / "gym"


@dataclass(frozen=True)
class RunSource:
    """A scenario or a family, by the reference the user gave."""
    ref: str
    kind: str          # 'scenario' | 'family'
    family_seed: int = 1


def _is_family(ref: str) -> bool:
    from scenarios import family as fm
    p = Path(ref)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        try:
            from navcore.yamlio import read_yaml_file
            d = read_yaml_file(p)
        except Exception:
            return False
        return isinstance(d, dict) and "family" in d
    return ref in fm.family_ids()


def resolve_sources(refs, family_seed: int = 1) -> tuple[RunSource, ...]:
    """RunSources from a reference or a sequence of them (checks that each resolves)."""
    if isinstance(refs, (str, os.PathLike)):
        refs = [refs]
    out = []
    for r in refs:
        r = str(r)
        if _is_family(r):
            from scenarios.family import load_family
            load_family(r)
            out.append(RunSource(r, "family", int(family_seed)))
        else:
            from scenarios.spec import resolve_scenario
            resolve_scenario(r)
            out.append(RunSource(r, "scenario"))
    if not out:
        raise InputError("no scenario or family given", field="scenarios")
    return tuple(out)


_CODE_HASH = None


def code_hash() -> str:
    """sha256[:8] of the simulator's source (twin/*.py, sensors/*.py): a change re-simulates."""
    global _CODE_HASH
    if _CODE_HASH is None:
        root = Path(__file__).resolve().parents[1]
        h = hashlib.sha256()
        for pkg in ("twin", "sensors"):
            for f in sorted((root / pkg).glob("*.py")):
                h.update(f.name.encode())
                h.update(f.read_bytes())
        _CODE_HASH = h.hexdigest()[:8]
    return _CODE_HASH


def _hash(text: str) -> str:
    return hashlib.sha256((text + code_hash()).encode()).hexdigest()[:12]


def _simulate_truth(sc, folder: Path, log) -> None:
    """Twin run of ``sc`` into ``folder`` (truth + the scenario-seed logs), unless cached."""
    if (folder / "truth.parquet").exists() and (folder / "twin.json").exists():
        return
    from scenarios.simulate_cli import simulate_scenario
    simulate_scenario(sc, folder, progress=False, log=log)


def run_folder(src: RunSource, index: int, cache_dir=None, log=None) -> Path:
    """Folder holding ``logs/`` (and ``truth.parquet`` next to or above it) of run ``index``; simulated on a miss."""
    from navcore.schema import read_table
    from scenarios.spec import resolve_scenario, scenario_yaml

    log = log or (lambda *_: None)
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    index = int(index)
    if src.kind == "family":
        from scenarios.family import draw_run, load_family, scenario_hash, write_run_files
        fam = load_family(src.ref)
        top = cache / f"family-{fam.name}-s{src.family_seed}-{_hash(fam.sha256)}"
        scd, spec = draw_run(fam, src.family_seed, index)
        folder = top / f"run-{index:05d}-{scenario_hash(scd, spec)[:12]}"
        if not (folder / "logs" / "meta.json").exists():
            path = write_run_files(folder, scd, spec)
            _simulate_truth(resolve_scenario(path), folder, log)
        return folder
    sc = resolve_scenario(src.ref)
    top = cache / f"{sc.id}-{_hash(scenario_yaml(sc))}"
    _simulate_truth(sc, top, log)
    if index == sc.seed:
        return top
    folder = top / f"sensors-{index}"
    if not (folder / "logs" / "meta.json").exists():
        from sensors.logs import write_logs
        truth = read_table(top / "truth.parquet", "truth")
        from sensors.imu_hf import read_truth_hf
        write_logs(truth, sc.sensors, index, folder, {"scenario": sc.id, "seed": index, "truth_seed": sc.seed},
                   hf=read_truth_hf(top / "truth.parquet"))
    return folder


def load_run_logs(src: RunSource, index: int, cache_dir=None, log=None):
    """(estimator.io.Logs, truth table dict) of run ``index`` of ``src``."""
    from estimator.io import load_logs
    from navcore.schema import read_table

    folder = run_folder(src, index, cache_dir, log)
    truth_path = folder / "truth.parquet"
    if not truth_path.exists():
        truth_path = folder.parent / "truth.parquet"
    return load_logs(folder / "logs"), read_table(truth_path, "truth")
