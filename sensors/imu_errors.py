"""IMU error synthesis: turn the ideal IMU into what a real sensor of a given model would log.

Per axis group (gyro or accelerometer), with omega the true mean rate over each interval and f the
true specific force (for the gyro g-sensitivity):

    y = M omega + k_nl omega |omega| / range + G f + b0 + b_in(t) + b_rw(t) + w
    M  = I + diag(scale factor) + off-diagonal misalignment    (drawn once per run)
    b0 ~ N(0, turn-on bias^2)                                  (drawn once per run)
    b_in: sum of first-order Gauss-Markov processes (flicker approximation of bias instability B,
          see sensors.models), b_rw: random walk with K, w: white with N / sqrt(dt)
    then band-limited (2nd-order Butterworth anti-alias filter at ``bandwidth_hz``, state carried),
    saturated at +-range and quantized (rate samples rounded to ``lsb``).

Increments are y * dt, so the rate and increment views agree exactly (docs/conventions.md).

Randomness: every component draws from its own named stream under the run seed
(``<prefix>.gyro.turn_on``, ``.white``, ``.bias``, ``.rw``, same for ``accel``), so changing one
sensor (or one component) never changes another's noise. Gauss-Markov terms and the random
walk are generated for the whole run on uniform grids (Gauss-Markov terms with correlation time
>= 5 slow steps and the random walk on a grid 20x coarser than the sample rate, faster ones with
a step of about T/10) and linearly interpolated; white noise is drawn chunk by chunk and the
anti-alias filter state is carried, so the result does not depend on the chunk size and memory
stays bounded. The per-sample work runs in a numba kernel (sensors._kernels.apply_errors);
``backend="numpy"`` is the vectorised reference.
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from navcore.seeds import stream

from .models import BIAS_FLOOR, ImuErrorModel

SLOW_DECIMATION = 20
CHUNK = 65536
_NO_POST = np.zeros((0, 3))


# ----------------------------------------------------------------------------- Allan models
def gm_avar(tau, sigma2, corr_time):
    """Allan variance of a first-order Gauss-Markov process (variance sigma2, correlation time T)."""
    tau = np.asarray(tau, dtype=float)
    a = tau / corr_time
    small = a < 1e-3
    big = np.where(small, 1.0, a)
    v = sigma2 / big**2 * (4 * np.exp(-big) - np.exp(-2 * big) - 3 + 2 * big)
    return np.where(small, sigma2 * (2.0 * a / 3.0 - a * a / 2.0), v)


def bias_gm_set(b_instability: float, corr_time: float, decades: float, per_decade: int):
    """(correlation times, variances) of the Gauss-Markov sum whose Allan floor is 0.664 B."""
    if b_instability <= 0:
        return np.zeros(0), np.zeros(0)
    if decades <= 0:
        ts = np.array([float(corr_time)])
    else:
        k = int(round(decades * per_decade))
        ts = corr_time * 10.0 ** (-np.arange(k + 1) / per_decade)
    target = (BIAS_FLOOR * b_instability) ** 2
    if len(ts) == 1:
        # single GM: the peak of its Allan deviation is the floor 0.664 B (peak at tau = 1.89 T)
        taus = np.logspace(-2, 2, 2001) * ts[0]
        peak = gm_avar(taus, 1.0, ts[0]).max()
        return ts, np.array([target / peak])
    taus = np.logspace(np.log10(2.0 * ts.min()), np.log10(ts.max()), 200)
    unit = sum(gm_avar(taus, 1.0, t) for t in ts)
    s2 = target / np.mean(unit)
    return ts, np.full(len(ts), s2)


def model_avar(tau, si: dict, decades: float = 3.0, per_decade: int = 1):
    """Analytic Allan variance of one axis with SI parameters ``si`` (from GyroErrors/AccelErrors.si())."""
    tau = np.asarray(tau, dtype=float)
    ts, s2 = bias_gm_set(si["bias_instability"], si["bias_corr_time"], decades, per_decade)
    v = si["white"] ** 2 / tau + si["rw"] ** 2 * tau / 3.0
    for t, s in zip(ts, s2):
        v = v + gm_avar(tau, s, t)
    return v


# ----------------------------------------------------------------------------- synthesis
class AxisGroupErrors:
    """Stateful error generator for the three axes of one sensor type (gyro or accel)."""

    def __init__(self, si: dict, kind: str, seed: int, prefix: str, t0: float, t_end: float, rate_hz: float,
                 decades: float, per_decade: int, backend: str = "numba"):
        self.si = si
        self.kind = kind
        self.backend = backend
        self.dt = 1.0 / rate_hz
        name = f"{prefix}.{kind}"
        r_on = stream(seed, f"{name}.turn_on")
        self.b0 = r_on.normal(0.0, 1.0, 3) * si["bias_turn_on"]
        self.sf = r_on.normal(0.0, 1.0, 3) * si["scale_factor"]
        mis = r_on.normal(0.0, 1.0, (3, 3)) * si["misalignment"]
        np.fill_diagonal(mis, 0.0)
        self.M = np.eye(3) + np.diag(self.sf) + mis
        self.nl = np.sign(r_on.normal(0.0, 1.0, 3)) * si["nonlinearity"]
        self.G = r_on.normal(0.0, 1.0, (3, 3)) * si["g_sensitivity"]
        self.white_rng = stream(seed, f"{name}.white")
        self.white_sigma = si["white"] / np.sqrt(self.dt)
        ts, s2 = bias_gm_set(si["bias_instability"], si["bias_corr_time"], decades, per_decade)
        span = t_end - t0
        # slow grid: Gauss-Markov terms with T >= 5 slow steps, and the random walk
        self.ds = SLOW_DECIMATION * self.dt
        self.t0 = t0
        ns = int(np.ceil(span / self.ds)) + 2
        slow = np.zeros((ns, 3))
        r_bias = stream(seed, f"{name}.bias")
        fast = [(t_c, s) for t_c, s in zip(ts, s2) if t_c < 5 * self.ds]
        for t_c, s in zip(ts, s2):
            if t_c >= 5 * self.ds:
                slow += _gm(r_bias, ns, self.ds, t_c, s)
        if si["rw"] > 0:
            r_rw = stream(seed, f"{name}.rw")
            steps = r_rw.standard_normal((ns, 3)) * (si["rw"] * np.sqrt(self.ds))
            steps[0] = 0.0
            slow += np.cumsum(steps, axis=0)
        self.slow = slow
        # fast grid: the remaining Gauss-Markov terms, step ~T/10 (at least one sample)
        if fast:
            r_dec = max(1, int(min(t for t, _ in fast) / (10 * self.dt)))
            self.df = r_dec * self.dt
            nf = int(np.ceil(span / self.df)) + 2
            r_fast = stream(seed, f"{name}.bias_fast")
            self.fast = sum(_gm(r_fast, nf, self.df, t_c, s) for t_c, s in fast)
        else:
            self.df = self.ds
            self.fast = np.zeros((2, 3))
        bw = si["bandwidth"]
        self.sos = np.zeros((0, 6))
        if bw is not None and bw < 0.5 * rate_hz:
            self.sos = signal.butter(2, bw, fs=rate_hz, output="sos")
        self.zi = None

    def realisation(self) -> dict:
        """The per-run draws (for meta.json): turn-on bias, scale factors, M, nonlinearity sign, G."""
        return {"bias_turn_on": self.b0.tolist(), "scale_factor": self.sf.tolist(), "M": self.M.tolist(),
                "nonlinearity": self.nl.tolist(), "G": self.G.tolist()}

    def _grid(self, grid, d, t):
        u = (t - self.t0) / d
        i = np.clip(u.astype(np.int64), 0, len(grid) - 2)
        w = (u - i)[:, None]
        return grid[i] + w * (grid[i + 1] - grid[i])

    def _prefilter(self, t, rate, force, white):
        si = self.si
        y = rate @ self.M.T + self.nl * rate * np.abs(rate) / si["range"] + force @ self.G.T + self.b0
        y = y + self._grid(self.slow, self.ds, t) + self._grid(self.fast, self.df, t) + white
        return y

    def apply(self, t, rate, f_true=None, post=None):
        """Measured rates (n, 3) for true mean rates ``rate`` (n, 3) at times ``t``; ``post`` (n, 3): the
        high band as this sensor samples it (sensors.imu_hf), added after the anti-alias filter."""
        si = self.si
        t = np.ascontiguousarray(t, dtype=np.float64)
        rate = np.ascontiguousarray(rate, dtype=np.float64)
        force = rate if f_true is None or si["g_sensitivity"] == 0 else np.ascontiguousarray(f_true, np.float64)
        G = self.G if force is not rate else np.zeros((3, 3))
        white = self.white_rng.standard_normal((len(t), 3))
        white *= self.white_sigma
        if self.zi is None:
            y0 = self._prefilter(t[:1], rate[:1], force[:1] if G is self.G else rate[:1] * 0, white[:1])[0]
            if len(self.sos):
                self.zi = np.ascontiguousarray(signal.sosfilt_zi(self.sos)[:, :, None] * y0[None, None, :])
            else:
                self.zi = np.zeros((0, 2, 3))
        lsb = 0.0 if si["lsb"] is None else float(si["lsb"])
        if self.backend == "numba":
            from . import _kernels as kern
            out = np.empty_like(rate)
            kern.apply_errors(t, rate, force, self.M, self.nl, G, self.b0, float(si["range"]), lsb,
                              self.t0, self.ds, self.slow, self.t0, self.df, self.fast, white,
                              np.ascontiguousarray(self.sos), self.zi,
                              _NO_POST if post is None else np.ascontiguousarray(post, np.float64), out)
            return out
        y = rate @ self.M.T + self.nl * rate * np.abs(rate) / si["range"] + force @ G.T + self.b0
        y += self._grid(self.slow, self.ds, t) + self._grid(self.fast, self.df, t) + white
        if len(self.sos):
            y, self.zi = signal.sosfilt(self.sos, y, axis=0, zi=self.zi)
        if post is not None:
            y = y + post
        np.clip(y, -si["range"], si["range"], out=y)
        if lsb > 0:
            y = np.round(y / lsb) * lsb
        return y


def _gm(rng, n, dt, corr_time, sigma2):
    phi = np.exp(-dt / corr_time)
    w = rng.standard_normal((n, 3)) * np.sqrt(sigma2 * (1 - phi * phi))
    w[0] = rng.standard_normal(3) * np.sqrt(sigma2)
    return signal.lfilter([1.0], [1.0, -phi], w, axis=0)


class ImuErrorGenerator:
    """Gyro + accelerometer error generators of one IMU for one run."""

    def __init__(self, model: ImuErrorModel, seed: int, t0: float, t_end: float, prefix: str = "imu",
                 backend: str = "numba", hf_rate_hz: float = 0.0):
        self.model = model
        kw = dict(seed=seed, prefix=prefix, t0=t0, t_end=t_end, rate_hz=model.rate_hz,
                  decades=model.bias_flicker_decades, per_decade=model.bias_gm_per_decade, backend=backend)
        self.gyro = AxisGroupErrors(model.gyro.si(), "gyro", **kw)
        self.accel = AxisGroupErrors(model.accel.si(), "accel", **kw)
        self.sampler = None
        if hf_rate_hz:
            from .imu_hf import HighBandSampler
            self.sampler = HighBandSampler(self, hf_rate_hz)

    def apply(self, t, dt, dtheta, dvel, hf=None):
        """Noisy (dtheta, dvel) for ideal increments over intervals of length ``dt`` (n,); ``hf``: the
        high band over the same rows (sensors.imu_hf.HighBandView.rows)."""
        w = dtheta / dt[:, None]
        f = dvel / dt[:, None]
        pg = pa = None
        if hf is not None:
            pg, pa = self.sampler.post(w, f, hf)
        yg = self.gyro.apply(t, w, f, post=pg)
        ya = self.accel.apply(t, f, post=pa)
        return yg * dt[:, None], ya * dt[:, None]

    def realisation(self) -> dict:
        out = {"gyro": self.gyro.realisation(), "accel": self.accel.realisation()}
        if self.sampler is not None:
            out["high_band"] = self.sampler.summary()
        return out


def _imu_table(t, dt, dth, dv):
    out = {"time_s": t}
    for i, a in enumerate("xyz"):
        out[f"gyro_{a}_radps"] = dth[:, i] / dt
        out[f"accel_{a}_mps2"] = dv[:, i] / dt
        out[f"dtheta_{a}_rad"] = dth[:, i]
        out[f"dvel_{a}_mps"] = dv[:, i]
    return out


def synthesize_imu(truth, model: ImuErrorModel, seed: int, *, chunk: int = CHUNK, prefix: str = "imu",
                   ideal: bool = False, return_info: bool = False, hf: dict | None = None):
    """Ideal + noisy IMU table from a truth table in one chunked pass (bounded memory).

    ``ideal=True`` skips the errors (the noise-free table through the same path).
    ``hf``: the twin's navcore 'truth_hf' table (the weld / vibration motion above the truth's band); the
    sensor samples it through its bandwidth and range (sensors.imu_hf). Ignored with ``ideal=True``.
    Returns the 'imu' table dict (and, with ``return_info``, the per-run error realisation).
    """
    from .imu import _columns, ideal_increments, interval_lengths

    t = np.asarray(truth["time_s"], dtype=np.float64)
    n = len(t)
    hfv = None if (ideal or hf is None) else _hf_view(hf, t)
    gen = None if ideal else ImuErrorGenerator(model, seed, float(t[0]), float(t[-1]), prefix,
                                               hf_rate_hz=0.0 if hfv is None else hfv.rate_hz)
    cols = _columns(truth)
    dth = np.empty((n, 3))
    dv = np.empty((n, 3))
    for i0 in range(0, n, chunk):
        i1 = min(n, i0 + chunk)
        a, b = ideal_increments(truth, i0, i1, "numba", cols)
        if gen is not None:
            d = interval_lengths(t[max(i0 - 1, 0):i1])
            d = d[1:] if i0 > 0 else d
            a, b = gen.apply(t[i0:i1], d, a, b, hf=None if hfv is None else hfv.rows(i0, i1))
        dth[i0:i1] = a
        dv[i0:i1] = b
    dt = interval_lengths(t)
    out = _imu_table(t, dt, dth, dv)
    if return_info:
        return out, ({} if gen is None else gen.realisation())
    return out


def _hf_view(hf, t):
    from .imu_hf import HighBandView
    return HighBandView(hf, t)


def apply_imu_errors(ideal: dict, model: ImuErrorModel, seed: int, *, chunk: int = CHUNK, prefix: str = "imu",
                     return_info: bool = False, backend: str = "numba"):
    """Noisy IMU table from an ideal IMU table (same streams and algorithm as synthesize_imu)."""
    from .imu import interval_lengths

    t = np.asarray(ideal["time_s"], dtype=np.float64)
    n = len(t)
    gen = ImuErrorGenerator(model, seed, float(t[0]), float(t[-1]), prefix, backend)
    dt = interval_lengths(t)
    dth = np.empty((n, 3))
    dv = np.empty((n, 3))
    for i0 in range(0, n, chunk):
        i1 = min(n, i0 + chunk)
        a = np.stack([ideal[f"dtheta_{x}_rad"][i0:i1] for x in "xyz"], -1)
        b = np.stack([ideal[f"dvel_{x}_mps"][i0:i1] for x in "xyz"], -1)
        dth[i0:i1], dv[i0:i1] = gen.apply(t[i0:i1], dt[i0:i1], a, b)
    out = _imu_table(t, dt, dth, dv)
    if return_info:
        return out, gen.realisation()
    return out
