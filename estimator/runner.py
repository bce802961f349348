"""Thin runner: logs + initial state + config -> Solution (filter, smoother, reverse combination).

Everything heavy runs in the compiled closed loop (``estimator.kernels`` instantiates
``loop_template.run_loop`` for the observation set; the stages are in ``estimator.stages``). This
module lets every registered observation prepare its per-epoch data (``estimator.observations``),
calls the kernel, runs the backward smoother pass, and assembles the navcore ``solution`` table.

Outputs are at the filter *epoch* rate (``update_rate_hz``, 100 Hz by default), not the IMU rate.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from navcore import geodesy as geo
from navcore import rotations as rot
from navcore.errors import InputError

from . import observations as obs_registry
from .config import EstimatorConfig
from .errormodel import CONSIDER_STATES, STATE_NAMES
from .observations._util import get as _get
from .observations.pendulum import pendulum_kinematics
from .ukf import ukf_weights

__all__ = ["Solution", "estimate", "prepare_observations", "slice_observations", "run_filter", "pendulum_kinematics",
           "initial_covariance", "observation_groups", "extra_process_noise"]


def extra_process_noise(logs, k0: int, dec: int, n_ep: int):
    """(n_ep, 6) extra process noise of the epochs with saturated IMU samples, per body axis (the
    log's datasheet range; estimator.datasheet.clipping_variance), or None without a datasheet."""
    from .datasheet import clipping_variance, datasheet_from_meta
    ds = datasheet_from_meta(_get(logs, "meta") or {})
    return None if ds is None else clipping_variance(_get(logs, "imu"), ds, k0, dec, n_ep)


def _datasheet_config(cfg: EstimatorConfig, logs, init):
    """(config, datasheet or None, notes): with ``cfg.auto_noise`` and an IMU datasheet in the log's
    meta.json, the noise model and initial sigmas by estimator.datasheet's rule."""
    from .datasheet import datasheet_from_meta, initial_sigmas, noise_model
    meta = _get(logs, "meta") or {}
    ds = datasheet_from_meta(meta)
    if ds is None:
        return cfg, None, []
    if not cfg.auto_noise:
        return cfg, ds, [f"noise model as given (IMU datasheet {ds.name!r} used for the clipping limits only)"]
    static_s = float(_get(init, "static_s") or 0.0)
    imu_meta = meta.get("imu") if isinstance(meta.get("imu"), dict) else {}
    removed = imu_meta.get("static_reference") is not None
    nm = noise_model(ds, cfg.noise)
    ini = initial_sigmas(ds, static_s, removed, cfg.initial)
    note = (f"noise and initial sigmas from the IMU datasheet {ds.name!r} (estimator.datasheet; static "
            f"segment {static_s:.1f} s, turn-on biases {'removed by the logger' if removed else 'in the data'})")
    return cfg.replace(noise=nm, initial=ini), ds, [note]


def observation_groups(observations=None) -> dict:
    """name -> slot indices of every observation in the (default) registry."""
    return obs_registry.layout(observations).groups()


@dataclass
class Solution:
    """The estimator's result.

    table: navcore 'solution' table dict: the forward/reverse combination if
        ``config.combine_reverse``, else the smoothed one if ``config.smooth``, else the filter's.
    filter_table: the forward filter's table (same columns); smoothed_table, reverse_table: the
        smoother's and the reverse filter's (None when not run).
    innovations: per observation group: time_s (k,), nis (k, n) normalised innovations,
        used (k, n) bool, rejected (k, n) bool (rows = epochs where the group was a candidate).
    states: time_s, names, dx (filter corrections fed back at each epoch), sigma (filter 1-sigma),
        and when smoothing: smoothed_dx (smoothed error of the filter state), smoothed_sigma.
    unaided: pure mechanization from the same initial state and biases (estimator.mechanization
        .integrate, kept at the epoch times).
    """

    table: dict
    filter_table: dict
    innovations: dict
    states: dict
    unaided: dict | None
    config: EstimatorConfig
    reverse_table: dict | None = None
    smoothed_table: dict | None = None
    notes: list = field(default_factory=list)


# ----------------------------------------------------------------------------- inputs
def _imu(logs):
    imu = _get(logs, "imu")
    if imu is None:
        raise InputError("logs have no IMU table", field="imu")
    t = np.ascontiguousarray(imu["time_s"], dtype=np.float64)
    th = np.ascontiguousarray(np.stack([imu[f"dtheta_{a}_rad"] for a in "xyz"], axis=1), dtype=np.float64)
    dv = np.ascontiguousarray(np.stack([imu[f"dvel_{a}_mps"] for a in "xyz"], axis=1), dtype=np.float64)
    return t, th, dv


def _init_parts(init):
    """(NavState, gyro_bias (3,), accel_bias (3,)) from an InitResult or a NavState."""
    state = _get(init, "state")
    if state is None:
        state = init
    gb = _get(init, "gyro_bias") if state is not init else None
    ab = _get(init, "accel_bias") if state is not init else None
    gb = np.zeros(3) if gb is None else np.asarray(gb, float).reshape(3)
    ab = np.zeros(3) if ab is None else np.asarray(ab, float).reshape(3)
    return state, gb, ab


def initial_covariance(cfg: EstimatorConfig, lat: float, h: float) -> np.ndarray:
    ini, nm = cfg.initial, cfg.noise
    m, n = geo.radii(lat)
    sg = ini.gyro_bias_radps if ini.gyro_bias_radps is not None else nm.gyro_bias_sigma_radps
    sa = ini.accel_bias_mps2 if ini.accel_bias_mps2 is not None else nm.accel_bias_sigma_mps2
    sg = max(sg, 1e-9)
    sa = max(sa, 1e-7)
    d = list(ini.attitude_rad) + [ini.velocity_mps] * 3 + [
        ini.horizontal_m / (m + h), ini.horizontal_m / ((n + h) * math.cos(lat)), ini.vertical_m] + [sg] * 3 + [sa] * 3
    if cfg.n_states > 15:
        d.append(nm.odo_scale_sigma)
    return np.diag(np.square(d))


def prepare_observations(logs, t, k0, dec, cfg: EstimatorConfig, n_ep: int, gyro_bias=None, *,
                         observations=None, lever_arm=(0.0, 0.0, 0.0)) -> dict:
    """Per-epoch observation data for the kernel (epoch j = IMU sample k0 + j*dec).

    Returns {"t_ep", "layout" (estimator.observations.Layout), "data" (one tuple of arrays per
    observation, registry order), "ctx" (the PrepareContext, which also holds the odometer lever
    arm for the parameter records)}."""
    lay = obs_registry.layout(observations)
    gb = np.zeros(3) if gyro_bias is None else np.asarray(gyro_bias, float).reshape(3)
    ctx = obs_registry.PrepareContext(t=t, k0=int(k0), dec=int(dec), n_ep=int(n_ep), cfg=cfg, gyro_bias=gb,
                                      logs=logs)
    ctx.cache["lever_arm"] = tuple(float(x) for x in lever_arm)
    return {"t_ep": ctx.t_ep, "layout": lay, "data": obs_registry.prepare_all(lay, logs, ctx), "ctx": ctx}


def slice_observations(obs: dict, j0: int, j1: int) -> dict:
    """The prepared observations of epochs j0..j1 (inclusive), e.g. for a segment of a run."""
    data = tuple(tuple(a[j0:j1 + 1] if a.shape[0] == len(obs["t_ep"]) else a for a in d) for d in obs["data"])
    return dict(obs, t_ep=obs["t_ep"][j0:j1 + 1], data=data)


# ----------------------------------------------------------------------------- kernel call
def loop_parameters(cfg: EstimatorConfig, nx: int, k0: int, dec: int, w_sign: float, node_every: int,
                    k_stop: int = 2 ** 62):
    """The loop's named parameter record (stages.LoopPar) from the configuration (k_stop: the first
    IMU sample the call does not run; default: run to the end)."""
    from .stages import LoopPar
    nm = cfg.noise
    sqrt_c, wm0, wc0, wi = ukf_weights(nx + 6, cfg.ukf_alpha, cfg.ukf_beta, cfg.ukf_kappa)
    return LoopPar(int(k0), int(k_stop), int(dec), float(w_sign), int(node_every), 2 if cfg.heading_consider else 0,
                   cfg.gate_max_reject_s, cfg.gate_readmit_inflation,
                   nm.gyro_arw_radps_rthz, nm.accel_vrw_mps2_rthz, nm.bias_psd("gyro"), nm.bias_psd("accel"),
                   nm.gyro_bias_tau_s, nm.accel_bias_tau_s, nm.odo_scale_rw_rts ** 2,
                   nm.gyro_scale_misalignment ** 2 * (0.5 * math.pi), sqrt_c, wm0, wc0, wi)


def run_filter(imu, init, obs: dict, cfg: EstimatorConfig, k0: int, dec: int, w_sign: float = 1.0,
               smooth: bool = True, progress=None) -> dict:
    """Run the compiled closed loop (estimator.kernels) over ``imu`` (stages.ImuInput) from ``init``
    (stages.InitState); returns the raw per-epoch arrays, the final covariance ``P_end`` and, when
    smoothing, the smoothed corrections. ``progress(fraction)``, if given, is called as the loop
    runs (it then runs in about 100 pieces; the answer is the same)."""
    from . import kernels
    from .stages import ImuInput, InitState, make_out, make_work, record_types
    # writable contiguous float64 copies: one compiled signature whatever the caller passes
    init = InitState(*(np.array(a, dtype=np.float64, order="C") for a in init))
    lay = obs["layout"]
    n_ep = len(obs["t_ep"])
    q_extra = np.zeros((n_ep, 6)) if imu.q_extra is None else imu.q_extra
    imu = ImuInput(*(np.ascontiguousarray(a, dtype=np.float64) for a in (*imu[:3], q_extra)))
    nx = init.P.shape[0]
    n_ep = len(obs["t_ep"])
    node_every = max(1, int(round(cfg.smoother_node_interval_s * cfg.update_rate_hz))) if smooth else 0
    ns = (n_ep // max(node_every, 1)) + 2 if smooth else 1
    lp = loop_parameters(cfg, nx, k0, dec, w_sign, node_every)
    par = obs_registry.params_all(lay, cfg, obs["ctx"])
    mod = kernels.kernel(lay, cfg.filter, smooth)
    t0 = kernels.announce_compile(mod, cfg.filter)
    state = np.zeros(3, np.int64)
    n_imu = len(imu.time_s)
    use = lay.use_flags(cfg)
    if t0 is not None:
        # first use: compile the loop by signature before allocating the records (their constructors
        # may meanwhile be compiled by estimator.precompile's second process)
        import numba
        W, O = record_types()
        mod.run_loop.compile((numba.typeof(imu), numba.typeof(init), numba.typeof(lp), numba.typeof(obs["data"]),
                              numba.typeof(par), numba.typeof(use), W, O, numba.typeof(state)))
    out = make_out(n_ep, nx, lay.n_slots, ns)
    w = make_work(nx, lay.n_slots, len(lay.observations), lay.n_aux, lay.n_mem, CONSIDER_STATES)
    w.slot_obs[:] = [i for i, o in enumerate(lay.observations) for _ in o.slots]
    w.readmit[:] = [1 if o.readmit else 0 for o in lay.observations]
    if progress is None:
        n_nodes = mod.run_loop(imu, init, lp, obs["data"], par, use, w, out, state)
    else:
        piece = max(100 * dec, (n_imu - k0) // 100)
        while state[0] < n_imu:
            k_stop = min(n_imu, (int(state[0]) or k0 + 1) + piece)
            n_nodes = mod.run_loop(imu, init, lp._replace(k_stop=k_stop), obs["data"], par, use, w, out, state)
            progress(min(1.0, (int(state[0]) - k0) / max(1, n_imu - k0)))
    kernels.compiled(mod)
    if t0 is not None:
        import sys
        print(f"pigtwin: filter compiled and run in {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    res = dict(t_ep=obs["t_ep"], nav=out.nav, bias=out.bias, dx=out.dx, dP=out.dP, nrm=out.nrm, flag=out.flag,
               P_end=out.P_last)
    if smooth:
        res.update(_smooth(out, n_nodes, obs, cfg))
    return res


def _smooth(out, n_nodes, obs, cfg) -> dict:
    """Backward pass over the nodes and the smoothed corrections at every epoch."""
    from .smoother import backward_pass, interpolate_corrections
    nx = out.P_last.shape[0]
    s_nodes = np.zeros((n_nodes + 1, nx))
    ps_nodes = np.zeros((n_nodes + 1, nx))
    backward_pass(out.node_a, out.node_J, out.node_W, n_nodes, out.P_last, s_nodes, ps_nodes)
    # Schmidt consider states (heading, z-gyro bias) keep the filter's value in the smoother too, unless
    # an in-filter fix released them (the smoother then carries their heading information backwards)
    keep = _consider_kept(cfg, obs)
    cons = list(CONSIDER_STATES)
    if keep:
        s_nodes[:, cons] = 0.0
    ne = out.node_epoch[:n_nodes + 1]
    s, ps = interpolate_corrections(ne, s_nodes, ps_nodes, out.dx, obs["t_ep"])
    if keep:
        ps[:, cons] = out.dP[:, cons]
    return dict(node_epoch=ne, s_nodes=s_nodes, ps_nodes=ps_nodes, s=s, ps=ps)


def _consider_kept(cfg, obs) -> bool:
    """Whether the heading / z-gyro bias stay Schmidt consider states for the whole run (no in-filter
    fix released them)."""
    lay = obs["layout"]
    released = any(o.releases_consider and o.enabled(cfg) and _has_rows(o, d)
                   for o, d in zip(lay.observations, obs["data"]))
    return cfg.heading_consider and not released


def _add_heading_track_variance(fw, cfg, P0, smooth, body_rotation=None):
    """Add what the held heading does to the horizontal position (estimator.headingvar) to the
    filter's (and smoother's) position variances, in place (lat / lon in rad^2)."""
    from .headingvar import HeadingErrorModel, heading_track_variance
    nav = fw["nav"]
    nm = cfg.noise
    own_scale = cfg.estimate_odo_scale
    model = HeadingErrorModel(P0[2, 2], P0[11, 11], nm.gyro_arw_radps_rthz, nm.bias_psd("gyro"), nm.gyro_bias_tau_s,
                              0.0 if own_scale else nm.odo_scale_sigma, 0.0 if own_scale else nm.odo_scale_rw_rts,
                              nm.gyro_scale_misalignment)
    z = heading_track_variance(fw["t_ep"], nav[:, 4], nav[:, 5], model, var_psi=fw["dP"][:, 2],
                               body_rotation_rad=body_rotation)
    lat, h = nav[:, 7], nav[:, 9]
    m, n = geo.radii(lat)
    for key in ("dP", "ps") if smooth else ("dP",):
        fw[key][:, 6] += z[:, 1] / (m + h) ** 2
        fw[key][:, 7] += z[:, 0] / ((n + h) * np.cos(lat)) ** 2
        fw[key][:, 2] = np.maximum(fw[key][:, 2], z[:, 3])     # heading: the model's when larger
    fw["track_var"] = z[:, :2]       # E, N [m^2]: replaced by a closure adjustment's own posterior


def _has_rows(o, data) -> bool:
    """Whether an observation has any valid epoch (its last data array is the validity flag)."""
    ok = data[-1]
    return bool(ok.dtype == np.bool_ and np.any(ok))


def apply_errors(nav, bias, s):
    """Correct a nav history (q, v, llh) and biases with estimated errors s (computed - true)."""
    nav = nav.copy()
    bias = bias.copy()
    dq = rot.quat_from_rotvec(s[:, 0:3])
    q = rot.quat_multiply(dq, nav[:, 0:4])
    nav[:, 0:4] = rot.quat_normalize(q)
    nav[:, 4:7] -= s[:, 3:6]
    nav[:, 7:10] -= s[:, 6:9]
    bias[:, 0:6] += s[:, 9:15]
    if s.shape[1] > 15:
        bias[:, 6] += s[:, 15]
    return nav, bias


def solution_table(t_ep, nav, bias, var, odo_scale=False) -> dict:
    lat, lon, h = nav[:, 7], nav[:, 8], nav[:, 9]
    v = nav[:, 4:7]
    roll, pitch, heading = rot.euler_from_dcm(rot.dcm_from_quat(nav[:, 0:4]))
    m, n = geo.radii(lat)
    sp = np.linalg.norm(v, axis=1)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (sp[1:] + sp[:-1]) * np.diff(t_ep))])
    sd = np.sqrt(np.maximum(var, 0))
    tab = {
        "time_s": t_ep, "arclength_m": arc, "lat_rad": lat, "lon_rad": lon, "height_m": h,
        "vel_e_mps": v[:, 0], "vel_n_mps": v[:, 1], "vel_u_mps": v[:, 2],
        "roll_rad": roll, "pitch_rad": pitch, "heading_rad": heading,
        "sigma_e_m": sd[:, 7] * (n + h) * np.cos(lat), "sigma_n_m": sd[:, 6] * (m + h), "sigma_u_m": sd[:, 8],
        "sigma_vel_e_mps": sd[:, 3], "sigma_vel_n_mps": sd[:, 4], "sigma_vel_u_mps": sd[:, 5],
        "sigma_roll_rad": sd[:, 0], "sigma_pitch_rad": sd[:, 1], "sigma_heading_rad": sd[:, 2],
    }
    for i, a in enumerate("xyz"):
        tab[f"gyro_bias_{a}_radps"] = bias[:, i]
        tab[f"accel_bias_{a}_mps2"] = bias[:, 3 + i]
    tab["q_x"], tab["q_y"], tab["q_z"], tab["q_w"] = (nav[:, i] for i in range(4))
    if odo_scale:
        tab["odo_scale_error"] = bias[:, 6]
        tab["sigma_odo_scale_error"] = sd[:, 15]
    return {k: np.ascontiguousarray(val, dtype=np.float64) for k, val in tab.items()}


def _innovations(t_ep, nrm, flag, lay):
    """Per observation: time_s (all epochs), nis (normalised innovations, 0 where not a candidate),
    used / rejected / readmitted (used only because its gate was forced open after a long rejection) /
    available flags (views and small bool arrays, no per-group copies)."""
    out = {}
    for name, cols in lay.groups().items():
        sl = slice(cols[0], cols[-1] + 1)
        f = flag[:, sl]
        out[name] = {"time_s": t_ep, "nis": nrm[:, sl], "used": (f == 1) | (f == 3), "rejected": f == 2,
                     "readmitted": f == 3, "available": f > 0}
    return out


# ----------------------------------------------------------------------------- public
def numba_disabled() -> bool:
    import numba
    return bool(numba.config.DISABLE_JIT)


def estimate(logs, init, config: EstimatorConfig | None = None, *, unaided: bool = True,
             observations=None, progress=None) -> Solution:
    """Run the estimator on ``logs`` from ``init`` (InitResult or NavState at an IMU sample time).
    ``progress(fraction)``: called as the forward filter runs (see ``run_filter``).

    ``observations``: the observation set (default: ``estimator.observations.registry()``)."""
    cfg = config or EstimatorConfig()
    t, dth, dvl = _imu(logs)
    state, gb, ab = _init_parts(init)
    cfg, ds, notes = _datasheet_config(cfg, logs, init)
    k0 = int(np.argmin(np.abs(t - state.time_s)))
    if abs(t[k0] - state.time_s) > 1e-6:
        raise InputError(f"initial state time {state.time_s} is not an IMU sample time", field="time_s")
    rate = 1.0 / np.median(np.diff(t))
    dec = max(1, int(round(rate / cfg.update_rate_hz)))
    n_ep = (len(t) - 1 - k0) // dec + 1
    if n_ep < 3:
        raise InputError("too few IMU samples after the initial state", field="time_s")
    if not numba_disabled():
        from . import kernels, precompile
        precompile.start(kernels.kernel(obs_registry.layout(observations), cfg.filter, cfg.smooth), cfg.filter,
                         cfg.smooth)
    lever = cfg.odo_lever_arm_m
    if lever is None:
        meta = _get(logs, "meta") or {}
        la = meta.get("odometer_lever_arm_m") if isinstance(meta, dict) else None
        lever = tuple(float(x) for x in la) if la is not None and len(la) == 3 else (0.0, 0.0, 0.0)
    obs = prepare_observations(logs, t, k0, dec, cfg, n_ep, gyro_bias=gb, observations=observations,
                               lever_arm=lever)
    from .stages import ImuInput, InitState
    P0 = initial_covariance(cfg, state.lat_rad, state.height_m)
    init0 = InitState(np.asarray(state.q_nb, float).copy(), np.asarray(state.vel_n, float).copy(),
                      np.array([state.lat_rad, state.lon_rad, state.height_m]), np.concatenate([gb, ab, [0.0]]), P0)
    q_extra = extra_process_noise(logs, k0, dec, n_ep)
    n_clip = 0 if q_extra is None else int(np.count_nonzero(q_extra.any(axis=1)))
    if n_clip:
        notes.append(f"IMU saturated in {n_clip} filter epochs (datasheet range): their increments are "
                     "distrusted (process noise added)")
    from .shocks import shock_process_noise
    q_shock = shock_process_noise(logs, cfg, t, k0, dec, n_ep)
    if q_shock is not None:
        notes.append(f"IMU lateral velocity transients (weld shocks) in {int(np.count_nonzero(q_shock.any(axis=1)))} "
                     "filter epochs: velocity process noise widened (estimator.shocks)")
        q_extra = q_shock if q_extra is None else q_extra + q_shock
    imu = ImuInput(t, dth, dvl, q_extra)
    fw = run_filter(imu, init0, obs, cfg, k0, dec, 1.0, cfg.smooth, progress=progress)
    un = None
    if unaided:
        # pure mechanization from the same initial state, kept at the epoch rate (memory)
        from .mechanization import integrate
        full = integrate(t[k0:], dth[k0:], dvl[k0:], state, gb, ab)
        sel = slice(0, (n_ep - 1) * dec + 1, dec)
        un = {k: np.array(v[sel]) for k, v in full.items()}
        del full
    if cfg.filter == "ekf" and _consider_kept(cfg, obs):
        # the EKF's aiding rows do not see the held heading (stages.consider_unseen); the UKF's do
        cs = np.cumsum(dth[k0:k0 + (n_ep - 1) * dec + 1], axis=0)[::dec]
        _add_heading_track_variance(fw, cfg, P0, cfg.smooth, body_rotation=cs - cs[0])
    osc = cfg.estimate_odo_scale
    ftab = solution_table(fw["t_ep"], fw["nav"], fw["bias"], fw["dP"], osc)
    states = {"time_s": fw["t_ep"], "names": STATE_NAMES[:P0.shape[0]], "dx": fw["dx"], "sigma": fw["dP"]}
    table = ftab
    sm_nav, sm_var, sm_bias = None, None, None
    if cfg.smooth:
        sm_nav, sm_bias = apply_errors(fw["nav"], fw["bias"], fw["s"])
        sm_var = fw["ps"]
        table = solution_table(fw["t_ep"], sm_nav, sm_bias, sm_var, osc)
        states.update(smoothed_dx=fw["s"], smoothed_sigma=np.sqrt(np.maximum(fw["ps"], 0)),
                      node_epoch=fw["node_epoch"], node_sigma=np.sqrt(np.maximum(fw["ps_nodes"], 0)))
    rtab = None
    smtab = table if cfg.smooth else None
    if cfg.combine_reverse:
        from .reverse import run_reverse_and_combine
        table, rtab, note = run_reverse_and_combine(imu, k0, dec, obs, fw, cfg)
        notes.append(note)
    mk = _get(logs, "markers")
    if cfg.marker_adjust and cfg.use_markers and mk is not None and len(mk["time_s"]):
        from .markeradjust import adjust_to_fixes
        nm = cfg.noise
        # the closure's gamma prior: the noise model's gyro scale factor + misalignment, else the log's
        # datasheet's (a noise file that leaves the term out does not make the gyro perfect)
        sg = nm.gyro_scale_misalignment or (0.0 if ds is None else ds.gyro["scale_factor_ppm"] * 1e-6
                                            + ds.gyro["misalignment_mrad"] * 1e-3)
        table = adjust_to_fixes(table, mk, gyro_bias_sigma_radps=nm.gyro_bias_sigma_radps,
                                gyro_bias_rw_radps_rts=nm.gyro_bias_rw_radps_rts,
                                gyro_arw_radps_rthz=nm.gyro_arw_radps_rthz, odo_scale_sigma=nm.odo_scale_sigma,
                                gyro_scale_sigma=sg,
                                track_var=None if cfg.combine_reverse else fw.get("track_var"))
        notes.append(f"closure-adjusted to {len(mk['time_s'])} surveyed fixes (estimator.markeradjust)")
    np.sqrt(fw["dP"], out=fw["dP"])          # states["sigma"], in place (memory)
    return Solution(table=table, filter_table=ftab, innovations=_innovations(fw["t_ep"], fw["nrm"], fw["flag"], obs["layout"]),
                    states=states, unaided=un, config=cfg, reverse_table=rtab,
                    smoothed_table=smtab, notes=notes)
