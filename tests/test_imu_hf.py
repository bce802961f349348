"""Issue 15: the IMU samples the twin's motion above the truth's band (truth_hf) through its own front end."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from sensors.imu_errors import synthesize_imu
from sensors.logs import imu_model_from_cfg
from sensors.trajectory import static_truth

RATE = 200.0
HF = 2000.0
R = int(HF / RATE)


def _truth(duration=4.0):
    return static_truth(duration_s=duration, rate_hz=RATE)


def _hf(truth, f_z=None, w_y=None):
    n = (len(truth["time_s"]) - 1) * R + 1
    th = np.arange(n) / HF
    out = {"time_s": th}
    for a in "xyz":
        out[f"omega_hf_{a}_radps"] = np.zeros(n)
        out[f"f_hf_{a}_mps2"] = np.zeros(n)
    if f_z is not None:
        out["f_hf_z_mps2"] = f_z(th)
    if w_y is not None:
        out["omega_hf_y_radps"] = w_y(th)
    return out


def _acc(tab, axis="z"):
    return np.asarray(tab[f"accel_{axis}_mps2"])


def _tone_amplitude(t, y, f):
    X = np.c_[np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)]
    c, *_ = np.linalg.lstsq(X, y, rcond=None)
    return float(np.hypot(c[0], c[1])), float(np.sqrt(np.mean((y - X @ c) ** 2)))


@pytest.mark.parametrize("preset", ["yang2012-mems", "icm20602-like", "stim300-like"])
def test_an_all_zero_high_band_leaves_the_logs_bit_identical(preset):
    tr = _truth(2.0)
    m = imu_model_from_cfg(preset, RATE)
    a = synthesize_imu(tr, m, 7)
    b = synthesize_imu(tr, m, 7, hf=_hf(tr))
    for k in a:
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize("preset", ["icm20602-like", "yang2012-mems"])
def test_a_tone_above_nyquist_folds_back_through_the_sensors_filter(preset):
    """150 Hz specific force (above the 100 Hz Nyquist of a 200 Hz log) on a filtered, point-sampled
    sensor: logged as a 50 Hz tone of amplitude A |H(150 Hz)|, H its 2nd-order Butterworth at the
    datasheet bandwidth (the difference of two logs with the same seed: noise and bias cancel)."""
    tr = _truth()
    m = imu_model_from_cfg(preset, RATE)
    A, f0 = 3.0, 150.0
    a = synthesize_imu(tr, m, 7)
    b = synthesize_imu(tr, m, 7, hf=_hf(tr, f_z=lambda t: A * np.sin(2 * np.pi * f0 * t)))
    t = np.asarray(a["time_s"])
    keep = t > 0.5
    d = (_acc(b) - _acc(a))[keep]
    amp, resid = _tone_amplitude(t[keep], d, RATE - f0)
    sos = signal.butter(2, m.accel.bandwidth_hz, fs=HF, output="sos")
    _w, h = signal.sosfreqz(sos, worN=[f0], fs=HF)
    scale = np.asarray(synthesize_imu(tr, m, 7, return_info=True)[1]["accel"]["M"])[2, 2]
    assert amp == pytest.approx(A * abs(h[0]) * scale, rel=0.01)
    lsb = m.accel.si()["lsb"] or 0.0
    assert resid < 0.01 * A + lsb
    # the old path (no truth_hf) logs none of it: it never existed at the log rate
    assert _tone_amplitude(t[keep], _acc(a)[keep] - _acc(a)[keep].mean(), RATE - f0)[0] < 0.01


def test_an_integrating_sensor_logs_the_interval_mean_with_its_sinc_alias():
    tr = _truth()
    m = imu_model_from_cfg("stim300-like", RATE)
    A, f0 = 3.0, 230.0
    a = synthesize_imu(tr, m, 7)
    b = synthesize_imu(tr, m, 7, hf=_hf(tr, w_y=lambda t: A * np.sin(2 * np.pi * f0 * t)))
    t = np.asarray(a["time_s"])
    keep = t > 0.5
    d = (np.asarray(b["gyro_y_radps"]) - np.asarray(a["gyro_y_radps"]))[keep]
    # the mean of R samples of a sinusoid: |sin(R w / 2) / (R sin(w / 2))|, w = 2 pi f0 / HF; logged at 30 Hz
    w = 2 * np.pi * f0 / HF
    gain = abs(np.sin(R * w / 2) / (R * np.sin(w / 2)))
    amp, resid = _tone_amplitude(t[keep], d, f0 - RATE)
    assert gain > 0.1
    assert amp == pytest.approx(A * gain, rel=0.01)
    assert resid < 1e-3 * A


def test_a_shock_that_saturates_inside_one_sample_is_logged_clipped():
    """A 1 ms pulse of 15 g on a 10 g accelerometer at rest (1 g up): the interval mean of the instantaneous
    signal is 2.4 g, well inside the range, but the sensor clips the two high-rate samples at 10 g first."""
    tr = _truth(1.0)
    m = imu_model_from_cfg("stim300-like", RATE)
    rng = m.accel.si()["range"]
    g = 9.80665
    k = 100                                        # log row whose interval takes the pulse
    j = (k - 1) * R + 1 + 4

    def pulse(t):
        y = np.zeros_like(t)
        y[j:j + 2] = 15 * g
        return y
    a = synthesize_imu(tr, m, 7)
    b, info = synthesize_imu(tr, m, 7, hf=_hf(tr, f_z=pulse), return_info=True)
    scale = np.asarray(info["accel"]["M"])[2, 2]
    f_up = _acc(a)[k]
    d = _acc(b)[k] - f_up
    want = 2 * (rng - f_up) / R            # what the clipped samples add to the mean
    assert d == pytest.approx(want * scale, rel=2e-3)
    assert d < 0.8 * 2 * 15 * g / R
    assert info["high_band"]["accel_rows_saturated_within"] == 1
    assert np.array_equal(np.delete(_acc(b), k), np.delete(_acc(a), k))


def test_a_table_off_the_truth_grid_is_refused():
    from navcore.errors import InputError

    tr = _truth(1.0)
    hf = _hf(tr)
    hf["time_s"] = hf["time_s"] + 0.3 / HF
    with pytest.raises(InputError, match="truth_hf.time_s"):
        synthesize_imu(tr, imu_model_from_cfg("stim300-like", RATE), 7, hf=hf)


def test_the_stored_table_gives_the_same_logs_as_the_table_in_memory(tmp_path):
    """truth_hf.parquet stores the values as float32 and twin.truth.hf_table rounds them so in memory: logs made
    by `pigtwin run` (table in memory) and by `pigtwin simulate` + sensors (table from the file) are identical."""
    from navcore import schema
    from sensors.imu_hf import read_truth_hf
    from twin.truth import hf_table
    from twin.weldshock import HighBand

    truth = _truth(2.0)
    raw = _hf(truth, f_z=lambda t: 3.0 * np.sin(2 * np.pi * 310.0 * t) + 0.1 * np.sin(2 * np.pi * 97.0 * t))
    band = HighBand(HF, np.c_[[raw[f"omega_hf_{a}_radps"] for a in "xyz"]].T,
                    np.c_[[raw[f"f_hf_{a}_mps2"] for a in "xyz"]].T)
    mem = hf_table(band)
    assert not np.array_equal(mem["f_hf_z_mps2"], raw["f_hf_z_mps2"])      # rounded...
    assert np.abs(mem["f_hf_z_mps2"] - raw["f_hf_z_mps2"]).max() < 3.1 * 2.0 ** -23 * 2   # ...to float32
    schema.write_table(tmp_path / "truth_hf.parquet", "truth_hf", mem, metadata={"rate_hz": HF})
    disk = read_truth_hf(tmp_path / "truth.parquet")
    assert all(disk[k].dtype == np.float64 and np.array_equal(disk[k], mem[k]) for k in mem)
    model = imu_model_from_cfg("icm20602-like", RATE)
    a = synthesize_imu(truth, model, 5, hf=mem)
    b = synthesize_imu(truth, model, 5, hf=disk)
    assert all(np.array_equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("bandwidth", [40.0, None])
def test_the_fused_kernel_is_the_numpy_reference(bandwidth):
    """sensors._kernels.hf_sample (g-sensitivity, clip, sosfilt, point sample / interval mean, M, in one pass)
    against the same steps written with numpy / scipy on the grouped (n, R, 3) layout, over two chunks (state
    carried)."""
    from sensors.imu_hf import HighBandView, _Group

    rng = np.random.default_rng(3)
    truth = _truth(1.0)
    hf = _hf(truth)
    n_hf = len(hf["time_s"])
    for a in "xyz":
        hf[f"f_hf_{a}_mps2"] = rng.normal(0.0, 6.0, n_hf)
        hf[f"omega_hf_{a}_radps"] = rng.normal(0.0, 3.0, n_hf)
    view = HighBandView(hf, truth["time_s"])
    n = len(truth["time_s"])
    y = rng.normal(0.0, 4.0, (n, 3))
    M = np.eye(3) + rng.normal(0.0, 1e-2, (3, 3))
    G = rng.normal(0.0, 0.05, (3, 3))
    g = _Group({"range": 12.0, "bandwidth": bandwidth}, M, G, HF)
    got = np.vstack([g.post(y[a:b], view.omega, view.rows(a, b), view.f) for a, b in ((0, 77), (77, n))])
    e = view.grouped(view.omega, 0, n) + view.grouped(view.f, 0, n) @ G.T
    s = y[:, None, :] + e
    e = np.where(np.abs(s) > 12.0, np.clip(s, -12.0, 12.0) - y[:, None, :], e)
    if bandwidth is None:
        ref = e.mean(axis=1)
    else:
        sos = signal.butter(2, bandwidth, fs=HF, output="sos")
        ref = signal.sosfilt(sos, e.reshape(n * R, 3), axis=0).reshape(n, R, 3)[:, -1, :]
    assert np.allclose(got, ref @ M.T, rtol=1e-11, atol=1e-11)
    assert g.saturated_rows == int((np.abs(s) > 12.0).any(axis=(1, 2)).sum()) > 0
