"""``pigtwin/NoiseTuning-v0``: tune the estimator's noise assumptions on simulated pig runs.

## Description

The agent sets the noise parameters the filter ASSUMES (``estimator.config.NoiseModel``: gyro angle
random walk, accelerometer velocity random walk, bias sigmas and random walks, odometer, NHC,
pendulum noise) as log-scale multipliers of a base model. Each step runs the estimator
(``estimator.runner``, the same numba UKF/EKF as ``pigtwin estimate``) over the next segment of a
simulated run with those parameters and scores the segment against the twin's truth.

Two modes (argument ``segment_s``):

- segments (default, ``segment_s=60``): the run is cut into consecutive segments of ``segment_s``
  seconds of log (a remainder shorter than half a segment joins the last one). Step k runs the
  forward filter over segment k starting from the filter state AND full covariance at the end of
  segment k-1 (running all segments with one constant action reproduces the one-pass forward filter;
  tested to 1e-6 m. Counters internal to the estimator kernel, e.g. the length of a running streak
  of rejected odometer readings, restart at a segment boundary). No smoother. The episode terminates after the last segment.
- whole run (``segment_s=None``): one step runs ``estimator.runner.estimate`` over the whole log
  (with the smoother when the estimator configuration says so, as ``pigtwin estimate`` does) and
  the episode terminates: a one-step episode, the setting the tuner (``pigtwin tune``) uses.

Episodes draw runs (scenario or family, and index) uniformly from ``scenarios`` x ``seeds`` using
the generator seeded by ``reset(seed=...)``; ``reset(options={"source": i, "index": n})`` picks a
run explicitly (i: position in ``scenarios``), and ``options={"noise": NoiseModel}`` fixes the filter
noise for the episode whatever the actions (evaluation of a given model). The twin and sensor simulations run once per run and
are cached on disk (``scenarios.runs``); loaded logs stay in memory in the environment instance, so a
step costs only the estimator.

## Action space

``Box(-1, 1, (len(params),), float32)``. Component i sets parameter ``params[i]`` to
``base[params[i]] * 10 ** (log10_range * a_i)``: with the default ``log10_range = 2`` the
multipliers span 0.01 .. 100 (a = 0 is the base model). Actions outside [-1, 1] are clipped.

## Observation space

``Box(low, high, (9 + 3 + len(params),), float32)``, finite bounds, only what a real system sees
(never the truth). For each aiding group g in (odometer, nhc, pendulum), over the PREVIOUS step's
segment (zeros at reset):

- ``log(mean nu^2)`` of the used normalized innovations nu = innovation / sqrt(S), clipped to
  [-10, 10] (0 for a consistent filter; > 0 the filter is over-confident);
- lag-1 autocorrelation of nu (first component) in [-1, 1] (white for a well-tuned filter);
- the fraction of candidate measurements the gates rejected, in [0, 1];

then, for the NEXT segment, from the logs: mean odometer speed [m/s] in [0, 20], mean path
curvature |omega_y,z| / speed [rad/m] in [0, 2], the fraction of the log already processed in
[0, 1]; then the previous action (multiplier exponents / log10_range) in [-1, 1].

## Rewards

``r = -ln(max(rms_h, 1 mm) / 1 m) - penalty``, rms_h the horizontal RMS position error over the
step's segment against the truth, and ``penalty = penalty_weight * max(0, |ln nis| - ln nis_tolerance)``
with nis the pooled mean nu^2 of all used aiding measurements of the segment (defaults 1.0 and 3:
no penalty while the filter's innovations are within a factor 3 of consistent). A diverged filter
(non-finite state) gets rms_h = 1e4 m and ends the episode. ``info`` carries the raw errors:
``horizontal_rms_m``, ``horizontal_max_m``, ``horizontal_final_m``, ``nis``, ``nis_groups``,
``penalty`` (nis = 0 when no aiding measurement was used), ``multipliers``, ``noise`` (the NoiseModel dict used), ``run`` and ``t_span_s``,
``consistency`` (the step's horizontal error over the filter's horizontal sigma, RMS over its epochs:
``horizontal_consistency``; 1 = consistent, > 1 overconfident), ``consistency_penalty``, ``gates`` and
``n_epochs`` (epochs scored).

With ``consistency_band=(lo, hi)`` the reward also loses ``consistency_weight x (max(0, ln(c / hi)) +
max(0, ln(lo / c)))``, c the step's consistency (a diverged or sigma-less step counts as c = 1000): the
tuner of issue 18 may not buy accuracy with overconfidence, nor with sigmas too large to mean anything.

## Starting state

The estimator's static initialisation (``estimator.init.initialize``) of the drawn run.

## Episode end

Terminated after the last segment (or after the single whole-run step), or on divergence. No
truncation (the episode length is the number of segments of the run).

## Arguments

``gymnasium.make("pigtwin/NoiseTuning-v0", scenarios=("gym-bends-1mps-v1",), seeds=(1, 2, 3, 4),
params=DEFAULT_PARAMS, log10_range=2.0, base_noise=None, segment_s=60.0, estimator=None,
penalty_weight=1.0, nis_tolerance=3.0, family_seed=1, cache_dir=None)``

- ``scenarios``: library scenario ids, scenario YAML paths or scenario family ids/paths.
- ``seeds``: run indices (sensor seeds of a scenario, run indices of a family).
- ``params``: NoiseModel fields to tune.
- ``base_noise``: None (the NoiseModel defaults), ``"matched"`` (each run's matched model, see
  scenarios.matched), a NoiseModel, a mapping of fields or a noise file path.
- ``estimator``: EstimatorConfig overrides (mapping, as the scenario ``estimator:`` section).
- ``cache_dir``: run cache (default ``$PIGTWIN_CACHE/gym`` or ``~/.cache/pigtwin/gym``).
- ``params`` may also name the gates ``GATE_PARAMS`` (EstimatorConfig fields ``odo_gate_sigma``,
  ``gate_sigma``; multipliers 10**(+-min(log10_range, log10 3))) and the straight-joint noises
  (``joint_axis_rad``, ``joint_dogleg_rad``); ``tunable_params(cfg)`` lists what matters for a configuration.
- ``consistency_band``, ``consistency_weight``: see Rewards (default None: no consistency term).
- ``scenarios`` entries may carry another IMU grade: ``REF[imu=PRESET]`` (scenarios.runs).

## Version History

- v0: initial version (issue 8). Issue 18 added, without changing the default spaces or rewards: gates and
  the straight-joint noises as parameters, ``consistency_band``, the ``consistency`` / ``n_epochs`` infos and
  ``reset(options={"gates": ...})`` next to ``"noise"``.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["NoiseTuningEnv", "DEFAULT_PARAMS", "GROUPS", "OBS_NAMES", "GATE_PARAMS", "noise_from_action",
           "gates_from_action", "action_from_noise", "tunable_params", "horizontal_consistency"]

def _tunable():
    """(observation groups with tunable noise in v0, their NoiseModel fields), from the registry."""
    from estimator.observations import registry
    obs = [o for o in registry() if o.tunable and o.name in _V0_GROUPS]
    return tuple(o.name for o in obs), tuple(f for o in obs for f in o.tunable)


_V0_GROUPS = ("odometer", "nhc", "pendulum")   # the observation statistics of v0's observation space
_IMU_PARAMS = ("gyro_arw_radps_rthz", "accel_vrw_mps2_rthz", "gyro_bias_sigma_radps", "gyro_bias_rw_radps_rts",
               "accel_bias_sigma_mps2")
GROUPS, _OBS_PARAMS = _tunable()          # odometer, nhc, pendulum
DEFAULT_PARAMS = _IMU_PARAMS + _OBS_PARAMS
# gates a tuner may set too (EstimatorConfig fields, not NoiseModel ones): the multiplier range of a
# gate is 10**(+-GATE_LOG10_RANGE) whatever log10_range is (a gate of 4 sigma spans 1.3 .. 12 sigma)
GATE_PARAMS = ("odo_gate_sigma", "gate_sigma")
GATE_LOG10_RANGE = math.log10(3.0)


def tunable_params(cfg=None, gates: bool = True) -> tuple:
    """Every parameter a tuner should search for the estimator configuration ``cfg``
    (estimator.config.EstimatorConfig; None: the defaults): the IMU terms, the ``tunable`` noise
    fields of each observation that ``cfg`` switches on (so the straight-joint constraint's joint
    axis and dogleg noise only when ``use_straight_joint``), and with ``gates`` the GATE_PARAMS."""
    from estimator.config import EstimatorConfig
    from estimator.observations import registry
    cfg = cfg or EstimatorConfig()
    out = list(_IMU_PARAMS)
    for o in registry():
        if o.tunable and o.enabled(cfg):
            out += [f for f in o.tunable if f not in out]
    if gates:
        out += list(GATE_PARAMS)
    return tuple(out)


def _param_range(p, log10_range):
    return min(float(log10_range), GATE_LOG10_RANGE) if p in GATE_PARAMS else float(log10_range)


def _group_cols():
    from estimator.observations import layout
    return layout().groups()
DIVERGED_RMS_M = 1e4


def _obs_names(params):
    n = []
    for g in GROUPS:
        n += [f"{g}_log_nis", f"{g}_autocorr", f"{g}_rejected"]
    return tuple(n + ["speed_mps", "curvature_radpm", "progress"] + [f"action_{p}" for p in params])


OBS_NAMES = _obs_names(DEFAULT_PARAMS)


def noise_from_action(base, action, params=DEFAULT_PARAMS, log10_range: float = 2.0):
    """The NoiseModel with ``params[i] = base.params[i] * 10**(log10_range * clip(action[i], -1, 1))``
    (gate parameters among ``params`` are skipped: ``gates_from_action``)."""
    a = np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0)
    if len(a) != len(params):
        raise ValueError(f"action has {len(a)} components, expected {len(params)}")
    kw = {p: getattr(base, p) * 10.0 ** (log10_range * float(x)) for p, x in zip(params, a) if p not in GATE_PARAMS}
    return dataclasses.replace(base, **kw)


def gates_from_action(cfg, action, params=DEFAULT_PARAMS, log10_range: float = 2.0) -> dict:
    """EstimatorConfig gate overrides of ``action``: ``{gate: cfg.gate * 10**(range * a)}`` for the
    GATE_PARAMS among ``params`` (range ``min(log10_range, GATE_LOG10_RANGE)``)."""
    a = np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0)
    return {p: float(getattr(cfg, p)) * 10.0 ** (_param_range(p, log10_range) * float(x))
            for p, x in zip(params, a) if p in GATE_PARAMS}


def action_from_noise(base, noise, params=DEFAULT_PARAMS, log10_range: float = 2.0) -> np.ndarray:
    """Inverse of ``noise_from_action`` (unclipped; gate parameters give 0)."""
    return np.array([0.0 if p in GATE_PARAMS else math.log10(getattr(noise, p) / getattr(base, p)) / log10_range
                     for p in params])


def horizontal_consistency(err_e, err_n, sig_e, sig_n) -> float:
    """RMS of the normalised horizontal position error: sqrt(mean((de^2 + dn^2) / (se^2 + sn^2))).
    1 for a consistent filter (the expected value of a 2-D Gaussian error's squared norm over its
    variance trace is 1); > 1 overconfident, < 1 conservative. NaN when nothing is finite."""
    v = np.asarray(sig_e, float) ** 2 + np.asarray(sig_n, float) ** 2
    e2 = np.asarray(err_e, float) ** 2 + np.asarray(err_n, float) ** 2
    ok = np.isfinite(e2) & np.isfinite(v) & (v > 0)
    return float(np.sqrt(np.mean(e2[ok] / v[ok]))) if ok.any() else float("nan")


def _as_noise(base):
    from estimator.config import NoiseModel
    if base is None:
        return NoiseModel()
    if isinstance(base, NoiseModel):
        return base
    if isinstance(base, dict):
        return NoiseModel.from_dict(base, path="base_noise")
    return NoiseModel.from_file(base)


class _Run:
    """One run's logs, truth and precomputed per-epoch arrays (independent of the noise model)."""

    def __init__(self, logs, truth, cfg, label):
        from estimator.init import initialize
        from estimator.runner import prepare_observations
        from navcore import geodesy as geo

        self.label, self.logs, self.cfg = label, logs, cfg
        self.init = initialize(logs)
        imu = logs.imu
        self.t = np.ascontiguousarray(imu["time_s"], dtype=np.float64)
        self.dth = np.ascontiguousarray(np.stack([imu[f"dtheta_{a}_rad"] for a in "xyz"], 1), dtype=np.float64)
        self.dvl = np.ascontiguousarray(np.stack([imu[f"dvel_{a}_mps"] for a in "xyz"], 1), dtype=np.float64)
        st = self.init.state
        self.k0 = int(np.argmin(np.abs(self.t - st.time_s)))
        rate = 1.0 / np.median(np.diff(self.t))
        self.dec = max(1, int(round(rate / cfg.update_rate_hz)))
        self.n_ep = (len(self.t) - 1 - self.k0) // self.dec + 1
        self.obs = prepare_observations(logs, self.t, self.k0, self.dec, cfg, self.n_ep,
                                        gyro_bias=getattr(self.init, "gyro_bias", None))
        self.t_ep = self.obs["t_ep"]
        from estimator.runner import extra_process_noise
        self.q_extra = extra_process_noise(logs, self.k0, self.dec, self.n_ep)   # saturated samples
        tt = np.asarray(truth["time_s"], float)
        inside = (self.t_ep >= tt[0]) & (self.t_ep <= tt[-1])
        self.truth_ok = inside
        self.lat_t = np.interp(self.t_ep, tt, truth["lat_rad"])
        self.lon_t = np.interp(self.t_ep, tt, truth["lon_rad"])
        h = np.interp(self.t_ep, tt, truth["height_m"])
        m, n = geo.radii(self.lat_t)
        self.m_h, self.n_h_cos = m + h, (n + h) * np.cos(self.lat_t)
        # what the logs show about the path (real-system observable): speed and curvature per epoch
        k = self.k0 + self.dec * np.arange(self.n_ep)
        w = np.hypot(np.asarray(imu["gyro_y_radps"])[k], np.asarray(imu["gyro_z_radps"])[k])
        odo_v, odo_ok = self.obs["data"][self.obs["layout"].index("odometer")]
        sp = np.where(odo_ok, np.abs(odo_v), 0.0)
        self.speed = sp
        self.curv = np.where(sp > 0.05, w / np.maximum(sp, 0.05), 0.0)

    def horizontal_error(self, lat, lon, j0, j1, components: bool = False):
        de = (lon - self.lon_t[j0:j1]) * self.n_h_cos[j0:j1]
        dn = (lat - self.lat_t[j0:j1]) * self.m_h[j0:j1]
        ok = self.truth_ok[j0:j1]
        if components:
            return de[ok], dn[ok]
        return np.hypot(de, dn)[ok]

    def horizontal_sigma(self, var_lat, var_lon, j0, j1):
        """(sigma east, sigma north) [m] at epochs j0..j1-1 inside the truth from the filter's latitude /
        longitude variances [rad^2] (state order of estimator.errormodel: ..., dlat 6, dlon 7, ...)."""
        ok = self.truth_ok[j0:j1]
        se = np.sqrt(np.maximum(var_lon, 0.0)) * self.n_h_cos[j0:j1]
        sn = np.sqrt(np.maximum(var_lat, 0.0)) * self.m_h[j0:j1]
        return se[ok], sn[ok]


def _segments(n_ep, seg_ep):
    if seg_ep is None or seg_ep >= n_ep - 1:
        return [(0, n_ep - 1)]
    edges = list(range(0, n_ep - 1, seg_ep)) + [n_ep - 1]
    if len(edges) > 2 and edges[-1] - edges[-2] < seg_ep // 2:
        del edges[-2]
    return list(zip(edges[:-1], edges[1:]))


class NoiseTuningEnv(gym.Env):
    __doc__ = __doc__
    metadata = {"render_modes": []}

    def __init__(self, scenarios=("gym-bends-1mps-v1",), seeds=(1, 2, 3, 4), params=DEFAULT_PARAMS,
                 log10_range: float = 2.0, base_noise=None, segment_s: float | None = 60.0, estimator=None,
                 penalty_weight: float = 1.0, nis_tolerance: float = 3.0, family_seed: int = 1, cache_dir=None,
                 render_mode=None, consistency_band=None, consistency_weight: float = 2.0):
        from estimator.config import NoiseModel
        from navcore.errors import InputError
        from scenarios.estimator_cfg import config_from_dict
        from scenarios.runs import resolve_sources

        super().__init__()
        if render_mode is not None:
            raise InputError("NoiseTuning-v0 has no render modes", field="render_mode")
        self.sources = resolve_sources(scenarios, family_seed)
        self.seeds = tuple(int(s) for s in (seeds if np.ndim(seeds) else [seeds]))
        if not self.seeds:
            raise InputError("no run seeds given", field="seeds")
        self.params = tuple(params)
        known = {f.name for f in dataclasses.fields(NoiseModel)} | set(GATE_PARAMS)
        for p in self.params:
            if p not in known:
                raise InputError(f"unknown noise parameter (expected one of: {', '.join(sorted(known))})",
                                 field=f"params.{p}")
        if not (log10_range > 0):
            raise InputError("must be > 0", field="log10_range")
        if segment_s is not None and not segment_s > 0:
            raise InputError("must be > 0 or None (whole run)", field="segment_s")
        self.log10_range = float(log10_range)
        self.segment_s = None if segment_s is None else float(segment_s)
        self.matched_base = isinstance(base_noise, str) and base_noise == "matched"
        self._base = None if self.matched_base else _as_noise(base_noise)
        # the noise model is the action: never replaced by the log's datasheet rule
        self.cfg = config_from_dict(dict(estimator or {}), where="estimator").replace(auto_noise=False)
        self.penalty_weight, self.nis_tolerance = float(penalty_weight), float(nis_tolerance)
        if consistency_band is not None:
            lo, hi = (float(x) for x in consistency_band)
            if not (0 < lo < hi and math.isfinite(hi)):
                raise InputError(f"expected (low, high) with 0 < low < high, got {consistency_band!r}",
                                 field="consistency_band")
            consistency_band = (lo, hi)
        self.consistency_band, self.consistency_weight = consistency_band, float(consistency_weight)
        self.cache_dir = None if cache_dir is None else Path(cache_dir)
        d = len(self.params)
        self.action_space = spaces.Box(-1.0, 1.0, (d,), np.float32)
        lo = [-10.0, -1.0, 0.0] * len(GROUPS) + [0.0, 0.0, 0.0] + [-1.0] * d
        hi = [10.0, 1.0, 1.0] * len(GROUPS) + [20.0, 2.0, 1.0] + [1.0] * d
        self.observation_space = spaces.Box(np.array(lo, np.float32), np.array(hi, np.float32), dtype=np.float32)
        self.obs_names = _obs_names(self.params)
        self._runs: dict = {}
        self._run = None
        self._seg = []
        self._k = 0
        self._state = None

    # ------------------------------------------------------------------ runs
    def get_run(self, source: int, index: int) -> _Run:
        key = (int(source), int(index))
        if key not in self._runs:
            from scenarios.runs import load_run_logs
            logs, truth = load_run_logs(self.sources[key[0]], key[1], self.cache_dir)
            self._runs[key] = _Run(logs, truth, self.cfg, (self.sources[key[0]].label, key[1]))
        return self._runs[key]

    def base_noise(self, run: _Run | None = None):
        if not self.matched_base:
            return self._base
        from scenarios.matched import matched_noise_from_meta
        run = run or self._run
        return matched_noise_from_meta(run.logs.meta, update_rate_hz=self.cfg.update_rate_hz)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        if "source" in options or "index" in options:
            src = int(options.get("source", 0))
            idx = int(options.get("index", self.seeds[0]))
            if not 0 <= src < len(self.sources):
                raise ValueError(f"options['source'] must be in [0, {len(self.sources)})")
        else:
            src = int(self.np_random.integers(len(self.sources)))
            idx = int(self.seeds[int(self.np_random.integers(len(self.seeds)))])
        self._run = r = self.get_run(src, idx)
        seg_ep = None if self.segment_s is None else max(2, int(round(self.segment_s * self.cfg.update_rate_hz)))
        self._seg = _segments(r.n_ep, seg_ep)
        self._k = 0
        self._state = None  # (q, v, llh, bias7, P) at the start of the next segment; None = initial
        self._prev_action = np.zeros(len(self.params))
        self._last_stats = np.zeros(3 * len(GROUPS))
        self._fixed_noise = options.get("noise")
        self._fixed_gates = dict(options.get("gates") or {})
        return self._observation(), {"run": list(r.label), "n_segments": len(self._seg)}

    def _observation(self):
        r = self._run
        if self._k < len(self._seg):
            j0, j1 = self._seg[self._k]
            sl = slice(j0, j1 + 1)
            mv = r.speed[sl] > 0.05
            speed = float(r.speed[sl].mean())
            curv = float(r.curv[sl][mv].mean()) if mv.any() else 0.0
            prog = j0 / max(r.n_ep - 1, 1)
        else:
            speed, curv, prog = 0.0, 0.0, 1.0
        o = np.concatenate([self._last_stats, [speed, curv, prog], self._prev_action])
        o = np.nan_to_num(o, nan=0.0, posinf=0.0, neginf=0.0)
        return np.clip(o, self.observation_space.low, self.observation_space.high).astype(np.float32)

    def step(self, action):
        if self._run is None:
            raise RuntimeError("call reset() before step()")
        if self._k >= len(self._seg):
            raise RuntimeError("episode is over; call reset()")
        a = np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0)
        r = self._run
        if self._fixed_noise is not None:
            noise = _as_noise(self._fixed_noise)
            gates = self._fixed_gates
        else:
            noise = noise_from_action(self.base_noise(r), a, self.params, self.log10_range)
            gates = gates_from_action(self.cfg, a, self.params, self.log10_range)
        cfg = self.cfg.replace(noise=noise, **gates)
        j0, j1 = self._seg[self._k]
        if self.segment_s is None:
            lat, lon, nrm, flag, finite, var = self._whole_run(r, cfg)
        else:
            lat, lon, nrm, flag, finite, var = self._segment(r, cfg, j0, j1)
        e = r.horizontal_error(lat, lon, j0, j1 + 1) if finite else np.zeros(0)
        cons = float("nan")
        if finite and e.size:
            de, dn = r.horizontal_error(lat, lon, j0, j1 + 1, components=True)
            se, sn = r.horizontal_sigma(var[:, 0], var[:, 1], j0, j1 + 1)
            cons = horizontal_consistency(de, dn, se, sn)
        diverged = (not finite) or (e.size > 0 and not np.all(np.isfinite(e)))
        if diverged or e.size == 0:
            rms = mx = fin = DIVERGED_RMS_M if diverged else float("nan")
        else:
            rms, mx, fin = float(np.sqrt(np.mean(e ** 2))), float(e.max()), float(e[-1])
        stats, nis, nis_g = self._innovation_stats(nrm, flag)
        pen = self.penalty_weight * max(0.0, abs(math.log(nis)) - math.log(self.nis_tolerance)) \
            if nis > 0 and math.isfinite(nis) else 0.0
        rr = rms if math.isfinite(rms) else DIVERGED_RMS_M
        pen_c = 0.0
        if self.consistency_band is not None:
            lo, hi = self.consistency_band
            c = cons if math.isfinite(cons) else 1e3
            pen_c = self.consistency_weight * (max(0.0, math.log(c / hi)) + max(0.0, math.log(lo / max(c, 1e-12))))
        reward = -math.log(max(rr, 1e-3)) - pen - pen_c
        self._k += 1
        self._prev_action = a
        self._last_stats = stats
        terminated = diverged or self._k >= len(self._seg)
        info = {"horizontal_rms_m": rms, "horizontal_max_m": mx, "horizontal_final_m": fin, "nis": nis,
                "nis_groups": nis_g, "penalty": pen, "consistency": cons, "consistency_penalty": pen_c,
                "diverged": bool(diverged), "gates": {k: float(getattr(cfg, k)) for k in GATE_PARAMS},
                "multipliers": {p: float(10.0 ** (self.log10_range * x)) for p, x in zip(self.params, a)},
                "noise": noise.to_dict(), "run": list(r.label), "segment": self._k - 1,
                "t_span_s": [float(r.t_ep[j0]), float(r.t_ep[j1])], "n_epochs": int(e.size)}
        return self._observation(), float(reward), bool(terminated), False, info

    # ------------------------------------------------------------------ estimator calls
    def _whole_run(self, r, cfg):
        from estimator.runner import estimate, observation_groups
        sol = estimate(r.logs, r.init, cfg, unaided=False)
        tab = sol.table
        n = len(tab["time_s"])
        groups = observation_groups()
        n_slots = max(c for cols in groups.values() for c in cols) + 1
        nrm = np.zeros((n, n_slots))
        flag = np.zeros((n, n_slots), np.int8)
        idx = {float(x): i for i, x in enumerate(tab["time_s"])}
        for g, cols in groups.items():
            inn = sol.innovations.get(g)
            if inn is None or not len(inn["time_s"]):
                continue
            rows = np.array([idx.get(float(x), -1) for x in inn["time_s"]])
            ok = rows >= 0
            nis = np.asarray(inn["nis"]).reshape(len(rows), -1)
            f = np.where(np.asarray(inn["used"]).reshape(len(rows), -1), 1,
                         np.where(np.asarray(inn["rejected"]).reshape(len(rows), -1), 2, 0))
            for c_i, c in enumerate(cols):
                nrm[rows[ok], c] = nis[ok, c_i]
                flag[rows[ok], c] = f[ok, c_i]
        lat, lon = np.asarray(tab["lat_rad"]), np.asarray(tab["lon_rad"])
        finite = bool(np.all(np.isfinite(lat)) and np.all(np.isfinite(lon)))
        # the table's sigmas back to latitude / longitude variances on the same radii as the errors
        sn, se = np.asarray(tab["sigma_n_m"], float), np.asarray(tab["sigma_e_m"], float)
        # the solution is at the filter epochs of the run, the same grid as r.t_ep
        if n != r.n_ep:
            lat = np.interp(r.t_ep, tab["time_s"], lat)
            lon = np.interp(r.t_ep, tab["time_s"], lon)
            sn, se = np.interp(r.t_ep, tab["time_s"], sn), np.interp(r.t_ep, tab["time_s"], se)
        var = np.stack([(sn / r.m_h) ** 2, (se / r.n_h_cos) ** 2], 1)
        return lat, lon, nrm, flag, finite, var

    def _segment(self, r, cfg, j0, j1):
        from estimator.runner import initial_covariance
        if self._state is None:
            st = r.init.state
            q, v = np.asarray(st.q_nb, float), np.asarray(st.vel_n, float)
            llh = np.array([st.lat_rad, st.lon_rad, st.height_m])
            bias = np.concatenate([r.init.gyro_bias, r.init.accel_bias, [0.0]])
            P = initial_covariance(cfg, st.lat_rad, st.height_m)
        else:
            q, v, llh, bias, P = self._state
        from estimator.runner import run_filter, slice_observations
        from estimator.stages import ImuInput, InitState
        obs = slice_observations(r.obs, j0, j1)
        with np.errstate(all="ignore"):
            qx = None if r.q_extra is None else r.q_extra[j0:j1 + 1]
            out = run_filter(ImuInput(r.t, r.dth, r.dvl, qx), InitState(q, v, llh, bias, P), obs, cfg,
                             r.k0 + r.dec * j0, r.dec, 1.0, False)
        nav, b = out["nav"], out["bias"]
        P_last = out["P_end"]
        finite = bool(np.all(np.isfinite(nav)) and np.all(np.isfinite(P_last)))
        self._state = (nav[-1, 0:4].copy(), nav[-1, 4:7].copy(), nav[-1, 7:10].copy(), b[-1].copy(), P_last)
        return nav[:, 7], nav[:, 8], out["nrm"], out["flag"], finite, np.asarray(out["dP"])[:, 6:8]

    def _innovation_stats(self, nrm, flag):
        stats, num, den, per = [], 0.0, 0, {}
        group_cols = _group_cols()
        for g in GROUPS:
            cols = group_cols[g]
            f = flag[:, cols]
            used = (f == 1) | (f == 3)
            cand = f > 0
            if used.any():
                nu = nrm[:, cols][used]
                m2 = float(np.mean(nu ** 2))
                num += float(np.sum(nu ** 2))
                den += int(nu.size)
                per[g] = m2
                x = nrm[:, cols[0]][used[:, 0]]
                ac = 0.0
                if len(x) > 3 and np.std(x) > 0:
                    ac = float(np.corrcoef(x[:-1], x[1:])[0, 1])
                stats += [math.log(max(m2, 1e-12)), ac, float((f == 2).sum()) / max(int(cand.sum()), 1)]
            else:
                stats += [0.0, 0.0, float((f == 2).sum()) / max(int(cand.sum()), 1)]
        nis = num / den if den else 0.0
        return np.nan_to_num(np.array(stats)), nis, per
