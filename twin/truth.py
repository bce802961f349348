"""Truth from the physics record: smooth, then differentiate analytically; events and slip labels.

Method (pure numpy/scipy, no pybullet):

1. The record holds the base CoM pose at every physics step. The IMU point is
   ``p_imu = p_com + C_nb (imu_offset + [0, 0, ballast])`` (the IMU sits at ``imu_offset_m`` from the
   axis centre; the CoM is ``ballast_offset_m`` below the axis).
2. Position and quaternion (sign-continuous) are low-passed with a zero-phase 4th-order Butterworth
   at ``truth_cutoff_hz`` (contact chatter of the rigid sim is broadband; it is not IMU truth) and
   interpolated by quintic splines through the physics-rate samples.
3. At the sensor rate: ``pos`` = spline, ``vel`` = its first and ``acc`` its second analytic
   derivative; ``q = r/|r|`` with r the quaternion spline, ``q_dot`` its exact derivative and
   ``omega_nb_b = 2 vec(q^* q_dot)``, so ``q_dot = 0.5 q (x) [omega; 0]`` holds exactly and
   integrating omega and acc reproduces the pose (tests/test_twin_truth.py).
4. Arclength: nearest centreline station of the IMU point; geodetic through
   ``Centreline.world_to_geodetic`` (docs/conventions.md mapping).
5. Odometer truth: the wheel centre by forward kinematics (base pose + arm angle); its contact
   point is the foot of the centre on the nearest flat face of the meshed n-gon bore, at the
   local inscribed radius with the weld-bead profile (``wall_contact``; blended between the two
   faces in a vertex groove). ``wheel_distance_m`` = signed path length of that contact point
   (the true distance the wheel's contact travels on the wall: in a bend it is not the
   centreline arclength, and side scrub of a rolling pig counts), ``wheel_rolled_m`` = wheel joint
   angle x radius (what an ideal encoder reads). The wheel touches when its gap to that face is
   below ``wheel_contact_tol_m``. The contact point is not low-passed: the 10 Hz filter of the pose
   smeared each 2 mm weld bead over +-50 ms and put +-2 mm transients into distance - rolled.
6. Labels (slips table, (t_start, t_end] intervals, wheel-contact arclengths, slip distance =
   contact-path distance - rolled, slip ratio = 1 - rolled / contact-path distance):
   * ``slip``: the slip speed d(distance - rolled)/dt exceeds max(slip_threshold_mps,
     slip_threshold_frac x contact speed);
   * ``liftoff``: the wheel has no contact (its rolled distance may lag, never lead);
   * ``overread``: the wheel rolled more than its contact travelled: a lift-off in which it ran
     ahead (spun up by the weld bead it bounced off), and
   * the drift cover (``_drift_cover``): everywhere else, any change of rolled - distance beyond
     ``odo_label_tol_m`` is labelled, ``overread`` when the wheel ran ahead by more than the
     tolerance in the interval, else ``slip`` (creep below the speed threshold, side scrub). The
     main over-read is a mesh artefact: the sphere wheel on a flat facet of a pig rolled by phi
     from the facet middle touches it at r cos(phi) from its axle and over-reads by
     1/cos(phi) - 1 (up to 1/cos(pi/32) - 1 = 0.48 % on a 32-gon; 0.3-0.4 % measured on straights
     where the pig rests 4-5 deg rolled, 80-90 mm per horizontal 90 deg bend, ~0.8 m over bends-v1 at
     1 m/s); a round bore would give none. It is labelled, not corrected.
   Outside the labels |(rolled - distance) - its value at the end of the previous label| <=
   odo_label_tol_m (0.1 mm, a third of a 1024-count tick of a 5 cm wheel). ``overread`` rows are
   written only with ``TwinConfig.overread_labels`` (default off: scenarios/dataset.py counts
   slip / liftoff events only); without it the over-read intervals are left out of this table (a
   spun-up lift-off stays ``liftoff``) and sensors.odometer labels them at tick level from the
   truth columns.
"""
from __future__ import annotations

import math

import numpy as np

from navcore.rotations import dcm_from_quat, euler_from_dcm, quat_conj, quat_multiply

from .config import TwinConfig
from .pig import PigConfig, wheel_contact_angle
from .world import RunResult


def _lowpass(y, fs, fc):
    from scipy.signal import butter, sosfiltfilt

    if fc <= 0 or fc >= 0.45 * fs or len(y) < 30:
        return y
    sos = butter(4, fc, fs=fs, output="sos")
    pad = min(len(y) - 1, int(3 * fs / fc))
    # odd padding keeps the local trend at the ends (even padding would bring a moving pig to rest)
    return sosfiltfilt(sos, y, axis=0, padtype="odd", padlen=pad)


def _continuous_quat(q):
    q = q.copy()
    d = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.cumsum(d < 0) % 2
    q[1:][flips == 1] *= -1
    return q


def _rotate(q, v):
    """C(q) v for unit quaternions q (N,4) scalar-last and vectors v (N,3) or (3,), without (N,3,3) matrices."""
    u, w = q[:, :3], q[:, 3:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def wheel_centre(pig: PigConfig, bore_in: float, p_com, q, q_arm):
    """World position of the wheel centre from the base CoM pose and the arm angle."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    qc = wheel_contact_angle(pig, 0.5 * bore_in)
    a = qc + q_arm
    L = pig.arm_length_m
    local = np.stack([pig.arm_pivot_x_m - L * np.cos(a), np.zeros_like(a),
                      pig.arm_pivot_z_m + L * np.sin(a) + pig.ballast_offset_m], axis=-1)
    return p_com + _rotate(q, local)


def _chunks(n, size=200_000):
    return [(a, min(a + size, n)) for a in range(0, n, size)]


def _runs(mask):
    """(start, end) index pairs of True runs (end exclusive)."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def wall_contact(cl, s, wc, wheel_radius, blend_m: float = 2e-4):
    """Gap, wall contact point and centreline tangent of a sphere wheel centred at ``wc`` (N,3)
    whose nearest centreline station is ``s``, on the meshed (faceted) bore.

    The mesh ring is a regular n-gon (n = ``mesh.ring_vertices``) with face middles at angles
    2 pi k / n from the frame's l axis towards u, each face at the local inscribed radius
    ``twin.pipeline_mesh.bore_radius`` (weld beads included). A sphere on a flat face touches it at
    the foot of the perpendicular from its centre, so the contact point is that foot on the
    nearest face (not the point at ID/2 on the radial line through the centre: that point sits
    ~ r_wheel sin(roll) off the real contact sideways and ignores the beads); in a vertex groove
    (both neighbouring faces within ``blend_m`` of touching) the two feet are blended by gap so the
    point does not jump between them. gap = face radius - centre height on the face normal - r.
    """
    from .pipeline_mesh import bore_radius

    n = int(cl.spec.mesh.ring_vertices)
    F = cl.frame(s)                                   # (N, 3, 3) columns t, l, u
    tg = F[:, :, 0]
    c = cl.position(s)
    d = wc - c
    d -= tg * np.einsum("ij,ij->i", d, tg)[:, None]
    th = np.arctan2(np.einsum("ij,ij->i", d, F[:, :, 2]), np.einsum("ij,ij->i", d, F[:, :, 1]))
    k0 = np.floor(th / (2.0 * np.pi / n))
    R = bore_radius(cl, s)
    gaps, feet = [], []
    for k in (k0, k0 + 1.0):                          # the two faces either side of the centre's angle
        a = k * (2.0 * np.pi / n)
        e = np.cos(a)[:, None] * F[:, :, 1] + np.sin(a)[:, None] * F[:, :, 2]
        h = np.einsum("ij,ij->i", d, e)
        gaps.append(R - h - wheel_radius)
        feet.append(c + d + (R - h)[:, None] * e)
    w0 = np.clip(0.5 + (gaps[1] - gaps[0]) / (2.0 * blend_m), 0.0, 1.0)[:, None]
    p = w0 * feet[0] + (1.0 - w0) * feet[1]
    return np.minimum(gaps[0], gaps[1]), p, tg


def _drift_cover(err, free, tol, back, settle):
    """Intervals (a, m) (sample indices) that cover the drift of ``err`` on the ``free`` samples.

    On each run of free samples the anchor is ``err`` at the sample before the run. Walking forward,
    the first sample where |err - anchor| > tol opens an interval at the last sample that was still
    within tol / 2 of the anchor; the interval closes at the first later sample m where ``err`` is
    settled (within tol / 2 of err[m] on [m - back, m + settle]), which becomes the new anchor. Hence
    outside the intervals |err - anchor| <= tol everywhere. An interval that does not settle before
    the end of the free run closes at the run's last sample.
    """
    from scipy.ndimage import maximum_filter1d, minimum_filter1d

    n = len(err)
    settle += (back + settle) % 2                 # odd window [m - back, m + settle]
    size = back + settle + 1
    idx = np.clip(np.arange(n) + (settle - back) // 2, 0, n - 1)   # centred filter, shifted
    hi = maximum_filter1d(err, size, mode="nearest")[idx]
    lo = minimum_filter1d(err, size, mode="nearest")[idx]
    settled = (hi - err <= 0.5 * tol) & (err - lo <= 0.5 * tol)
    out = []
    block = 4096
    for a, b in _runs(free):
        j = a
        anchor = err[a - 1] if a > 0 else err[a]
        near = a - 1 if a > 0 else a             # last index within tol / 2 of the anchor
        while j < b:
            found = -1
            k = j
            while k < b:                          # first exceedance in blocks
                seg = np.abs(err[k:min(k + block, b)] - anchor)
                hit = np.flatnonzero(seg > tol)
                if len(hit):
                    found = k + int(hit[0])
                    close = np.flatnonzero(seg[: hit[0]] <= 0.5 * tol)
                    if len(close):
                        near = k + int(close[-1])
                    break
                close = np.flatnonzero(seg <= 0.5 * tol)
                if len(close):
                    near = k + int(close[-1])
                k += block
            if found < 0:
                break
            m = b - 1                             # first settled sample (in blocks: long lines have many labels)
            for k in range(found, b, block):
                st = np.flatnonzero(settled[k:min(k + block, b)])
                if len(st):
                    m = k + int(st[0])
                    break
            out.append((max(near, 0), m))
            anchor, near, j = err[m], m, m + 1
    return out


def _added_motion(t, q_f, ts, arc, speed, sq, cl, pig, cfg, bore_in, seed):
    """Weld-crossing response and cup-wall vibration at the physics rate (twin/weldshock.py).

    Returns ((N, 3) IMU-point displacement, (N, 3) rotation vector) in body axes (zero when both are off),
    the weld-crossing labels, the per-weld fine-grid accelerations and the high band for truth_hf
    (``weldshock.HighBand``; None unless ``cfg.imu_hf_rate_hz``). The labels are made for every run
    with welds (their times, arclengths and the model's full-bandwidth peak); ``peak_f_mps2`` (what was
    added to the truth) is 0 with ``weld_response`` off."""
    from navcore.seeds import stream

    from . import weldshock as ws

    N = len(t)
    r_imu = np.array(pig.imu_offset_m, float)
    ch = np.zeros((N, 4))
    run = np.maximum.accumulate(arc)
    crossings, fine = None, []
    hf = None
    if cfg.imu_hf_rate_hz and (cfg.weld_response or cfg.vibration):
        hf = ws.HighBand.zeros(cfg.imu_hf_rate_hz, float(ts[-1]))
    wl = cl.welds
    if len(wl["s_m"]) and cl.spec.welds is not None and cl.spec.welds.bead_height_m > 0:
        def up_b(tq):
            r = sq(tq)
            qq = r / np.linalg.norm(r, axis=1, keepdims=True)
            return _rotate(quat_conj(qq), np.array([0.0, 0.0, 1.0]))
        ch_w, crossings, fine, _md = ws.weld_response(
            t, ts, run, speed, up_b, wl, cl.spec.welds.width_m, pig, bore_in, cfg,
            stream(seed, "twin.weld_shock"), r_imu, hf=hf if cfg.weld_response else None)
        if cfg.weld_response:
            ch += ch_w
        else:
            crossings["peak_f_mps2"] = np.zeros(len(crossings["time_s"]))
    if cfg.vibration:
        keep = {}
        ch += ws.vibration_response(t, np.interp(t, ts, run), pig, bore_in, cfg, stream(seed, "twin.vibration"), r_imu,
                                    keep=keep)
        if hf is not None:
            ws.vibration_high_band(hf, ts, run, pig, bore_in, cfg, r_imu, keep["profile"])
    if cfg.weld_response or cfg.vibration:
        # below the truth cutoff the pose stays the physics engine's (its rigid pig already rides over the beads)
        ch -= _lowpass(ch, 1.0 / cfg.physics_dt_s, cfg.truth_cutoff_hz)
    disp, rot = ws.to_pose(ch, r_imu)
    return disp, rot, crossings, fine, hf


def _small_rotation_quat(rot):
    """Unit quaternions (scalar-last) of rotation vectors (N, 3)."""
    a = np.linalg.norm(rot, axis=1, keepdims=True)
    half = 0.5 * a
    k = np.where(a > 0, np.sin(half) / np.where(a > 0, a, 1.0), 0.5)
    return np.concatenate([rot * k, np.cos(half)], axis=1)


def _spline_kinematics(t, p_f, q_f, ts):
    """Quintic splines through the physics-rate pose (positions p_f, scalar-last quaternions q_f at t)
    and their exact derivatives at the output times ts: (quaternion spline, pos, vel, acc, unit q_nb,
    body rate omega_nb, C_nb, roll, pitch, heading)."""
    from scipy.interpolate import make_interp_spline
    sp = make_interp_spline(t, p_f, k=5, axis=0)
    sq = make_interp_spline(t, q_f, k=5, axis=0)
    pos, vel, acc = sp(ts), sp(ts, 1), sp(ts, 2)
    r, rd = sq(ts), sq(ts, 1)
    nr = np.linalg.norm(r, axis=1, keepdims=True)
    qn = r / nr
    qd = rd / nr - r * (np.einsum("ij,ij->i", r, rd)[:, None] / nr ** 3)
    w = 2.0 * quat_multiply(quat_conj(qn), qd)
    Cn = dcm_from_quat(qn)
    roll, pitch, heading = euler_from_dcm(Cn)
    return sq, pos, vel, acc, qn, w[:, :3], Cn, roll, pitch, heading


def make_truth(res: RunResult, cl, pig: PigConfig, cfg: TwinConfig, bore_in: float, seed: int = 0):
    """Return (truth columns dict, events list, slips columns dict, diagnostics dict).

    ``seed``: the run's seed (streams ``twin.weld_shock`` and ``twin.vibration`` of the issue-15 model)."""
    raw = res.raw
    ok = np.all(np.isfinite(raw), axis=1)
    if not ok.all():
        raw = raw[: int(np.argmin(ok))]
    if len(raw) < 10:
        raise RuntimeError("twin recorded fewer than 10 physics steps")
    dt = cfg.physics_dt_s
    fs = 1.0 / dt
    t = raw[:, 0]
    p_com = raw[:, 1:4]
    q = _continuous_quat(raw[:, 4:8])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    lever = np.array(pig.imu_offset_m) + np.array([0.0, 0.0, pig.ballast_offset_m])
    p_imu = p_com + _rotate(q, np.broadcast_to(lever, p_com.shape))

    # ---- smooth + splines
    p_f = _lowpass(p_imu, fs, cfg.truth_cutoff_hz)
    q_f = _lowpass(q, fs, cfg.truth_cutoff_hz)
    rate = cfg.sensor_rate_hz
    n_out = int(math.floor(t[-1] * rate + 1e-9)) + 1
    ts = np.arange(n_out) / rate
    ts = ts[ts <= t[-1]]
    sq, pos, vel, acc, qn, omega, Cn, roll, pitch, heading = _spline_kinematics(t, p_f, q_f, ts)

    # ---- arclength
    st = res.s_track
    hint = np.interp(ts, st[:, 0], st[:, 1])
    arc = np.empty(len(ts))
    for a, b in _chunks(len(ts)):                 # chunks bound the geometry code's temporaries
        arc[a:b] = cl.nearest_s(pos[a:b], s_hint=hint[a:b])

    # ---- weld-crossing response and cup-wall vibration (issue 15), added after the low-pass: the small
    # displacement / rotation goes into the physics-rate pose, and the splines' exact derivatives give the
    # rates and specific force that go with it
    speed0 = np.einsum("ij,ij->i", vel, Cn[:, :, 0])
    disp, rot, crossings, fine, hf = _added_motion(t, q_f, ts, arc, speed0, sq, cl, pig, cfg, bore_in, seed)
    if cfg.weld_response or cfg.vibration:
        qfn = q_f / np.linalg.norm(q_f, axis=1, keepdims=True)
        p_f = p_f + _rotate(qfn, disp)
        q_f = quat_multiply(q_f, _small_rotation_quat(rot))
        sq, pos, vel, acc, qn, omega, Cn, roll, pitch, heading = _spline_kinematics(t, p_f, q_f, ts)

    # ---- geodetic
    lat, lon, h = np.empty(len(ts)), np.empty(len(ts)), np.empty(len(ts))
    for a, b in _chunks(len(ts)):
        lat[a:b], lon[a:b], h[a:b] = cl.world_to_geodetic(pos[a:b], s_hint=arc[a:b])

    # ---- odometer truth at the physics rate
    hint_p = np.interp(t, st[:, 0], st[:, 1]) + (pig.arm_pivot_x_m - pig.arm_length_m)
    N = len(t)
    s_w, gap = np.empty(N), np.empty(N)
    p_c, tg = np.empty((N, 3)), np.empty((N, 3))
    for a, b in _chunks(N):
        wc = wheel_centre(pig, bore_in, p_com[a:b], q[a:b], raw[a:b, 8])
        s_w[a:b] = cl.nearest_s(wc, s_hint=hint_p[a:b])
        gap[a:b], p_c[a:b], tg[a:b] = wall_contact(cl, s_w[a:b], wc, pig.wheel_radius_m)
    contact = gap < cfg.wheel_contact_tol_m
    dp = np.diff(p_c, axis=0)
    seg = np.linalg.norm(dp, axis=1) * np.sign(np.einsum("ij,ij->i", dp, tg[1:]))
    del dp, tg
    dist = np.concatenate([[0.0], np.cumsum(seg)])
    rolled = raw[:, 9] * pig.wheel_radius_m
    rolled = rolled - rolled[0]

    wheel_distance = np.interp(ts, t, dist)
    wheel_rolled = np.interp(ts, t, rolled)
    idx_near = np.clip(np.rint(ts / dt).astype(np.int64), 0, len(t) - 1)
    truth = {
        "time_s": ts, "lat_rad": lat, "lon_rad": lon, "height_m": h,
        "pos_e_m": pos[:, 0], "pos_n_m": pos[:, 1], "pos_u_m": pos[:, 2],
        "vel_e_mps": vel[:, 0], "vel_n_mps": vel[:, 1], "vel_u_mps": vel[:, 2],
        "acc_e_mps2": acc[:, 0], "acc_n_mps2": acc[:, 1], "acc_u_mps2": acc[:, 2],
        "q_x": qn[:, 0], "q_y": qn[:, 1], "q_z": qn[:, 2], "q_w": qn[:, 3],
        "roll_rad": roll, "pitch_rad": pitch, "heading_rad": heading,
        "omega_nb_x_radps": omega[:, 0], "omega_nb_y_radps": omega[:, 1], "omega_nb_z_radps": omega[:, 2],
        "arclength_m": arc, "wheel_distance_m": wheel_distance, "wheel_rolled_m": wheel_rolled,
        "b1_rad": np.interp(ts, t, raw[:, 10]), "b2_rad": np.interp(ts, t, raw[:, 11]),
        "wheel_contact": contact[idx_near],
        "speed_mps": np.einsum("ij,ij->i", vel, Cn[:, :, 0]),
    }

    # ---- events
    events = list(res.events)
    run_arc = np.maximum.accumulate(arc)

    def first_cross(sv):
        i = int(np.searchsorted(run_arc, sv))
        if i >= len(ts) or i == 0:
            return None
        a0, a1 = run_arc[i - 1], run_arc[i]
        f = 0.0 if a1 == a0 else (sv - a0) / (a1 - a0)
        return float(ts[i - 1] + f * (ts[i] - ts[i - 1]))

    b = cl.bends
    for i in range(len(b["bend_id"])):
        for key, name in (("s_start_m", "bend_entry"), ("s_end_m", "bend_exit")):
            tc = first_cross(b[key][i])
            if tc is not None:
                events.append({"time_s": tc, "event": name, "arclength_m": float(b[key][i]),
                               "value": float(b["bend_id"][i]),
                               "detail": f"bend {int(b['bend_id'][i])} {b['direction'][i]} "
                                         f"{math.degrees(b['angle_rad'][i]):.1f} deg R={b['radius_m'][i]:.3f} m"})
    wl = cl.welds
    for i in range(len(wl["weld_id"])):
        tc = first_cross(wl["s_m"][i])
        if tc is not None:
            events.append({"time_s": tc, "event": "weld", "arclength_m": float(wl["s_m"][i]),
                           "value": float(wl["weld_id"][i]), "detail": f"IMU point passes weld {int(wl['weld_id'][i])}"})

    # ---- slips (physics rate, wheel's own arclength)
    slip = dist - rolled
    win = max(1, int(round(0.02 / dt)))    # short box filter: slip edges are located to ~ v x 0.01 s
    ker = np.ones(win) / win
    v_true = np.gradient(np.convolve(dist, ker, mode="same"), dt)
    v_slip = np.gradient(np.convolve(slip, ker, mode="same"), dt)
    edge = slice(0, win), slice(len(t) - win, len(t))
    v_slip[edge[0]] = 0.0
    v_slip[edge[1]] = 0.0
    thr = np.maximum(cfg.slip_threshold_mps, cfg.slip_threshold_frac * np.abs(v_true))
    # slip runs; runs that lose less than 2 cm (wheel bounces) do not bridge into a neighbour's interval
    runs = [(a, e) for a, e in _runs(v_slip > thr) if slip[min(e, len(t) - 1)] - slip[a] >= 0.02]
    merged = []
    spans = []
    gap_steps = int(round(0.25 / dt))      # a brief regained grip does not split a slip interval
    for a, e in runs:
        if merged and a - merged[-1][1] <= gap_steps:
            merged[-1][1] = e
        else:
            merged.append([a, e])
    rows = []
    for a, e in merged:
        e = min(e, len(t) - 1)
        dd = dist[e] - dist[a]
        sd = slip[e] - slip[a]
        if sd < 0.02 or dd <= 0:
            continue
        rows.append((t[a], t[e], s_w[a], s_w[e], sd, 1.0 - (rolled[e] - rolled[a]) / dd, "slip"))
        spans.append((a, e))
    for a, e in _runs(~contact):
        if e - a < max(2, int(round(0.01 / dt))):
            continue
        e = min(e, len(t) - 1)
        dd = dist[e] - dist[a]
        # a wheel that lost contact but ran ahead of its contact path (spun up by a weld bead it bounced
        # off) over-read: labelled as such, so 'liftoff' (and 'slip') rows never hold an over-read
        ahead = (cfg.overread_labels and cfg.odo_label_tol_m > 0
                 and np.max(slip[a] - slip[a: e + 1]) > cfg.odo_label_tol_m)
        rows.append((t[a], t[e], s_w[a], s_w[e], slip[e] - slip[a],
                     (1.0 - (rolled[e] - rolled[a]) / dd) if dd > 1e-6 else 0.0, "overread" if ahead else "liftoff"))
        spans.append((a, e))
    # drift cover: every other change of (rolled - contact path) beyond odo_label_tol_m is labelled, as
    # 'overread' where the wheel rolled more than its contact travelled (facet tilt, bead bounces) and as
    # 'slip' where it rolled less (creep below the slip-speed threshold, side scrub in bends)
    if cfg.odo_label_tol_m > 0:
        free = np.ones(len(t), bool)
        for a, e in spans:
            free[a + 1: e + 1] = False
        err = rolled - dist
        back = int(math.ceil(1.0 / (cfg.sensor_rate_hz * dt))) + 1      # one output sample before the end
        settle = max(1, int(round(0.1 / dt)))
        taken = {float(x[0]) for x in rows} | {float(x[1]) for x in rows}
        for a, e in _drift_cover(err, free, cfg.odo_label_tol_m, back, settle):
            if e <= a:
                continue
            dd = dist[e] - dist[a]
            de = err[e] - err[a]
            # 'slip' only where the wheel never ran ahead of its contact by more than the tolerance
            kind = "overread" if np.max(err[a: e + 1] - err[a]) > cfg.odo_label_tol_m else "slip"
            if kind == "overread" and not cfg.overread_labels:
                continue
            # a start / end on another label's start / end time moves 1 us later: each label keeps its own
            # events (events_table would separate equal times by 1 us and break the label-event match)
            t0 = float(t[a]) + (1e-6 if float(t[a]) in taken else 0.0)
            t1 = float(t[e]) + (1e-6 if float(t[e]) in taken else 0.0)
            taken |= {t0, t1}
            rows.append((t0, t1, s_w[a], s_w[e], -de,
                         (1.0 - (rolled[e] - rolled[a]) / dd) if abs(dd) > 1e-6 else 0.0, kind))
    rows.sort(key=lambda x: x[0])
    for j in range(1, len(rows)):          # the slips table needs strictly increasing start times
        if rows[j][0] <= rows[j - 1][0]:
            rows[j] = (rows[j - 1][0] + 1e-6,) + rows[j][1:]
    slips = {"slip_id": np.arange(len(rows), dtype=np.int64),
             "t_start_s": np.array([x[0] for x in rows], float), "t_end_s": np.array([x[1] for x in rows], float),
             "s_start_m": np.array([x[2] for x in rows], float), "s_end_m": np.array([x[3] for x in rows], float),
             "slip_distance_m": np.array([x[4] for x in rows], float), "slip_ratio": np.array([x[5] for x in rows], float),
             "kind": np.array([x[6] for x in rows], dtype=object)}
    for i, x in enumerate(rows):
        events.append({"time_s": float(x[0]), "event": f"{x[6]}_start", "arclength_m": float(x[2]),
                       "value": float(x[5]), "detail": f"{x[6]} {i}: wheel contact at s={x[2]:.2f} m"})
        events.append({"time_s": float(x[1]), "event": f"{x[6]}_end", "arclength_m": float(x[3]),
                       "value": float(x[4]), "detail": f"{x[6]} {i}: slip distance {x[4]:.3f} m"})
    diag = {"t_phys": t, "dist_phys": dist, "rolled_phys": rolled, "s_wheel_phys": s_w, "gap_phys": gap,
            "contact_phys": contact, "weld_crossings": crossings, "weld_fine": fine,
            "truth_hf": None if hf is None else hf_table(hf),
            "added_disp_b": disp, "added_rot_b": rot}
    return truth, events, slips, diag


def hf_table(hf) -> dict:
    """navcore 'truth_hf' table of a ``weldshock.HighBand``. The values are rounded to float32 here (the
    file stores them so: 2000 Hz x 6 columns is 5x the truth's rows; float32 keeps 1e-7 of a 20 m/s^2 shock),
    so logs made from this table in memory and from the file are the same bit for bit."""
    out = {"time_s": np.arange(len(hf.f)) / hf.rate_hz}
    r32 = lambda x: np.asarray(x, dtype=np.float32).astype(np.float64)   # noqa: E731
    for i, a in enumerate("xyz"):
        out[f"omega_hf_{a}_radps"] = r32(hf.omega[:, i])
    for i, a in enumerate("xyz"):
        out[f"f_hf_{a}_mps2"] = r32(hf.f[:, i])
    return out


def events_table(events: list[dict]) -> dict:
    """Sort events by time; equal times are separated by 1 us so the table's time is strictly increasing."""
    ev = sorted(events, key=lambda e: (e["time_s"], e["event"]))
    ts = []
    for e in ev:
        tt = float(e["time_s"])
        if ts and tt <= ts[-1]:
            tt = ts[-1] + 1e-6
        ts.append(tt)
    return {"time_s": np.array(ts, float), "event": np.array([e["event"] for e in ev], dtype=object),
            "arclength_m": np.array([float(e["arclength_m"]) for e in ev], float),
            "value": np.array([float(e["value"]) for e in ev], float),
            "detail": np.array([str(e["detail"]) for e in ev], dtype=object)}
