"""Weld-crossing shocks and broadband cup-wall vibration of the pig body (issue 15), numpy/scipy only.

Why: the twin low-passes its recorded pose at ``TwinConfig.truth_cutoff_hz`` (rigid-contact chatter is
not IMU truth), which also removes everything a real in-line IMU feels above that: the cups hitting
every girth-weld bead and rubbing the wall. This module supplies that motion from a compliant model of
the pig and adds it to the filtered pose (twin/truth.py), so the rates and specific force of the truth
are the exact derivatives of the pose they come with.

Model (body axes at the pig's axis centre; cups at x = +a (front) and -a (rear), a = cup_spacing / 2):

* Each cup is a radial spring-damper on the wall, lateral stiffness k [N/m] and damping c [N s/m] per
  cup and per lateral axis (``PigConfig.cup_radial_stiffness_npm``, ``cup_radial_damping_nspm``): a cup
  ring whose radial stiffness per radian is k' pushes back on a lateral displacement d by pi k' d, so a
  first circumferential harmonic h1 cos(phi - phi1) of the wall's inward displacement is a base
  displacement of the wall centre by h1 towards phi1 + pi. A uniform (axisymmetric) bead on a centred,
  linear cup gives no lateral force at all; what reaches the body is
      e_w = h_w [ weld_eccentricity * up_b + weld_asymmetry * n_w ],   n_w ~ N(0, I_2) (body y, z)
  with ``up_b`` the body-frame up direction (the pig rides on the lower halves of its cups, which carry
  its weight: at eccentricity 1 the bead lifts the loaded side by its full height, as the twin's rigid
  pig resting on the bottom of the bore does) and a random first harmonic of the bead height around the
  circumference (per weld, stream ``twin.weld_shock``).
* The bead under cup i is a base excitation in arclength: u_i(t) = e_w b(s_i(t) - s_w), b the mesh's
  normalised bead profile (twin.pipeline_mesh.bore_radius: 0 at |ds| >= w/2, 1 on |ds| <= w/6, linear
  ramps), s_i the cup's arclength; the rear cup crosses the same weld L/v after the front one.
* Body: heave z / pitch theta (about +y) and sway y / yaw psi (about +z), mass m and inertia
  I_yy = I_zz of the pig config. With equal cups at +-a the planes and the translational / rotational
  modes decouple into single-degree-of-freedom base-excited oscillators
      x'' = w^2 (ubar - x) + 2 zeta w (ubar' - x')
      heave: w^2 = 2k/m,       2 zeta w = 2c/m,       ubar = (u_f + u_r) / 2              (z component)
      pitch: w^2 = 2k a^2/I,   2 zeta w = 2c a^2/I,   ubar = -(u_f - u_r) / (2a)          (z component)
      sway:  as heave (y component);  yaw: as pitch with ubar = +(u_f - u_r) / (2a) (y component)
  The base input of a bead is piecewise linear in time (kink times from the cup's arclength track), so
  the response is a sum of closed-form ramp responses (``ramp_response``): for a unit-slope ramp
      x(t) = t - exp(-s t) sin(wd t) / wd,   s = zeta w, wd = w sqrt(1 - zeta^2)
      x''(t) = exp(-s t) [2 s cos(wd t) + (w^2 (1 - 2 zeta^2) / wd) sin(wd t)]   (x''(0+) = 2 zeta w)
* Broadband vibration: the wall's radial profile under the cup lips is a random process in arclength
  (per lateral axis, independent) with one-sided PSD
      S(kappa) = S0 kappa0^2 / (kappa^2 + kappa1^2) * |P(kappa)|^2,   kappa0 = 1 cycle/m, kappa1 = 0.1 cycle/m
  (a kappa^-2 profile, the ISO 8608 road-profile form with waviness 2, made stationary below kappa1) seen
  through the cup lip's contact patch: P a 2nd-order low-pass at kappa_c = 1 / (2 pi l), l =
  ``cup_contact_patch_m``. Both cups run on the same profile (the rear one L later), so its temporal
  spectrum S(f / v) / v and with it the vibration grows with speed without any speed parameter. The
  profile is generated on a 1 mm ... patch/4 arclength grid (stream ``twin.vibration``), sampled at
  each cup's arclength at the physics rate and passed through the same oscillators (exact first-order-
  hold discretisation).
* Added to the truth: the body motion is band-limited to ``RESPONSE_BAND_FRAC`` x the truth rate
  (zero-phase 4th-order Butterworth; the truth is a sampled signal and its own integration test and the
  IMU's interval integrals must stay exact), and its part below ``truth_cutoff_hz`` is taken out with
  the twin's own zero-phase filter (below the cutoff the pose stays the physics engine's, which already
  has the rigid pig's low-frequency lift over each bead). The small rotation (0, theta, psi) multiplies
  the filtered attitude in body axes and the IMU point moves by C_nb ([0, y, z] + dtheta x r_imu).
"""
from __future__ import annotations

from functools import lru_cache

import math
from dataclasses import dataclass

import numpy as np

RESPONSE_BAND_FRAC = 0.4        # band limit of the added motion, fraction of the truth rate
HF_BAND_FRAC = 0.4              # band limit of the high-band table (truth_hf), fraction of its rate
FINE_FACTOR = 8                 # weld windows are evaluated at this multiple of the physics rate
KAPPA1 = 0.1                    # cycles/m, corner below which the roughness profile is flat (stationary)


@dataclass(frozen=True)
class Modes:
    """The four SDOF oscillators: natural frequencies w [rad/s] and damping ratios."""
    w_heave: float
    z_heave: float
    w_pitch: float
    z_pitch: float
    a: float                    # half the cup spacing [m]

    @property
    def f_hz(self):
        return self.w_heave / (2 * math.pi), self.w_pitch / (2 * math.pi)


def modes(pig, bore_in: float) -> Modes:
    from .pig import _cyl_inertia, cup_diameter

    k, c, m = pig.cup_radial_stiffness_npm, pig.cup_radial_damping_nspm, pig.mass_kg
    if pig.inertia_kgm2 is None:
        _, iyy, izz = _cyl_inertia(m, cup_diameter(pig, bore_in) / 2 * 0.8, pig.body_length_m)
    else:
        _, iyy, izz = pig.inertia_kgm2
    a = 0.5 * pig.cup_spacing_m
    I = 0.5 * (iyy + izz)           # the planes share the oscillator (axisymmetric pig: iyy = izz)
    wh = math.sqrt(2 * k / m)
    wp = math.sqrt(2 * k * a * a / I)
    return Modes(wh, (2 * c / m) / (2 * wh), wp, (2 * c * a * a / I) / (2 * wp), a)


def ramp_response(t, w, zeta, deriv=0):
    """Response of the base-excited SDOF to a unit-slope base ramp starting at t = 0 (0 for t <= 0).

    deriv 0: displacement, 1: velocity, 2: acceleration (closed form, see the module docstring)."""
    t = np.asarray(t, float)
    tp = np.maximum(t, 0.0)
    s = zeta * w
    wd = w * math.sqrt(1.0 - zeta * zeta)
    e = np.exp(-s * tp)
    c, sn = np.cos(wd * tp), np.sin(wd * tp)
    if deriv == 0:
        out = tp - e * sn / wd
    elif deriv == 1:
        out = 1.0 - e * (c - (s / wd) * sn)
    else:
        out = e * (2 * s * c + (w * w * (1 - 2 * zeta * zeta) / wd) * sn)
    return np.where(t > 0.0, out, 0.0)


@lru_cache(maxsize=64)
def _butter_sos(order, fc, fs):
    from scipy.signal import butter

    return butter(order, fc, fs=fs, output="sos")


def _lp(y, fs, fc, order=4):
    from scipy.signal import sosfiltfilt

    if fc >= 0.45 * fs or len(y) < 30:
        return y
    sos = _butter_sos(int(order), float(fc), float(fs))
    return sosfiltfilt(sos, y, axis=0, padtype="odd", padlen=min(len(y) - 1, int(3 * fs / fc)))


def bead_kinks(t_of_s, s_w, width):
    """Kink times and time slopes of the normalised bead profile under one cup: returns (times (4,), slopes (4,)).

    ``t_of_s``: callable arclength -> time of the cup. The ramps are linear in time between the kink
    times (so the profile returns exactly to 0 after the last kink whatever the speed did)."""
    ks = s_w + width * np.array([-0.5, -1.0 / 6.0, 1.0 / 6.0, 0.5])
    tk = np.asarray(t_of_s(ks), float)
    up = 1.0 / max(tk[1] - tk[0], 1e-9)
    dn = 1.0 / max(tk[3] - tk[2], 1e-9)
    return tk, np.array([up, -up, -dn, dn])


def _channels(tt, kinks, e_yz, md: Modes, deriv):
    """(n, 4) heave, pitch, sway, yaw of one weld from its kinks {'front': (tk, sl), 'rear': ...}."""
    out = np.zeros((len(tt), 4))
    for cup, sgn in (("front", 1.0), ("rear", -1.0)):
        if cup not in kinks:
            continue
        tk, sl = kinks[cup]
        rh = sum(sl[j] * ramp_response(tt - tk[j], md.w_heave, md.z_heave, deriv) for j in range(4))
        rp = sum(sl[j] * ramp_response(tt - tk[j], md.w_pitch, md.z_pitch, deriv) for j in range(4))
        out[:, 0] += 0.5 * e_yz[1] * rh
        out[:, 1] += -sgn * e_yz[1] / (2 * md.a) * rp
        out[:, 2] += 0.5 * e_yz[0] * rh
        out[:, 3] += sgn * e_yz[0] / (2 * md.a) * rp
    return out


def _imu_accel(ch, r_imu):
    """Acceleration of the IMU point in body axes from (n, 4) channel accelerations (small motion)."""
    th = np.stack([np.zeros(len(ch)), ch[:, 1], ch[:, 3]], -1)
    return np.stack([np.zeros(len(ch)), ch[:, 2], ch[:, 0]], -1) + np.cross(th, r_imu)


def weld_response(t, arc_t, arc, speed, up_b, welds, width, pig, bore_in, cfg, rng, r_imu, hf=None):
    """Physics-rate body motion of every weld crossing plus the crossing labels.

    t: physics times; arc_t, arc: the IMU point's arclength track (monotone, sensor rate); speed at
    arc_t; up_b(t) -> (n, 3) body-frame up direction; welds: cl.welds columns (s_m, bead_height_m);
    r_imu: IMU point from the axis centre (body axes); hf: a ``HighBand`` to add the crossings' part above the
    truth's band to (None: not made)."""
    md = modes(pig, bore_in)
    fs = 1.0 / cfg.physics_dt_s
    f_band = RESPONSE_BAND_FRAC * cfg.sensor_rate_hz
    fine_fs = FINE_FACTOR * fs
    N = len(t)
    ch_total = np.zeros((N, 4))
    x_imu = float(r_imu[0])
    run = np.maximum.accumulate(arc)
    cup_x = {"front": md.a, "rear": -md.a}
    tail = min(1.5, 8.0 / (min(md.z_heave * md.w_heave, md.z_pitch * md.w_pitch)))
    rows = []
    fine = []
    s_w_all = np.asarray(welds["s_m"], float)
    h_all = np.asarray(welds["bead_height_m"], float)
    # one draw per weld of the pipeline (not per crossed weld): the same seed gives the same bead harmonic
    # to a weld whatever part of the line a run covers
    n_w = rng.standard_normal((len(s_w_all), 2))
    for i, (s_w, h) in enumerate(zip(s_w_all, h_all)):
        if h <= 0:
            continue
        kinks = {}
        for cup, xc in cup_x.items():
            s_lo, s_hi = s_w - width / 2 - (xc - x_imu), s_w + width / 2 - (xc - x_imu)
            if s_lo <= run[0] or s_hi >= run[-1]:
                continue

            def t_of_s(sv, xc=xc):
                return np.interp(np.asarray(sv) - (xc - x_imu), run, arc_t)
            kinks[cup] = bead_kinks(t_of_s, s_w, width)
        if not kinks:
            continue
        t0 = min(k[0][0] for k in kinks.values())
        t1 = max(k[0][3] for k in kinks.values())
        tc = 0.5 * (t0 + t1)
        up = up_b(np.array([tc]))[0]
        e_yz = h * (pig.weld_eccentricity * up[1:] + pig.weld_asymmetry * n_w[i])
        # fine window aligned to the physics grid
        j0 = max(0, int(math.floor((t0 - 0.1) * fs)))
        j1 = min(N - 1, int(math.ceil((t1 + tail) * fs)))
        if j1 - j0 < 4:
            continue
        tt = t[j0] + np.arange((j1 - j0) * FINE_FACTOR + 1) / fine_fs
        x = _channels(tt, kinks, e_yz, md, 0)
        xb = _lp(x, fine_fs, f_band)
        ch_total[j0:j1 + 1] += xb[::FINE_FACTOR]
        a_raw = _imu_accel(_channels(tt, kinks, e_yz, md, 2), r_imu)
        a_bl = _lp(a_raw, fine_fs, f_band)
        a_add = a_bl - _lp(a_bl, fine_fs, cfg.truth_cutoff_hz)
        fine.append((tt, a_raw, a_add))
        if hf is not None:
            _weld_high_band(hf, tt, a_raw, _channels(tt, kinks, e_yz, md, 1), fine_fs, f_band)
        for cup, (tk, _sl) in kinks.items():
            other = [k[0][0] for c2, k in kinks.items() if c2 != cup and k[0][0] > tk[0]]
            t_end = min([tk[3] + 0.25] + [o - 1e-3 for o in other])
            m = (tt >= tk[0] - 1e-3) & (tt <= t_end)
            sp = float(np.interp(tk[1], arc_t, speed))
            rows.append((float(tk[0]), i, cup, float(s_w), float(s_w - (cup_x[cup] - x_imu)), sp, float(h),
                         float(np.linalg.norm(a_add[m], axis=1).max()) if m.any() else 0.0,
                         float(np.linalg.norm(a_raw[m], axis=1).max()) if m.any() else 0.0))
    rows.sort(key=lambda r: r[0])
    tcol = np.array([r[0] for r in rows], float)
    for j in range(1, len(tcol)):
        if tcol[j] <= tcol[j - 1]:
            tcol[j] = tcol[j - 1] + 1e-6
    crossings = {"time_s": tcol, "weld_id": np.array([r[1] for r in rows], dtype=np.int64),
                 "cup": np.array([r[2] for r in rows], dtype=object),
                 "arclength_m": np.array([r[3] for r in rows], float),
                 "imu_arclength_m": np.array([r[4] for r in rows], float),
                 "speed_mps": np.array([r[5] for r in rows], float),
                 "bead_height_m": np.array([r[6] for r in rows], float),
                 "peak_f_mps2": np.array([r[7] for r in rows], float),
                 "peak_f_raw_mps2": np.array([r[8] for r in rows], float)}
    return ch_total, crossings, fine, md


def roughness_profile(s0, s1, pig, rng):
    """(s grid, (n, 2) y/z wall profile) of the wall roughness under the cup lips on [s0, s1] (module docstring)."""
    from scipy.signal import lfilter

    ell = pig.cup_contact_patch_m
    ds = min(1e-3 * 2.5, ell / 4.0)
    n = int(math.ceil((s1 - s0) / ds)) + 2
    s = s0 + ds * np.arange(n)
    # OU in s: du/ds = -2 pi kappa1 u + sigma xi, one-sided PSD sigma^2 / ((2 pi)^2 (kappa^2 + kappa1^2)) ... set
    # the kappa >> kappa1 tail to S0 kappa0^2 / kappa^2  ->  sigma^2 = (2 pi)^2 S0 (kappa0 = 1) / 2 (one-sided)
    lam = 2 * math.pi * KAPPA1
    phi = math.exp(-lam * ds)
    sigma2 = (2 * math.pi) ** 2 * pig.wall_roughness_psd_m3 / 2.0
    var_stat = sigma2 / (2 * lam)
    w = rng.standard_normal((n, 2)) * math.sqrt(var_stat * (1 - phi * phi))
    w[0] = rng.standard_normal(2) * math.sqrt(var_stat)
    u = lfilter([1.0], [1.0, -phi], w, axis=0)
    # contact patch: first-order low-pass in s at kappa_c = 1 / (2 pi ell) run forward and
    # backward (zero phase, |P|^2 = 1 / (1 + (kappa / kappa_c)^2)^2)
    b = math.exp(-ds / ell)
    u = lfilter([1 - b], [1.0, -b], u, axis=0)
    u = lfilter([1 - b], [1.0, -b], u[::-1], axis=0)[::-1]
    return s, u


def _sdof_foh(x_in, dt, w, zeta):
    """Displacement response of the base-excited SDOF to a piecewise-linear input sampled every dt (exact)."""
    from scipy.signal import cont2discrete, lfilter

    num = [2 * zeta * w, w * w]
    den = [1.0, 2 * zeta * w, w * w]
    bd, ad, _ = cont2discrete((num, den), dt, method="foh")
    bd = np.ravel(bd)
    return lfilter(bd, ad, x_in, axis=0)


def vibration_response(t, s_imu, pig, bore_in, cfg, rng, r_imu, keep=None):
    """Physics-rate (N, 4) heave/pitch/sway/yaw of the broadband cup-wall vibration (``keep``: a dict that
    gets the wall profile under 'profile', for ``vibration_high_band``)."""
    md = modes(pig, bore_in)
    x_imu = float(r_imu[0])
    a = md.a
    s_f = s_imu + (a - x_imu)
    s_r = s_imu - (a + x_imu)
    s_grid, prof = roughness_profile(min(s_r.min(), s_f.min()) - 0.01, max(s_r.max(), s_f.max()) + 0.01, pig, rng)
    if keep is not None:
        keep["profile"] = (s_grid, prof)
    uf = np.stack([np.interp(s_f, s_grid, prof[:, k]) for k in range(2)], -1)
    ur = np.stack([np.interp(s_r, s_grid, prof[:, k]) for k in range(2)], -1)
    # the record starts at rest with the wall under the cups: remove the initial offset of the input
    uf -= uf[0]
    ur -= ur[0]
    dt = cfg.physics_dt_s
    out = np.zeros((len(t), 4))
    out[:, 0] = _sdof_foh(0.5 * (uf[:, 1] + ur[:, 1]), dt, md.w_heave, md.z_heave)
    out[:, 1] = _sdof_foh(-(uf[:, 1] - ur[:, 1]) / (2 * a), dt, md.w_pitch, md.z_pitch)
    out[:, 2] = _sdof_foh(0.5 * (uf[:, 0] + ur[:, 0]), dt, md.w_heave, md.z_heave)
    out[:, 3] = _sdof_foh((uf[:, 0] - ur[:, 0]) / (2 * a), dt, md.w_pitch, md.z_pitch)
    return _lp(out, 1.0 / dt, RESPONSE_BAND_FRAC * cfg.sensor_rate_hz)


def to_pose(ch, r_imu):
    """(N, 4) heave/pitch/sway/yaw -> (IMU-point displacement (N, 3), rotation vector (N, 3)) in body axes."""
    rot = np.stack([np.zeros(len(ch)), ch[:, 1], ch[:, 3]], -1)
    disp = np.stack([np.zeros(len(ch)), ch[:, 2], ch[:, 0]], -1) + np.cross(rot, r_imu)
    return disp, rot


# ----------------------------------------------------------------------------- high band (truth_hf)
@dataclass
class HighBand:
    """The part of the added motion between the truth's band (RESPONSE_BAND_FRAC x the truth rate) and
    HF_BAND_FRAC x ``rate_hz``: body-frame angular rate ``omega`` and specific force ``f`` at the IMU point,
    (N, 3) on the grid t_j = j / rate_hz (j = 0 .. N - 1, the truth's time base).

    Why a separate table: the truth at the sensor rate can only carry what is below its Nyquist frequency,
    and its pose must integrate exactly; a real IMU sees the shock's full spectrum through its own bandwidth
    and sampling. The high band integrates to micrometres and microradians of pose (a 10 m/s^2 component at
    100 Hz moves the IMU by 25 um), which the pose leaves out; the rotation's effect on the gravity
    reaction (omega_hf integrated x f_b, below 1e-3 m/s^2) is left out of ``f``."""
    rate_hz: float
    omega: np.ndarray
    f: np.ndarray

    @classmethod
    def zeros(cls, rate_hz, t_end):
        n = int(math.floor(t_end * rate_hz + 1e-9)) + 1
        return cls(float(rate_hz), np.zeros((n, 3)), np.zeros((n, 3)))


def hf_rate_problem(cfg) -> str | None:
    """Why ``cfg.imu_hf_rate_hz`` cannot be used (None: it can)."""
    r = float(cfg.imu_hf_rate_hz)
    fine = FINE_FACTOR / cfg.physics_dt_s
    k = r / cfg.sensor_rate_hz
    d = fine / r if r > 0 else 0.0
    if r < 0:
        return f"must be >= 0 (0 = off), got {r:g}"
    if abs(k - round(k)) > 1e-9 * k or round(k) < 2:
        return f"must be an integer multiple (>= 2) of twin.sensor_rate_hz ({cfg.sensor_rate_hz:g} Hz), got {r:g}"
    if abs(d - round(d)) > 1e-9 * d or round(d) < 1:
        return f"must divide {FINE_FACTOR} x the physics rate ({fine:g} Hz), got {r:g}"
    return None


def _band(y, fs, f_lo, f_hi):
    """Zero-phase band between the truth's band limit and the high band's limit: lp(f_hi) - lp(f_lo)."""
    return _lp(y, fs, f_hi) - _lp(y, fs, f_lo)


def _weld_high_band(hf: HighBand, tt, a_raw, v_ch, fine_fs, f_band):
    """Add one weld window's high band (fine grid tt, raw IMU acceleration, channel velocities) to ``hf``."""
    f_hi = HF_BAND_FRAC * hf.rate_hz
    step = int(round(fine_fs / hf.rate_hz))
    om = np.stack([np.zeros(len(v_ch)), v_ch[:, 1], v_ch[:, 3]], -1)
    both = _band(np.hstack([a_raw, om]), fine_fs, f_band, f_hi)[::step]     # one filter pass, column-wise
    a, w = both[:, :3], both[:, 3:]
    j0 = int(round(tt[0] * hf.rate_hz))
    j1 = min(len(hf.f), j0 + len(a))
    hf.f[j0:j1] += a[: j1 - j0]
    hf.omega[j0:j1] += w[: j1 - j0]


def _tf_foh(num, den, dt):
    from scipy.signal import cont2discrete
    bd, ad, _ = cont2discrete((num, den), dt, method="foh")
    return np.ravel(bd), ad


def vibration_high_band(hf: HighBand, ts, s_truth, pig, bore_in, cfg, r_imu, profile):
    """Add the cup-wall vibration's high band to ``hf``: the same wall profile as ``vibration_response``
    (``profile`` = its (s grid, (n, 2) y/z profile)) sampled under each cup on the high band's grid, the
    four oscillators' displacement and velocity by exact first-order-hold discretisation, and their
    acceleration x'' = w^2 (u - x) + 2 zeta w (u' - x') (u' the input's slope, central differences)."""
    from scipy.signal import lfilter

    md = modes(pig, bore_in)
    x_imu = float(r_imu[0])
    a = md.a
    dt = 1.0 / hf.rate_hz
    th = np.arange(len(hf.f)) * dt
    s_imu = np.interp(th, ts, s_truth)
    s_grid, prof = profile
    s_f = np.clip(s_imu + (a - x_imu), s_grid[0], s_grid[-1])
    s_r = np.clip(s_imu - (a + x_imu), s_grid[0], s_grid[-1])
    uf = np.stack([np.interp(s_f, s_grid, prof[:, k]) for k in range(2)], -1)
    ur = np.stack([np.interp(s_r, s_grid, prof[:, k]) for k in range(2)], -1)
    uf -= uf[0]
    ur -= ur[0]
    inputs = (0.5 * (uf[:, 1] + ur[:, 1]), -(uf[:, 1] - ur[:, 1]) / (2 * a),
              0.5 * (uf[:, 0] + ur[:, 0]), (uf[:, 0] - ur[:, 0]) / (2 * a))
    acc = np.zeros((len(th), 4))
    vel = np.zeros((len(th), 4))
    for c, u in enumerate(inputs):
        w, z = (md.w_heave, md.z_heave) if c in (0, 2) else (md.w_pitch, md.z_pitch)
        den = [1.0, 2 * z * w, w * w]
        bx, ax = _tf_foh([2 * z * w, w * w], den, dt)
        bv, av = _tf_foh([2 * z * w, w * w, 0.0], den, dt)
        x = lfilter(bx, ax, u)
        v = lfilter(bv, av, u)
        acc[:, c] = w * w * (u - x) + 2 * z * w * (np.gradient(u, dt) - v)
        vel[:, c] = v
    f_band = RESPONSE_BAND_FRAC * cfg.sensor_rate_hz
    f_hi = HF_BAND_FRAC * hf.rate_hz
    om = np.stack([np.zeros(len(th)), vel[:, 1], vel[:, 3]], -1)
    both = _band(np.hstack([_imu_accel(acc, r_imu), om]), hf.rate_hz, f_band, f_hi)   # one pass, column-wise
    hf.f += both[:, :3]
    hf.omega += both[:, 3:]
