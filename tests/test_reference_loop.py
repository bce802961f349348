"""The compiled closed loop against the same code run by the Python interpreter (NUMBA_DISABLE_JIT=1:
every stage, the generated dispatch and the loop template as plain Python/numpy), on a short log,
for UKF and EKF, filter and smoother."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
N_IMU = 200        # 1 s at 200 Hz from the initial state: 50 filter epochs, with motion


def _run(out_path: Path) -> None:
    """Estimate the short log (UKF and EKF, filter and smoother) and save the tables."""
    sys.path.insert(0, str(HERE))
    from test_filters_common import matched_config, synth_logs
    from estimator.runner import estimate

    logs, init, truth, _ = synth_logs(31)
    k0 = int(np.argmin(np.abs(logs.imu["time_s"] - init.state.time_s)))
    # start in motion: the initial state as the truth at sample k0 + 600 (3 s later)
    imu = {k: v[:k0 + 600 + N_IMU] for k, v in logs.imu.items()}
    t_end = imu["time_s"][-1]
    logs.imu = imu
    logs.odometer = {k: v[logs.odometer["time_s"] <= t_end] for k, v in logs.odometer.items()}
    logs.pendulum = {k: v[logs.pendulum["time_s"] <= t_end] for k, v in logs.pendulum.items()}
    res = {}
    for filt in ("ukf", "ekf"):
        sol = estimate(logs, init, matched_config(filter=filt, smooth=True), unaided=False)
        for which, tab in (("filter", sol.filter_table), ("smoother", sol.table)):
            for c in ("lat_rad", "lon_rad", "height_m", "vel_e_mps", "sigma_e_m", "heading_rad"):
                res[f"{filt}_{which}_{c}"] = tab[c]
    np.savez(out_path, **res)


def test_compiled_loop_equals_the_interpreted_reference(tmp_path):
    compiled = tmp_path / "compiled.npz"
    plain = tmp_path / "plain.npz"
    _run(compiled)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    code = f"import sys; sys.path.insert(0, {str(HERE)!r}); import test_reference_loop as t; t._run(__import__('pathlib').Path({str(plain)!r}))"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=400,
                       cwd=HERE.parent)
    assert r.returncode == 0, r.stderr[-3000:]
    a, b = np.load(compiled), np.load(plain)
    assert set(a.files) == set(b.files) and len(a.files) == 24
    from navcore import geodesy as geo
    worst = {}
    for k in a.files:
        x, y = a[k], b[k]
        assert x.shape == y.shape and len(x) > 60
        if k.endswith("lat_rad") or k.endswith("lon_rad"):
            d = np.max(np.abs(x - y)) * geo.A          # metres
            assert d < 1e-6, (k, d)
        rel = np.max(np.abs(x - y) / np.maximum(np.abs(y), 1e-12))
        worst[k] = rel
        assert rel < 1e-9, (k, rel)
    print("max relative difference compiled vs interpreted:", max(worst.values()))


def test_loop_in_pieces_equals_one_piece():
    """With a progress callback the filter runs in about 100 pieces (run_loop resumes from its state
    record): the answer is bit-identical to one piece, for UKF and EKF with the smoother, and the
    reported fractions rise to 1."""
    sys.path.insert(0, str(HERE))
    from test_filters_common import matched_config, synth_logs
    from estimator.runner import estimate

    logs, init, truth, _ = synth_logs(31)
    for filt in ("ukf", "ekf"):
        cfg = matched_config(filter=filt, smooth=True)
        one = estimate(logs, init, cfg, unaided=False)
        seen = []
        many = estimate(logs, init, cfg, unaided=False, progress=seen.append)
        assert len(seen) >= 50 and seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:]))
        for c in ("lat_rad", "lon_rad", "height_m", "vel_e_mps", "sigma_e_m", "heading_rad"):
            assert np.array_equal(one.table[c], many.table[c]), (filt, c)
            assert np.array_equal(one.filter_table[c], many.filter_table[c]), (filt, c)
