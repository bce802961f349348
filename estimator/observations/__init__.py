"""The observation registry: every observation the filter can use, one module each.

Built in (registry order = processing order = slot order):

    straight_joint  y / z gyro biases from straight joints between weld transients (off by default;
              first: in its few epochs it replaces the others, see its module)
    zupt      zero velocity while standing still (replaces odometer and NHC then)
    joint_length  odometer rescaled per pipe joint to its reference length (replaces the odometer
              between the first and the last detected weld; off by default)
    odometer  odometer speed along body x (robust gate, re-admission)
    nhc       zero lateral / vertical body velocity
    pendulum  B1 / B2 pendulum angles from the specific force
    markers   surveyed position fixes

``register(obs)`` adds an observation (an ``Observation`` record, usually a module's
``OBSERVATION``) to the default registry used by ``estimator.runner.estimate``, the reverse run,
the gym environment and the docs; ``estimate(..., observations=...)`` takes an explicit tuple.
Everything that depends on the set (slot names and offsets, groups, aux/memory layout, the
compiled dispatch code) is derived from it here and in ``estimator.kernels``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import joint_length, marker, nhc, odometer, pendulum, straight_joint, zupt
from .base import Observation, PrepareContext, reverse_data

__all__ = ["Observation", "PrepareContext", "Layout", "BUILTIN", "registry", "register", "layout",
           "reverse_data", "prepare_all", "params_all"]

BUILTIN = (straight_joint.OBSERVATION, zupt.OBSERVATION, joint_length.OBSERVATION, odometer.OBSERVATION,
           nhc.OBSERVATION, pendulum.OBSERVATION, marker.OBSERVATION)
_REGISTRY = list(BUILTIN)


def registry() -> tuple:
    """The default observation set (built-ins plus everything ``register``-ed)."""
    return tuple(_REGISTRY)


def register(obs: Observation) -> Observation:
    """Add ``obs`` to the default registry (idempotent by name: a new record replaces the old)."""
    if not isinstance(obs, Observation):
        raise TypeError("register() takes an estimator.observations.Observation")
    for i, o in enumerate(_REGISTRY):
        if o.name == obs.name:
            _REGISTRY[i] = obs
            return obs
    _REGISTRY.append(obs)
    return obs


def unregister(name: str) -> None:
    """Remove a registered (non built-in) observation by name."""
    if any(o.name == name for o in BUILTIN):
        raise ValueError(f"{name!r} is a built-in observation")
    _REGISTRY[:] = [o for o in _REGISTRY if o.name != name]


@dataclass(frozen=True)
class Layout:
    """Where each observation's slots, aux values and memory sit in the filter's arrays."""

    observations: tuple
    slot0: tuple
    aux0: tuple
    mem0: tuple

    @property
    def n_slots(self) -> int:
        return self.slot0[-1] + len(self.observations[-1].slots) if self.observations else 0

    @property
    def n_aux(self) -> int:
        return sum(o.n_aux for o in self.observations)

    @property
    def n_mem(self) -> int:
        return sum(o.n_mem for o in self.observations)

    @property
    def names(self) -> tuple:
        return tuple(o.name for o in self.observations)

    @property
    def slot_names(self) -> tuple:
        return tuple(s for o in self.observations for s in o.slots)

    def groups(self) -> dict:
        """name -> list of slot indices (the ablation / innovation groups)."""
        return {o.name: list(range(s, s + len(o.slots))) for o, s in zip(self.observations, self.slot0)}

    def index(self, name: str) -> int:
        return self.names.index(name)

    def slots_of(self, name: str) -> slice:
        i = self.index(name)
        return slice(self.slot0[i], self.slot0[i] + len(self.observations[i].slots))

    def use_flags(self, cfg) -> np.ndarray:
        return np.array([1 if o.enabled(cfg) else 0 for o in self.observations], np.int64)


def layout(observations=None) -> Layout:
    obs = registry() if observations is None else tuple(observations)
    names = [o.name for o in obs]
    if len(set(names)) != len(names):
        raise ValueError(f"observation names must be unique, got {names}")
    s0, a0, m0 = [], [], []
    s = a = mm = 0
    for o in obs:
        s0.append(s)
        a0.append(a)
        m0.append(mm)
        s += len(o.slots)
        a += o.n_aux
        mm += o.n_mem
    for o in obs:
        for sup in o.suppresses:
            if sup not in names:
                raise ValueError(f"observation {o.name!r} suppresses unknown observation {sup!r}")
            if names.index(sup) < names.index(o.name):
                raise ValueError(f"observation {o.name!r} must come before {sup!r}, which it suppresses")
    return Layout(obs, tuple(s0), tuple(a0), tuple(m0))


def prepare_all(lay: Layout, logs, ctx: PrepareContext) -> tuple:
    """Per-observation data tuples (the kernel's ``data`` argument), in registry order."""
    out = []
    for o in lay.observations:
        d = o.prepare(logs, ctx)
        out.append(tuple(np.ascontiguousarray(a) for a in d))
    return tuple(out)


def params_all(lay: Layout, cfg, ctx: PrepareContext) -> tuple:
    return tuple(o.params(cfg, ctx) for o in lay.observations)
