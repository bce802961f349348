"""The scenario file's ``estimator:`` section -> ``estimator.config.EstimatorConfig`` (strict keys).

Keys are EstimatorConfig's field names (``filter``, ``smooth``, ``use_odometer``, ...), plus
``noise:`` (a mapping of NoiseModel fields, SI) or ``noise_file:`` (a YAML/JSON noise file, relative
paths from the repository root), and ``initial:`` (InitialSigmas fields). An unknown key raises
InputError naming it.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

from navcore.errors import InputError

ROOT = Path(__file__).resolve().parents[1]


def config_from_dict(d: dict | None, where="<scenario>: estimator"):
    from estimator.config import EstimatorConfig, InitialSigmas, NoiseModel

    d = dict(d or {})
    known = {f.name for f in dataclasses.fields(EstimatorConfig)} | {"noise_file"}
    for k in d:
        if k not in known:
            raise InputError(f"unknown estimator key (expected one of: {', '.join(sorted(known))})",
                             path=where, field=k)
    kw = {}
    if "noise_file" in d:
        p = Path(d.pop("noise_file"))
        kw["noise"] = NoiseModel.from_file(p if p.is_absolute() else ROOT / p)
    if "noise" in d:
        raw = d.pop("noise") or {}
        NoiseModel.from_dict(raw, path=f"{where}.noise")  # validates keys and values
        # keys given in the scenario override the noise file (or the defaults)
        kw["noise"] = dataclasses.replace(kw.get("noise", NoiseModel()), **{k: float(v) for k, v in raw.items()})
    if "initial" in d:
        ini = d.pop("initial") or {}
        names = {f.name for f in dataclasses.fields(InitialSigmas)}
        for k in ini:
            if k not in names:
                raise InputError(f"unknown key (expected one of: {', '.join(sorted(names))})",
                                 path=f"{where}.initial", field=k)
        try:
            kw["initial"] = InitialSigmas(**ini)
        except (TypeError, ValueError) as e:
            raise InputError(str(e), path=f"{where}.initial") from None
    defaults = EstimatorConfig()
    for k, v in d.items():
        ref = getattr(defaults, k)
        if isinstance(ref, bool):
            ok = isinstance(v, bool)
        elif isinstance(ref, (int, float)):
            ok = isinstance(v, (int, float)) and not isinstance(v, bool)
        elif isinstance(ref, str):
            ok = isinstance(v, str)
        else:
            ok = True
        if not ok:
            raise InputError(f"expected {type(ref).__name__}, got {v!r}",
                             path=where, field=k)
    kw.update(d)
    if ("noise" in kw or "initial" in kw) and "auto_noise" not in kw:
        kw["auto_noise"] = False         # an explicit noise model / initial sigmas is used as given
    try:
        return EstimatorConfig(**kw)
    except (TypeError, ValueError) as e:
        raise InputError(str(e), path=where) from None
