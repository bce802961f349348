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

A reference may name another IMU grade for the same physical runs: ``REF[imu=PRESET]`` (PRESET a
``sensors.presets`` name, e.g. ``yang2012-track-v3[imu=adis16465-like]``). The twin's truth is the
one of ``REF`` (shared, simulated once); the logs are made again from it with the scenario's
``sensors:`` section whose ``imu`` is replaced by PRESET, with the same sensor seed, so the odometer,
pendulum and marker logs are those of ``REF`` bit for bit and only the IMU differs (the sensors' seed
streams are independent, ``sensors.logs``). This is how a tuning study gets two IMU grades on one set
of lines.

Cache layout (``cache_dir``, default ``$PIGTWIN_CACHE`` or ``~/.cache/pigtwin/gym``)::

    <cache>/<scenario-id>-<sha256[:12] of the resolved scenario + simulator code>/truth.parquet, twin.json, ...
    <cache>/<scenario-id>-<hash>/sensors-<index>/logs/*.parquet, meta.json
    <cache>/family-<name>-s<seed>-<hash[:12]>/run-<index>-<hash>/...   (family runs: scenario + pipeline spec)
    <run folder>/imu-<PRESET>/logs/...                                  (REF[imu=PRESET]: logs only)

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

__all__ = ["default_cache_dir", "RunSource", "resolve_sources", "run_folder", "load_run_logs", "split_imu_override"]


def default_cache_dir() -> Path:
    env = os.environ.get("PIGTWIN_CACHE")
    return Path(env) / "gym" if env else Path.home() / ".cache" / "pigtwin" / "gym"


@dataclass(frozen=True)
class RunSource:
    """A scenario or a family, by the reference the user gave."""
    ref: str
    kind: str          # 'scenario' | 'family'
    family_seed: int = 1
    imu: str | None = None   # another IMU preset for the same runs (``REF[imu=PRESET]``); None: the source's own

    @property
    def label(self) -> str:
        """The reference as the user writes it (with ``[imu=PRESET]`` when there is an override)."""
        return self.ref if self.imu is None else f"{self.ref}[imu={self.imu}]"


def split_imu_override(ref: str) -> tuple[str, str | None]:
    """``'REF[imu=PRESET]'`` -> ``('REF', 'PRESET')``; a plain reference -> ``(ref, None)``."""
    ref = str(ref)
    if not ref.endswith("]") or "[" not in ref:
        return ref, None
    base, _, opt = ref[:-1].rpartition("[")
    key, eq, val = opt.partition("=")
    if key.strip() != "imu" or not eq or not val.strip():
        raise InputError(f"expected REF[imu=PRESET], got {ref!r}", field="scenarios")
    from sensors.presets import PRESETS
    val = val.strip()
    if val not in PRESETS:
        raise InputError(f"unknown IMU preset '{val}' (known: {', '.join(PRESETS)})", field=f"scenarios.{ref}")
    return base.strip(), val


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
        r, imu = split_imu_override(str(r))
        if _is_family(r):
            from scenarios.family import load_family
            load_family(r)
            out.append(RunSource(r, "family", int(family_seed), imu))
        else:
            from scenarios.spec import resolve_scenario
            resolve_scenario(r)
            out.append(RunSource(r, "scenario", imu=imu))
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
        if src.imu is None:
            return folder
        sc = resolve_scenario(folder / "scenario.yaml")
        return _relog(sc, folder, folder / f"imu-{src.imu}", sc.seed, src.imu)
    sc = resolve_scenario(src.ref)
    top = cache / f"{sc.id}-{_hash(scenario_yaml(sc))}"
    _simulate_truth(sc, top, log)
    if src.imu is not None:
        return _relog(sc, top, top / (f"imu-{src.imu}" if index == sc.seed else f"sensors-{index}-imu-{src.imu}"),
                      index, src.imu)
    if index == sc.seed:
        return top
    return _relog(sc, top, top / f"sensors-{index}", index, None)


def _relog(sc, top: Path, folder: Path, seed: int, imu: str | None) -> Path:
    """Logs of the truth in ``top`` with sensor seed ``seed`` (and IMU preset ``imu``) into ``folder``."""
    if (folder / "logs" / "meta.json").exists():
        return folder
    from navcore.schema import read_table
    from sensors.imu_hf import read_truth_hf
    from sensors.logs import write_logs

    cfg = dict(sc.sensors or {})
    meta = {"scenario": sc.id, "seed": int(seed), "truth_seed": sc.seed}
    if imu is not None:
        cfg["imu"] = imu
        meta["imu_override"] = imu
    truth = read_table(top / "truth.parquet", "truth")
    write_logs(truth, cfg, int(seed), folder, meta, hf=read_truth_hf(top / "truth.parquet"))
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
