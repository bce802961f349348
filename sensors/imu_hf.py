"""The IMU's view of the motion above the truth's band (issue 15: aliasing, saturation inside a sample).

The truth at the sensor rate carries the pig's motion only up to 0.4 x that rate (its pose must
integrate exactly); with ``twin.imu_hf_rate_hz`` the twin also writes ``truth_hf.parquet``: the weld-
crossing and cup-wall vibration motion between that band and 0.4 x the high rate, as body-frame rate
omega_hf and specific force f_hf at the IMU point on the grid t_j = j / rate_hf (navcore 'truth_hf').
A real sensor sees that part through its own front end, and this module does the same, per axis group,
for the R = rate_hf / rate samples e_j of each log interval (t_{k-1}, t_k] (row 0: sample 0 alone):

* range: the sensing chain saturates on the instantaneous signal, not on the interval mean. With
  s_j = y_k + e_j (y_k the interval-mean true rate the rest of the IMU model works on),
  e'_j = clip(s_j, -range, range) - y_k: a shock that clips within a sample is logged clipped even when
  its mean would not be;
* sampling:
  - a sensor with ``bandwidth_hz`` (an analog or digital low-pass ahead of point sampling: ADXRS150's
    capacitor, an MPU's DLPF) gets e' through that 2nd-order Butterworth run on the high-rate grid (state
    carried) and takes its value at t_k: whatever passes the filter above rate / 2 folds back into the
    log (aliasing);
  - an integrating sensor (``bandwidth_hz`` None: delta-angle / delta-velocity outputs of a 2 kHz core)
    logs the interval mean of e', the integral's sinc response (it also aliases, through the sidelobes);
* a gyro's g-sensitivity enters with its input (e_j = omega_hf_j + G f_hf_j, sampled with it: one pass,
  and the sensing element is where the acceleration acts), then scale factor and misalignment (M);
  bias, noise and quantization stay where sensors.imu_errors puts them (the result is added after its
  anti-alias filter, before range and quantization: ``post``).

The low-band part keeps sensors.imu_errors' treatment (its filter on interval means at the log rate), so
with no truth_hf table, or an all-zero one, the logs are what they were.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import signal

from navcore.errors import InputError

__all__ = ["HighBandView", "HighBandSampler", "read_truth_hf"]


def read_truth_hf(truth_path) -> dict | None:
    """The 'truth_hf' table next to a truth.parquet (None when the run has none)."""
    from pathlib import Path

    from navcore import schema

    p = Path(truth_path).with_name("truth_hf.parquet")
    return schema.read_table(p, "truth_hf") if p.exists() else None


class HighBandView:
    """Rows of a truth_hf table grouped by log interval: ``rows(i0, i1)`` -> (omega, f), each (n, R, 3)."""

    def __init__(self, hf: dict, t):
        th = np.asarray(hf["time_s"], float)
        if len(th) < 2:
            raise InputError("needs at least 2 rows", field="truth_hf.time_s")
        rate = float(np.round(1.0 / float(np.median(np.diff(th))), 6))
        t = np.asarray(t, float)
        u = (t - th[0]) * rate
        idx = np.rint(u).astype(np.int64)
        r = np.diff(idx)
        if np.any(np.abs(u - idx) > 1e-4) or len(r) == 0 or np.any(r != r[0]) or r[0] < 1:
            raise InputError(f"the truth's samples are not every R-th sample of the {rate:.6g} Hz grid "
                             "(R an integer)", field="truth_hf.time_s")
        if idx[0] < 0 or idx[-1] >= len(th):
            raise InputError(f"covers {th[0]:.6g}..{th[-1]:.6g} s, the truth {t[0]:.6g}..{t[-1]:.6g} s",
                             field="truth_hf.time_s")
        self.rate_hz = rate
        self.R = int(r[0])
        self.j0 = int(idx[0])
        # column triples, not stacked: a 10 km run's table is 10^7 rows (a copy would cost more than the sampling)
        self.omega = tuple(np.ascontiguousarray(hf[f"omega_hf_{a}_radps"], dtype=np.float64) for a in "xyz")
        self.f = tuple(np.ascontiguousarray(hf[f"f_hf_{a}_mps2"], dtype=np.float64) for a in "xyz")

    def rows(self, i0, i1):
        """The high band of log rows i0..i1-1: a reference into the table (nothing copied)."""
        return _Rows(self.omega, self.f, self.j0, self.R, int(i0), int(i1))

    def grouped(self, x, i0, i1):
        """(i1 - i0, R, 3) grid samples of column group ``x`` (self.omega or self.f) per log row (row 0:
        sample j0, R times): the layout _Group samples, for tests and analysis."""
        x = np.stack(x, -1)
        R = self.R
        out = np.empty((i1 - i0, R, 3))
        k0 = i0
        if i0 == 0:
            out[0] = x[self.j0]
            k0 = 1
        if i1 > k0:
            a = self.j0 + (k0 - 1) * R + 1
            out[k0 - i0:] = x[a:a + (i1 - k0) * R].reshape(i1 - k0, R, 3)
        return out


class _Rows(NamedTuple):
    omega: tuple          # (x, y, z) columns of the whole table, (N,) each
    f: tuple
    j0: int               # grid index of the log's row 0
    R: int                # grid samples per log interval
    i0: int               # log rows i0 .. i1 - 1
    i1: int


class _Group:
    def __init__(self, si: dict, M, G, rate_hz: float):
        self.range = float(si["range"])
        self.M = np.asarray(M, float)
        self.G = np.asarray(G, float)
        bw = si["bandwidth"]
        self.sos = np.zeros((0, 6))
        if bw is not None:
            self.sos = signal.butter(2, min(float(bw), 0.45 * rate_hz), fs=rate_hz, output="sos")
        self.integrating = bw is None
        S = self.sos.shape[0]
        self.zi = np.zeros((S, 2, 3))
        self.saturated_rows = 0
        self.rows = 0

    def post(self, y, x, rows, f=None):
        """(n, 3): the high band as logged on top of the interval-mean true rate ``y``: ``x`` (+ G f for a
        gyro's g-sensitivity, ``f`` the specific-force columns) clipped at the range on the instantaneous
        sum, sampled, then scale factor / misalignment."""
        from ._kernels import hf_sample

        out = np.empty((rows.i1 - rows.i0, 3))
        y = np.ascontiguousarray(y, dtype=np.float64)
        G = self.G if f is not None else np.zeros((3, 3))
        f = x if f is None else f
        n_sat = hf_sample(x[0], x[1], x[2], f[0], f[1], f[2], G, self.M, rows.j0, rows.i0, rows.i1, rows.R, y,
                          self.range, self.sos, self.zi, out)
        self.saturated_rows += int(n_sat)
        self.rows += len(y)
        return out


class HighBandSampler:
    """Per-run state (filter states, saturation counts) of one IMU's sampling of the high band."""

    def __init__(self, gen, rate_hz: float):
        self.rate_hz = float(rate_hz)
        g, a = gen.gyro, gen.accel
        self.gyro = _Group(g.si, g.M, g.G, rate_hz)
        self.accel = _Group(a.si, a.M, a.G, rate_hz)
        self.g_sensitive = bool(np.any(self.gyro.G != 0))

    def post(self, w, f, rows):
        """(gyro post, accel post), (n, 3) each, for interval-mean rates w, f and the high band's ``rows``
        (HighBandView.rows)."""
        pg = self.gyro.post(w, rows.omega, rows, rows.f if self.g_sensitive else None)
        pa = self.accel.post(f, rows.f, rows)
        return pg, pa

    def summary(self) -> dict:
        return {"rate_hz": self.rate_hz, "rows": self.gyro.rows,
                "gyro_rows_saturated_within": self.gyro.saturated_rows,
                "accel_rows_saturated_within": self.accel.saturated_rows,
                "gyro_sampling": "integrated" if self.gyro.integrating else "filtered, point-sampled",
                "accel_sampling": "integrated" if self.accel.integrating else "filtered, point-sampled"}
