"""Issue 15: weld-crossing response, cup-wall vibration, doglegs: physics against independent solutions."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from twin.config import DriveConfig, TwinConfig
from twin.pig import PigConfig, load_pig


# ----------------------------------------------------------------------------- closed form vs ODE
def _two_dof_ode(pig, bore_in, kinks, e_z, t_eval):
    """Heave/pitch of the pig from the full 2x2 equations (cups at +-a, no decoupling) by solve_ivp."""
    from scipy.integrate import solve_ivp

    from twin.weldshock import modes
    md = modes(pig, bore_in)
    m = pig.mass_kg
    I = (2 * pig.cup_radial_stiffness_npm * md.a ** 2) / md.w_pitch ** 2
    k, c = pig.cup_radial_stiffness_npm, pig.cup_radial_damping_nspm
    xs = {"front": md.a, "rear": -md.a}

    def base(t, cup):
        tk, sl = kinks[cup]
        u = sum(sl[j] * max(t - tk[j], 0.0) for j in range(4))
        du = sum(sl[j] * (t > tk[j]) for j in range(4))
        return e_z * u, e_z * du

    def rhs(t, y):
        z, th, vz, vth = y
        Fz = 0.0
        M = 0.0
        for cup, x in xs.items():
            u, du = base(t, cup)
            F = k * (u - (z - th * x)) + c * (du - (vz - vth * x))
            Fz += F
            M += -x * F
        return [vz, vth, Fz / m, M / I]

    tb = sorted(set(np.concatenate([kinks["front"][0], kinks["rear"][0]])))
    y = np.zeros(4)
    out = np.zeros((len(t_eval), 4))
    edges = [t_eval[0]] + [x for x in tb if t_eval[0] < x < t_eval[-1]] + [t_eval[-1]]
    for a, b in zip(edges[:-1], edges[1:]):          # integrate piecewise between the kinks (the input is C0)
        m_ = (t_eval >= a) & (t_eval <= b)
        sol = solve_ivp(rhs, (a, b), y, t_eval=t_eval[m_], rtol=1e-10, atol=1e-13, method="DOP853")
        out[m_] = sol.y.T
        y = solve_ivp(rhs, (a, b), y, rtol=1e-10, atol=1e-13, method="DOP853").y[:, -1]
    acc = np.array([rhs(t, yy)[2:] for t, yy in zip(t_eval, out)])
    return out, acc


@pytest.mark.parametrize("v", [0.5, 1.0, 3.0])
def test_weld_response_matches_two_dof_ode_and_rear_cup_lags_l_over_v(v):
    from twin.weldshock import FINE_FACTOR, _channels, bead_kinks, modes

    pig = PigConfig()
    bore = 0.2986
    a = pig.cup_spacing_m / 2
    w = 0.02
    # constant speed, IMU at the centre: the front cup reaches arclength s at (s - a) / v, the rear one (s + a) / v
    kinks = {"front": bead_kinks(lambda s: (np.asarray(s) - a) / v, 1.0, w),
             "rear": bead_kinks(lambda s: (np.asarray(s) + a) / v, 1.0, w)}
    assert kinks["rear"][0][0] - kinks["front"][0][0] == pytest.approx(pig.cup_spacing_m / v, rel=1e-12)
    e_z = 0.002
    t = np.linspace(kinks["front"][0][0] - 0.01, kinks["rear"][0][3] + 0.3, 6000)
    md = modes(pig, bore)
    ch = _channels(t, kinks, np.array([0.0, e_z]), md, 0)
    acc = _channels(t, kinks, np.array([0.0, e_z]), md, 2)
    ode, ode_acc = _two_dof_ode(pig, bore, kinks, e_z, t)
    np.testing.assert_allclose(ch[:, 0], ode[:, 0], atol=1e-9)          # heave [m]
    np.testing.assert_allclose(ch[:, 1], ode[:, 1], atol=1e-8)          # pitch [rad]
    scale = np.abs(ode_acc).max(axis=0)
    np.testing.assert_allclose(acc[:, 0], ode_acc[:, 0], atol=1e-6 * scale[0])
    np.testing.assert_allclose(acc[:, 1], ode_acc[:, 1], atol=1e-6 * scale[1])
    assert np.all(ch[:, 2:] == 0)                                      # no lateral base motion -> no sway / yaw
    assert FINE_FACTOR >= 4


def test_single_cup_ramp_peak_acceleration_closed_form():
    """One cup, one ramp of slope beta: a(0+) = 2 zeta w beta (the damper), envelope w beta / sqrt(1 - zeta^2)."""
    from twin.weldshock import ramp_response

    w, z = 2 * math.pi * 13.0, 0.15
    t = np.linspace(0, 0.5, 200001)
    acc = ramp_response(t, w, z, 2)
    assert acc[1] == pytest.approx(2 * z * w, rel=1e-3)
    assert acc.max() <= w / math.sqrt(1 - z * z) * (1 + 1e-9)
    # derivatives are consistent: integrate the acceleration twice back to the displacement
    a0 = acc.copy()
    a0[0] = 2 * z * w                                   # the right limit at t = 0 (the function is 0 at t <= 0)
    vel = np.concatenate([[0], np.cumsum(0.5 * (a0[1:] + a0[:-1]) * np.diff(t))])
    np.testing.assert_allclose(vel, ramp_response(t, w, z, 1), atol=1e-6)
    # a bead lifts the cup for (2/3 width) / v: the shock grows with speed until the bead is shorter than the
    # body's period; at 0.5 .. 3 m/s the peak body acceleration of a 2 mm / 20 mm bead rises monotonically
    from twin.weldshock import _channels, bead_kinks, modes
    md = modes(PigConfig(), 0.2986)
    peaks = []
    for v in (0.5, 1.0, 2.0, 3.0):
        k = {"front": bead_kinks(lambda s, v=v: np.asarray(s) / v, 0.0, 0.02)}
        tt = np.linspace(-0.02, 0.3, 40001)
        peaks.append(np.abs(_channels(tt, k, np.array([0.0, 0.002]), md, 2)[:, 0]).max())
    assert np.all(np.diff(peaks) > 0), peaks


# ----------------------------------------------------------------------------- twin runs
@pytest.fixture(scope="module")
def weld_pipe(tmp_path_factory):
    from twin.pipeline import build_pipeline

    d = tmp_path_factory.mktemp("weldpipe")
    spec = {"name": "weldpipe", "inner_diameter_m": 0.3,
            "launch": {"lat_deg": 41.7, "lon_deg": 123.2, "h_m": 10.0, "heading_deg": 90.0},
            "segments": [{"type": "straight", "length_m": 30.0}],
            "welds": {"spacing_m": 2.0, "bead_height_m": 0.002, "offset_m": 3.0}}
    (d / "spec.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    build_pipeline(d / "spec.yaml", d / "built")
    return d / "built"


def _sim(pipe_dir, on, seed=3, v=2.0, t_max=7.0, hf=0.0):
    from twin.run import open_pipeline, simulate

    pipe = open_pipeline(pipe_dir)
    return simulate(pipe, load_pig("default"), TwinConfig(max_time_s=t_max, weld_response=on, vibration=on,
                                                          imu_hf_rate_hz=hf),
                    DriveConfig(profile=((0.0, v),), static_s=1.0, launch_accel_mps2=2.0), seed)


def test_truth_with_the_model_integrates_back_and_labels_each_cup(weld_pipe):
    from test_twin_physics import integration_errors

    res, truth, _ev, _sl, diag = _sim(weld_pipe, 1)
    _r0, truth0, _e0, _s0, diag0 = _sim(weld_pipe, 0)
    pos_err, ang_err = integration_errors(truth)
    assert pos_err < 1e-3 and ang_err < 0.01, (pos_err, ang_err)
    P = np.c_[truth["pos_e_m"], truth["pos_n_m"], truth["pos_u_m"]]
    # the model added shocks: vertical acceleration spikes of m/s^2 that the 10 Hz truth does not have
    du = np.abs(truth["acc_u_mps2"] - truth0["acc_u_mps2"])
    assert du.max() > 3.0 and np.abs(truth0["acc_u_mps2"]).max() < 3.0
    # ... and small displacements (sub-mm) on the same pose: positions agree to the added motion
    assert np.abs(P - np.c_[truth0["pos_e_m"], truth0["pos_n_m"], truth0["pos_u_m"]]).max() < 2e-3
    wc = diag["weld_crossings"]
    front = wc["cup"] == "front"
    rear = wc["cup"] == "rear"
    assert front.sum() >= 4 and rear.sum() >= 3
    ids = np.intersect1d(wc["weld_id"][front], wc["weld_id"][rear])
    for i in ids:                                  # the rear cup reaches each bead L / v after the front one
        tf = wc["time_s"][front & (wc["weld_id"] == i)][0]
        tr = wc["time_s"][rear & (wc["weld_id"] == i)][0]
        v = wc["speed_mps"][front & (wc["weld_id"] == i)][0]
        assert tr - tf == pytest.approx(0.5 / v, rel=0.02)
    assert np.all(wc["peak_f_mps2"] > 1.0) and np.all(wc["peak_f_raw_mps2"] >= wc["peak_f_mps2"] * 0.9)
    # the model off still labels the crossings (same physics run: same times), with nothing added
    wc0 = diag0["weld_crossings"]
    np.testing.assert_array_equal(wc0["time_s"], wc["time_s"])
    assert np.all(wc0["peak_f_mps2"] == 0) and np.array_equal(wc0["peak_f_raw_mps2"], wc["peak_f_raw_mps2"])


def test_high_band_table_is_the_model_above_the_truths_band(weld_pipe):
    """truth_hf (2 kHz) + what the truth got = the model's response up to 800 Hz minus its part below the
    truth cutoff, crossing by crossing (summed where the windows overlap); the truth and its pose are the
    same with and without the table; the vibration's high band has its power above the truth's band."""
    from twin import weldshock as ws

    _r, a, *_rest, da = _sim(weld_pipe, 1, t_max=5.0)
    _r, b, *_rest, db = _sim(weld_pipe, 1, t_max=5.0, hf=2000.0)
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k
    assert da["truth_hf"] is None
    hf = db["truth_hf"]
    F = np.c_[[hf[f"f_hf_{x}_mps2"] for x in "xyz"]].T
    assert np.array_equal(hf["time_s"], np.arange(len(F)) / 2000.0) and hf["time_s"][-1] == b["time_s"][-1]
    # welds alone: rebuild the target crossing by crossing on the 2 kHz grid
    _r, w, *_rest, dw = _run_welds_only(weld_pipe)
    Fw = np.c_[[dw["truth_hf"][f"f_hf_{x}_mps2"] for x in "xyz"]].T
    target = np.zeros_like(Fw)
    got = Fw.copy()
    for tt, a_raw, a_add in dw["weld_fine"]:
        full = ws._lp(a_raw, 4000.0, 800.0) - ws._lp(ws._lp(a_raw, 4000.0, 80.0), 4000.0, 10.0)
        j0 = int(round(tt[0] * 2000.0))
        n = min(len(full[::2]), len(Fw) - j0)
        target[j0:j0 + n] += full[::2][:n]
        got[j0:j0 + n] += a_add[::2][:n]
    assert len(dw["weld_fine"]) >= 3
    # the table is stored in float32 (twin.truth.hf_table): equal to its resolution
    assert np.abs(got - target).max() < 1e-6 * np.abs(target).max()
    assert np.abs(Fw).max() > 1.0                    # the beads' onsets: m/s^2 above 80 Hz at 2 m/s
    # vibration on top: the table's power sits above the truth's 80 Hz band
    fz = F[:, 2] - Fw[:, 2]
    f, p = signal_welch(fz, 2000.0)
    assert p[f < 50].sum() < 0.02 * p[f > 80].sum()


def _run_welds_only(pipe_dir, seed=3, v=2.0, t_max=5.0):
    from twin.run import open_pipeline, simulate

    return simulate(open_pipeline(pipe_dir), load_pig("default"),
                    TwinConfig(max_time_s=t_max, weld_response=1, vibration=0, imu_hf_rate_hz=2000.0),
                    DriveConfig(profile=((0.0, v),), static_s=1.0, launch_accel_mps2=2.0), seed)


def signal_welch(x, fs):
    from scipy.signal import welch
    return welch(x, fs=fs, nperseg=1024)


def test_model_off_is_the_old_code_path_bit_for_bit(weld_pipe, monkeypatch):
    import twin.truth as tt

    _r, a, *_ = _sim(weld_pipe, 0, t_max=4.0)
    monkeypatch.setattr(tt, "_added_motion",
                        lambda t, *args, **kw: (np.zeros((len(t), 3)), np.zeros((len(t), 3)), None, [], None))
    _r, b, *_ = _sim(weld_pipe, 0, t_max=4.0)
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k


def test_released_scenarios_keep_the_model_off():
    from scenarios.spec import resolve_scenario

    lib = Path(__file__).resolve().parents[1] / "scenarios" / "library"
    for f in sorted(lib.glob("*.yaml")):
        d = yaml.safe_load(f.read_text())
        sc = resolve_scenario(d["id"])
        on = (d.get("twin") or {}).get("weld_response", 0) or (d.get("twin") or {}).get("vibration", 0)
        assert bool(sc.twin.weld_response or sc.twin.vibration) == bool(on), f.name
    for old in ("yang2012-track-v1", "bends-v1-1mps-v1", "hilly-10km-markers-v2"):
        sc = resolve_scenario(old)
        assert sc.twin.weld_response == 0 and sc.twin.vibration == 0
    for new in ("yang2012-track-v2", "bends-v1-1mps-v2", "hilly-10km-markers-v3"):
        sc = resolve_scenario(new)
        assert sc.twin.weld_response == 1 and sc.twin.vibration == 1


def test_same_seed_bit_identical_logs_other_seed_differs(weld_pipe, tmp_path):
    from sensors.logs import simulate_logs

    outs = []
    for seed in (5, 5, 6):
        _r, truth, _e, slips, _d = _sim(weld_pipe, 1, seed=seed, t_max=4.0)
        tabs, _m = simulate_logs(truth, {"static_s": 1.0}, seed)
        outs.append((truth, tabs["imu"]))
    for k in outs[0][1]:
        assert np.array_equal(outs[0][1][k], outs[1][1][k]), k
    for k in outs[0][0]:
        assert np.array_equal(np.asarray(outs[0][0][k]), np.asarray(outs[1][0][k])), k
    assert not np.array_equal(outs[0][1]["accel_z_mps2"], outs[2][1]["accel_z_mps2"])


def test_vibration_grows_with_speed_as_the_wall_profile_predicts():
    """The profile is fixed in arclength: its temporal spectrum S(f / v) / v; with a kappa^-2 profile the
    base-velocity variance grows ~ v (below the contact-patch cutoff), and so does the body's response."""
    from navcore.seeds import stream
    from twin.weldshock import vibration_response

    pig = PigConfig()
    cfg = TwinConfig()
    rms = []
    for v in (0.5, 1.0, 2.0):
        t = np.arange(0, 40.0, cfg.physics_dt_s)
        x = vibration_response(t, 1.0 + v * t, pig, 0.2986, cfg, stream(1, "twin.vibration"), np.zeros(3))
        a = np.gradient(np.gradient(x[:, 0], t), t)[500:-500]
        rms.append(np.sqrt(np.mean(a * a)))
    assert rms[0] < rms[1] < rms[2], rms
    assert 1.2 < rms[1] / rms[0] < 4.0 and 1.2 < rms[2] / rms[1] < 4.0, rms


def test_doglegs_are_built_into_the_centreline_and_labelled(tmp_path):
    from twin.pipeline import Centreline, load_spec

    base = {"name": "dl", "inner_diameter_m": 0.3, "launch": {"lat_deg": 41.7, "lon_deg": 123.2, "h_m": 0.0, "heading_deg": 0.0},
            "segments": [{"type": "straight", "length_m": 40.0},
                         {"type": "bend", "angle_deg": 90, "radius_D": 3, "direction": "left"},
                         {"type": "straight", "length_m": 20.0}],
            "welds": {"spacing_m": 6.0, "bead_height_m": 0.002, "offset_m": 4.5}}
    (tmp_path / "a.yaml").write_text(yaml.safe_dump(base, sort_keys=False))
    dog = {**base, "welds": {**base["welds"], "dogleg_sigma_deg": 0.5, "dogleg_seed": 4}}
    (tmp_path / "b.yaml").write_text(yaml.safe_dump(dog, sort_keys=False))
    a, b = Centreline(load_spec(tmp_path / "a.yaml")), Centreline(load_spec(tmp_path / "b.yaml"))
    assert set(a.welds) == {"weld_id", "s_m", "bead_height_m"}                 # absent option: table as before
    assert len(a.spec.segments) == 3 and a.length_m == pytest.approx(b.length_m, abs=1e-12)
    np.testing.assert_array_equal(a.welds["s_m"], b.welds["s_m"])
    for k in ("bend_id", "s_start_m", "s_end_m", "angle_rad", "radius_m", "direction"):   # doglegs are not bends
        np.testing.assert_array_equal(np.asarray(a.bends[k]), np.asarray(b.bends[k]))
    w = b.welds
    on_straight = w["dogleg_rad"] > 0
    assert on_straight.sum() >= 8 and not on_straight.all()                    # one weld sits in the bend
    for s, ang in zip(w["s_m"][on_straight], w["dogleg_rad"][on_straight]):
        t1, t2 = b.tangent(np.array([s - 0.011])), b.tangent(np.array([s + 0.011]))
        assert math.acos(min(1.0, float(np.sum(t1 * t2)))) == pytest.approx(ang, rel=1e-9)
    # sigma per component 0.5 deg -> Rayleigh mean 0.5 sqrt(pi / 2) deg; same seed -> same doglegs
    assert 0.2 < np.degrees(w["dogleg_rad"][on_straight]).mean() < 1.2
    np.testing.assert_array_equal(Centreline(load_spec(tmp_path / "b.yaml")).welds["dogleg_rad"], w["dogleg_rad"])
    # the line departs from the aligned one by the accumulated kinks
    assert np.linalg.norm(a.position(np.array([39.0])) - b.position(np.array([39.0]))) > 0.01
