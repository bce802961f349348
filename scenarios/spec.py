"""Scenario files: scenarios/library/<id>.yaml -> a frozen ``Scenario``.

Keys (strict: an unknown key raises InputError naming it)::

    id: bends-v1-1mps-v1             # required, must match the file name for library files
    description: free text
    pipeline: bends-v1               # reference pipeline name or a built pipeline folder
    pig: default                     # a pig config name (pipelines/pigs/<name>.yaml), or a mapping
                                     #   {base: default, <any PigConfig field>: value, ...}
    drive:                           # twin.config.DriveConfig fields
      profile: [[0.0, 1.0]]          # [x, speed_mps] pairs, piecewise linear in x
      basis: s                       # x is arclength 's' (m) or time 't' (s after the static segment)
      static_s: 10.0                 # pig at rest from t = 0 (zero-offset segment for the estimator)
      launch_accel_mps2: 0.5
      stops: [{at_s_m: 100.0, duration_s: 5.0}]   # or at_t_s
      creep: false                   # stick-slip creeping at low speed
      ...
    twin: {physics_dt_s: 0.004166.., sensor_rate_hz: 200, stuck_timeout_s: 5, ...}   # TwinConfig fields
    seed: 1
    sensors: {...}                   # passed through untouched (sensor models)
    estimator: {...}                 # passed through untouched (estimator)

``resolve_scenario(id_or_path)`` loads a library id or a YAML path; ``scenario_to_dict`` gives the
fully resolved mapping (every pig/drive/twin field explicit) that ``pigtwin simulate`` writes to
DIR/scenario.yaml; loading that file gives the same Scenario.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from navcore.errors import InputError
from twin.config import DriveConfig, Stop, TwinConfig
from twin.pig import PigConfig, load_pig, pig_from_dict, pig_to_dict

LIBRARY = Path(__file__).resolve().parent / "library"
MAX_SIM_TIME_S = 30.0 * 86400.0       # twin.max_time_s (simulated seconds)
TOP_KEYS = ("id", "description", "pipeline", "pig", "drive", "twin", "seed", "sensors", "estimator")


@dataclass(frozen=True)
class Scenario:
    id: str
    pipeline: str
    pig: PigConfig
    drive: DriveConfig
    twin: TwinConfig
    seed: int = 0
    description: str = ""
    sensors: dict = field(default_factory=dict)
    estimator: dict = field(default_factory=dict)
    source: str = "<memory>"


def _num(v, where, key, *, gt=None, ge=None, integer=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"expected a number, got {v!r}", path=where, field=key)
    if integer and not float(v).is_integer():
        raise InputError(f"expected an integer, got {v!r}", path=where, field=key)
    v = int(v) if integer else float(v)
    if not math.isfinite(v):
        raise InputError("expected a finite number", path=where, field=key)
    if gt is not None and not v > gt:
        raise InputError(f"must be > {gt:g}, got {v:g}", path=where, field=key)
    if ge is not None and not v >= ge:
        raise InputError(f"must be >= {ge:g}, got {v:g}", path=where, field=key)
    return v


def _mapping(v, where, key):
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise InputError(f"expected a mapping, got {type(v).__name__}", path=where, field=key)
    return v


def _strict(d, allowed, where, prefix):
    for k in d:
        if k not in allowed:
            raise InputError(f"unknown key (allowed: {', '.join(sorted(allowed))})", path=where, field=f"{prefix}{k}")


def _parse_drive(d, where) -> DriveConfig:
    names = {f.name for f in fields(DriveConfig)}
    _strict(d, names, where, "drive.")
    kw: dict[str, Any] = {}
    for k, v in d.items():
        key = f"drive.{k}"
        if k == "profile":
            if not isinstance(v, list) or not v:
                raise InputError("expected a non-empty list of [x, speed_mps] pairs", path=where, field=key)
            pts = []
            for i, pair in enumerate(v):
                if not isinstance(pair, (list, tuple)) or len(pair) != 2:
                    raise InputError(f"entry {i}: expected [x, speed_mps]", path=where, field=key)
                x = _num(pair[0], where, f"{key}[{i}][0]")
                sp = _num(pair[1], where, f"{key}[{i}][1]", ge=0.0)
                if sp > 10.0:
                    raise InputError(f"entry {i}: speed {sp} m/s above the 10 m/s the twin is validated for",
                                     path=where, field=key)
                if pts and x <= pts[-1][0]:
                    raise InputError(f"entry {i}: x must increase", path=where, field=key)
                pts.append((x, sp))
            kw[k] = tuple(pts)
        elif k == "basis":
            if v not in ("s", "t"):
                raise InputError(f"expected 's' or 't', got {v!r}", path=where, field=key)
            kw[k] = v
        elif k == "creep":
            if not isinstance(v, bool):
                raise InputError(f"expected true/false, got {v!r}", path=where, field=key)
            kw[k] = v
        elif k == "stops":
            if not isinstance(v, list):
                raise InputError("expected a list", path=where, field=key)
            stops = []
            for i, st in enumerate(v):
                st = _mapping(st, where, f"{key}[{i}]")
                _strict(st, {"at_s_m", "at_t_s", "duration_s"}, where, f"{key}[{i}].")
                if ("at_s_m" in st) == ("at_t_s" in st):
                    raise InputError("give exactly one of at_s_m / at_t_s", path=where, field=f"{key}[{i}]")
                stops.append(Stop(at_s_m=_num(st["at_s_m"], where, f"{key}[{i}].at_s_m") if "at_s_m" in st else None,
                                  at_t_s=_num(st["at_t_s"], where, f"{key}[{i}].at_t_s") if "at_t_s" in st else None,
                                  duration_s=_num(st.get("duration_s", 5.0), where, f"{key}[{i}].duration_s", gt=0.0)))
            kw[k] = tuple(stops)
        elif k in ("launch_accel_mps2", "decel_mps2", "gain_n_per_mps", "max_force_n"):
            kw[k] = _num(v, where, key, gt=0.0)      # 0 would never start (or never stop) the pig
        else:
            kw[k] = _num(v, where, key, ge=0.0)
    cfg = replace(DriveConfig(), **kw)
    if not any(sp > 0.0 for _, sp in cfg.profile):
        raise InputError("every speed in the profile is 0: the pig would never move", path=where,
                         field="drive.profile")
    if cfg.pressure_noise_frac > 1.0:
        raise InputError(f"must be <= 1, got {cfg.pressure_noise_frac:g}", path=where, field="drive.pressure_noise_frac")
    return cfg


def _check_idle(drive: DriveConfig, twin: TwinConfig, where) -> None:
    """A run must be able to make progress within twin.idle_timeout_s (the twin's no-progress guard)."""
    lim = twin.idle_timeout_s
    if lim <= 0:
        return
    if drive.static_s >= lim:
        raise InputError(f"{drive.static_s:g} s is not below twin.idle_timeout_s = {lim:g} s (the pig would be "
                         "declared stuck in its static segment; raise twin.idle_timeout_s for a longer one)",
                         path=where, field="drive.static_s")
    for i, st in enumerate(drive.stops):
        if st.duration_s >= lim:
            raise InputError(f"{st.duration_s:g} s is not below twin.idle_timeout_s = {lim:g} s", path=where,
                             field=f"drive.stops[{i}].duration_s")


def _parse_twin(d, where) -> TwinConfig:
    names = {f.name for f in fields(TwinConfig)}
    _strict(d, names, where, "twin.")
    kw: dict[str, Any] = {}
    for k, v in d.items():
        key = f"twin.{k}"
        if k == "pendulum_model":
            if v != "physics":
                raise InputError(f"expected 'physics', got {v!r}", path=where, field=key)
            kw[k] = v
        elif k == "solver_iterations":
            kw[k] = _num(v, where, key, gt=0, integer=True)
        elif k in ("weld_response", "vibration"):
            kw[k] = _num(v, where, key, ge=0, integer=True)
            if kw[k] not in (0, 1):
                raise InputError(f"must be 0 (off) or 1 (on), got {v!r}", path=where, field=key)
        elif k == "cone_friction":
            kw[k] = _num(v, where, key, ge=0, integer=True)
            if kw[k] not in (0, 1):
                raise InputError(f"must be 1 (friction cone) or 0 (friction pyramid), got {v!r}", path=where, field=key)
        else:
            kw[k] = _num(v, where, key, ge=0.0)
    cfg = replace(TwinConfig(), **kw)
    if not 0 < cfg.physics_dt_s <= 1.0 / 100:
        raise InputError(f"must be in (0, 0.01] s, got {cfg.physics_dt_s}", path=where, field="twin.physics_dt_s")
    if not 100.0 <= cfg.sensor_rate_hz <= 1000.0:
        raise InputError(f"must be 100..1000 Hz, got {cfg.sensor_rate_hz}", path=where, field="twin.sensor_rate_hz")
    if cfg.max_time_s > MAX_SIM_TIME_S:
        raise InputError(f"must be <= {MAX_SIM_TIME_S:g} s, got {cfg.max_time_s:g}", path=where, field="twin.max_time_s")
    if not cfg.stuck_timeout_s > 0:
        raise InputError(f"must be > 0, got {cfg.stuck_timeout_s:g}", path=where, field="twin.stuck_timeout_s")
    if not cfg.monitor_every_s > 0 or cfg.monitor_every_s > 1.0:
        raise InputError(f"must be in (0, 1] s, got {cfg.monitor_every_s:g}", path=where, field="twin.monitor_every_s")
    if not cfg.truth_cutoff_hz < 0.45 / cfg.physics_dt_s:
        raise InputError(f"must be below 0.45 x the physics rate ({0.45 / cfg.physics_dt_s:.0f} Hz)",
                         path=where, field="twin.truth_cutoff_hz")
    if cfg.imu_hf_rate_hz:
        from twin.weldshock import hf_rate_problem
        why = hf_rate_problem(cfg)
        if why:
            raise InputError(why, path=where, field="twin.imu_hf_rate_hz")
    return cfg


def _parse_pig(v, where) -> PigConfig:
    if isinstance(v, str):
        return load_pig(v)
    d = dict(_mapping(v, where, "pig"))
    base = d.pop("base", "default")
    if not isinstance(base, str):
        raise InputError("expected a pig config name", path=where, field="pig.base")
    cfg = load_pig(base)
    return pig_from_dict(d, cfg, where=f"{where} pig")


def parse_scenario(data, source="<memory>") -> Scenario:
    d = _mapping(data, source, "<top>")
    _strict(d, set(TOP_KEYS), source, "")
    for k in ("id", "pipeline"):
        if k not in d:
            raise InputError("missing required key", path=source, field=k)
        if not isinstance(d[k], str) or not d[k]:
            raise InputError("expected a non-empty string", path=source, field=k)
    seed = _num(d.get("seed", 0), source, "seed", ge=0, integer=True)
    if seed >= 2 ** 63:
        raise InputError(f"must be < 2**63, got {seed}", path=source, field="seed")
    desc = d.get("description", "")
    if desc is not None and not isinstance(desc, str):
        raise InputError(f"expected text, got {type(desc).__name__}", path=source, field="description")
    pipeline = _check_pipeline_ref(d["pipeline"], source)
    drive = _parse_drive(_mapping(d.get("drive"), source, "drive"), source)
    twin = _parse_twin(_mapping(d.get("twin"), source, "twin"), source)
    _check_idle(drive, twin, source)
    return Scenario(id=d["id"], pipeline=pipeline, pig=_parse_pig(d.get("pig", "default"), source),
                    drive=drive, twin=twin, seed=int(seed), description=desc or "",
                    sensors=dict(_mapping(d.get("sensors"), source, "sensors")),
                    estimator=dict(_mapping(d.get("estimator"), source, "estimator")), source=str(source))


_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-")


def _check_pipeline_ref(pipeline: str, source) -> str:
    """A reference pipeline name (letters, digits, '.', '_', '-'), a built pipeline folder (with
    pipeline.json) or a spec .yaml path (relative to the scenario file)."""
    if "\x00" in pipeline:
        raise InputError("NUL character in the pipeline reference", path=source, field="pipeline")
    if pipeline.endswith((".yaml", ".yml")):
        if not Path(pipeline).is_absolute() and source != "<memory>":
            pipeline = str((Path(source).resolve().parent / pipeline).resolve())
        return pipeline
    if set(pipeline) <= _NAME_CHARS and pipeline not in (".", "..") and not pipeline.startswith("."):
        return pipeline                     # a reference name (checked against pipelines/ when opened)
    p = Path(pipeline)
    if (p / "pipeline.json").is_file():
        return pipeline
    if not p.is_absolute() and source != "<memory>":
        p = (Path(source).resolve().parent / p).resolve()
    if not (p / "pipeline.json").is_file():
        raise InputError("not a reference pipeline name (letters, digits, '.', '_', '-'), a built pipeline "
                         "folder (with pipeline.json) or a spec .yaml file", path=source, field="pipeline")
    return str(p)


def load_scenario(path) -> Scenario:
    path = Path(path)
    if not path.is_file():
        raise InputError("scenario file not found", path=path)
    from navcore.yamlio import read_yaml_file

    data = read_yaml_file(path, "scenario file")
    return parse_scenario(data, source=path)


def library_ids() -> list[str]:
    return sorted(p.stem for p in LIBRARY.glob("*.yaml"))


def resolve_scenario(id_or_path, seed: int | None = None) -> Scenario:
    """A library id (scenarios/library/<id>.yaml) or a path to a scenario YAML; optional seed override."""
    s = str(id_or_path)
    p = Path(s)
    if p.suffix in (".yaml", ".yml") or p.is_file():
        sc = load_scenario(p)
    else:
        lib = LIBRARY / f"{s}.yaml"
        if not lib.is_file():
            raise InputError(f"unknown scenario '{s}' (library: {', '.join(library_ids())}; or give a .yaml path; "
                             "pigtwin scenarios lists them)")
        sc = load_scenario(lib)
        if sc.id != s:
            raise InputError(f"id '{sc.id}' does not match the file name '{s}'", path=lib, field="id")
    if seed is not None:
        sc = replace(sc, seed=int(seed))
    return sc


def scenario_to_dict(sc: Scenario) -> dict:
    """The fully resolved scenario as plain YAML-able data (round-trips through parse_scenario)."""
    drive = asdict(sc.drive)
    drive["profile"] = [list(p) for p in sc.drive.profile]
    drive["stops"] = [{k: v for k, v in asdict(st).items() if v is not None} for st in sc.drive.stops]
    pig = pig_to_dict(sc.pig)
    pig = {"base": "default", **pig}
    return {"id": sc.id, "description": sc.description, "pipeline": sc.pipeline, "seed": sc.seed, "pig": pig,
            "drive": drive, "twin": asdict(sc.twin), "sensors": sc.sensors, "estimator": sc.estimator}


def scenario_yaml(sc: Scenario) -> str:
    return yaml.safe_dump(scenario_to_dict(sc), sort_keys=False, default_flow_style=None, width=100)
