"""The pybullet world of one twin: an isolated DIRECT client, the pipe as a sliding window of static
concave mesh sections (per-section friction), the pig, the drive, and the stepping loop.

What is stepped and what collides (the cost model, see benchmarks/bench_twin.py):
* only the pipe sections within [s - window_behind_m, s + window_ahead_m] of the pig are loaded
  (loaded ahead, removed behind), so the broadphase/BVH work and memory do not grow with the
  pipeline length;
* the pig collides with the wall through three spheres only (two cups, the odometer wheel); the body
  tube has no collision shape (its bend clearance is checked geometrically before the run);
* of each sphere's (up to four) manifold points within the 2 mm contact breaking threshold, only those
  within ``contact_processing_threshold_m`` (0.4 mm) of the wall reach the contact solver: a cup with its
  3 mm radial play keeps points on the facets up to ~70 deg around its contact, 0.06 / 0.23 / 0.51 / 0.88 mm
  away for the facets 1 / 2 / 3 / 4 steps (11.25 deg each) away; a speculative point d away acts only if it
  would close within the step (approach faster than d / dt = 0.2 m/s at 0.4 mm), which the bore facets never
  do: the run is bit-identical to solving every point (yang2012-track-v1 at 1 m/s, 204,000 steps) at ~0.78x
  the pybullet step. The 2 mm weld beads' edge closes at ~0.16 v per step (0.65 mm at 2 m/s): above ~1.2 m/s
  the bead contact is solved one step later, a change of the same size as a 1e-9 rad change of the launch
  roll (README, issue 19 notes); ``twin.contact_processing_threshold_m: 0`` solves every point;
* per physics step the Python side makes seven pybullet calls (pose, velocity, joint states, drive
  force, joint torques, roll torque, step; positional arguments) and appends one row to a flat list that
  becomes a float64 block every 8192 steps; the arclength monitor (pure-float centreline queries) runs
  every ``monitor_every_s``. The drive target on an arclength-basis profile is re-evaluated only when
  the monitored arclength changes (it is a function of that arclength alone); Python's cyclic garbage
  collector is paused for the loop. Measured split (benchmarks/bench_twin.py, yang2012-track-v1 at 1 m/s,
  2026-12-21): ~81 % of the loop is pybullet's ``stepSimulation``; of a step, ~30 % is solver iterations 2..30
  (17.7 used on average: on the north-south straights the solver meets its 1e-7 residual in ~9, in the bends
  it runs to the 30-iteration cap in most steps with the residual stuck near 6e-7), the rest collision of the
  three spheres against the bore triangles, the multibody dynamics and the first solver sweep; ~19 % is the
  Python side (the seven pybullet calls ~7.5 us, the arithmetic and the record ~10 us). Tried and measured,
  no gain: the bore triangles in per-piece axis-aligned frames (tighter BVH boxes), articulated warm starting
  of the contact solver; 20 iterations or pybullet's friction pyramid (``twin.cone_friction = 0``) are
  cheaper but change the run (``bench_twin.py --variants``). perf samples of the loop (yang2012-track-v1 at
  1 m/s, first 150 s, 2026-12-24): collision (sphere-triangle tests, BVH walk, manifolds, the per-triangle
  collision-algorithm pool) ~33 %, multibody dynamics ~20 %, contact solver ~16 %, libm inside Bullet ~6 %,
  the Python interpreter and the numpy record blocks ~12 %, pybullet's API and state requests ~3 %.

The drive is a differential-pressure model: the force of the product on the pig's cups, along the
pig axis, ``F = clip(Kp (v_cmd - v) + I, 0, F_max) (1 + noise)`` with ``dI/dt = Ki (v_cmd - v)``
(the flow adapts pressure to keep the commanded speed). With ``creep`` the force is a compressible
gas column only (``dF/dt = k_gas (v_cmd - v)``) and the cups have an extra breakaway (static)
friction: the pig sticks until the gas force exceeds it, lurches, the gas expands, and it sticks
again (stick-slip "creeping").
"""
from __future__ import annotations

import math
import os
import tempfile
from bisect import bisect_left, bisect_right
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from navcore.errors import InputError
from navcore.seeds import stream

from .config import DriveConfig, TwinConfig
from .pig import PigConfig, cup_diameter, generate_urdf

# raw record columns: one row per physics step k: the state at t = k dt and the drive applied over [t, t + dt]
RAW_COLUMNS = ("t", "px", "py", "pz", "qx", "qy", "qz", "qw", "q_arm", "q_wheel", "q_b1", "q_b2",
               "qd_wheel", "force_n", "v_cmd", "v_fwd", "vx", "vy", "vz", "wx", "wy", "wz")
# (px..qw: base CoM pose; vx..wz: base CoM linear and angular velocity, world frame, from pybullet)
_RC = {n: i for i, n in enumerate(RAW_COLUMNS)}


def clean_stale_tmp(tmpdir: str | None = None) -> int:
    """Remove ``$TMPDIR/pigtwin_<pid>_*`` folders whose process no longer exists; returns how many."""
    import shutil

    base = Path(tmpdir or tempfile.gettempdir())
    n = 0
    for d in base.glob("pigtwin_*_*"):
        try:
            pid = int(d.name.split("_")[1])
        except (IndexError, ValueError):
            continue
        if pid == os.getpid():
            continue
        try:
            os.kill(pid, 0)
            continue                      # alive (or not ours to judge)
        except ProcessLookupError:
            pass
        except PermissionError:
            continue
        shutil.rmtree(d, ignore_errors=True)
        n += 1
    return n


def sections_in_window(s0s, s1s, lo, hi, ordered=None) -> set[int]:
    """Indices i of the sections with s1s[i] >= lo and s0s[i] <= hi. Sections ordered along the line (both
    ends non-decreasing, ``ordered``; checked when None) are found by bisection, the same set as the scan
    (tests/test_twin_speed.py); the scan over a 10 km line's 251 sections was ~1.5 us per physics step."""
    if ordered is None:
        ordered = all(a <= b for a, b in zip(s0s, s0s[1:])) and all(a <= b for a, b in zip(s1s, s1s[1:]))
    if ordered:
        a = bisect_left(s1s, lo)
        return set(range(a, max(a, bisect_right(s0s, hi))))
    return {i for i, (a, b) in enumerate(zip(s0s, s1s)) if b >= lo and a <= hi}


@dataclass(frozen=True)
class Section:
    s0: float
    s1: float
    friction: float
    obj: Path
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)   # world position of the OBJ's local origin


@dataclass
class RunResult:
    raw: np.ndarray                       # (N, len(RAW_COLUMNS)) physics-rate record
    status: str                           # 'end' | 'stuck' | 'left_bore' | 'max_time'
    events: list[dict] = field(default_factory=list)   # twin events (stuck, left_bore, stop, ...)
    s_track: np.ndarray | None = None     # (M, 2) [t, s] of the monitor (arclength hints)
    wall_s: float = 0.0
    steps: int = 0
    info: dict = field(default_factory=dict)

    def col(self, name):
        return self.raw[:, _RC[name]]


class _Profile:
    """Piecewise-linear speed profile (clamped at the ends); pure Python: it is called every step."""

    def __init__(self, drive: DriveConfig):
        self.x = [float(a) for a, _ in drive.profile]
        self.v = [float(b) for _, b in drive.profile]
        self.basis = drive.basis

    def __call__(self, t, s):
        x = t if self.basis == "t" else s
        xs, vs = self.x, self.v
        if x <= xs[0]:
            return vs[0]
        if x >= xs[-1]:
            return vs[-1]
        i = bisect_right(xs, x)
        f = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
        return vs[i - 1] + f * (vs[i] - vs[i - 1])


class Twin:
    """One pybullet twin (own DIRECT client). Use ``run()`` once, then ``close()``."""

    def __init__(self, cl, sections: list[Section], pig: PigConfig, twin: TwinConfig, drive: DriveConfig,
                 seed: int, bore_inscribed_m: float, urdf_path: Path | None = None):
        from twin.pybullet_import import import_pybullet

        p = import_pybullet()
        self.p, self.cl, self.sections = p, cl, sections
        self.pig, self.cfg, self.drive, self.seed = pig, twin, drive, int(seed)
        self.bore_in = float(bore_inscribed_m)
        self.r_bore = 0.5 * self.bore_in
        self.c = p.connect(p.DIRECT)
        c = self.c
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.80665, physicsClientId=c)   # flat world; the IMU model applies normal gravity
        p.setPhysicsEngineParameter(fixedTimeStep=twin.physics_dt_s, numSolverIterations=twin.solver_iterations,
                                    numSubSteps=0, deterministicOverlappingPairs=1, enableConeFriction=int(twin.cone_friction),
                                    contactBreakingThreshold=twin.contact_breaking_threshold_m, physicsClientId=c)
        # measured (odometer wheel vs its true contact path on straights, bends-v1): at 1/240 s with 10 solver
        # iterations the rolling sphere wheel over-runs by 1.3-2 % at 3 m/s (pyramid friction) or by 2-8 % on
        # some headings at 1 m/s (cone friction); cone + 30 iterations at 1/240 s still reads -1.6 %..+1.1 % on
        # the 45 / 67.5 deg headings; 1/500 s + 30 iterations + 2 mm contact breaking threshold reads
        # -1.0 %..+0.3 % on all of them at ~66 us CPU per step (the default 0.02 m threshold puts the whole
        # ring of triangles around each near-bore cup into its manifold: ~2x the step cost)
        self._loaded: dict[int, tuple[int, int]] = {}   # section index -> (body, shape)
        self._s0s = [sec.s0 for sec in sections]
        self._s1s = [sec.s1 for sec in sections]
        self._sorted = all(a <= b for a, b in zip(self._s0s, self._s0s[1:])) and all(
            a <= b for a, b in zip(self._s1s, self._s1s[1:]))        # bisection in sections_in_window
        self.n_loaded = self.max_loaded = 0
        self._tmp = None
        if urdf_path is None:
            clean_stale_tmp()             # folders of killed runs (SIGKILL cannot be caught)
            self._tmp = tempfile.TemporaryDirectory(prefix=f"pigtwin_{os.getpid()}_")
            urdf_path = Path(self._tmp.name) / "pig.urdf"
            urdf_path.write_text(generate_urdf(pig, self.bore_in))
        self.rng = stream(self.seed, "twin")
        try:
            self._place_pig(urdf_path)
        finally:
            if self._tmp is not None:     # pybullet has parsed the URDF: nothing stays in $TMPDIR
                self._tmp.cleanup()
                self._tmp = None

    # ------------------------------------------------------------------ setup
    def _place_pig(self, urdf_path):
        p, c, cfg, pig = self.p, self.c, self.cfg, self.pig
        s0 = cfg.start_s_m
        F = self.cl.frame(s0)[0]          # columns t, l, u
        roll0 = cfg.initial_roll_rad + (float(self.rng.normal(0.0, cfg.initial_roll_sigma_rad))
                                        if cfg.initial_roll_sigma_rad > 0 else 0.0)
        cr, sr = math.cos(roll0), math.sin(roll0)
        Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        C = F @ Rx
        from navcore.rotations import quat_from_dcm

        q = quat_from_dcm(C)
        # cups rest on the wall: shift the axis by the cup gap along gravity projected on the cross-section
        g = np.array([0.0, 0.0, -1.0])
        gp = g - F[:, 0] * (F[:, 0] @ g)
        n = np.linalg.norm(gp)
        gap = self.r_bore - 0.5 * cup_diameter(pig, self.bore_in)
        origin = self.cl.position(s0)[0] + (gp / n * gap if n > 1e-6 else 0.0)
        self.update_window(s0)
        self.body = p.loadURDF(str(urdf_path), origin.tolist(), q.tolist(),
                               flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        nj = p.getNumJoints(self.body, physicsClientId=c)
        names = [p.getJointInfo(self.body, j, physicsClientId=c)[1].decode() for j in range(nj)]
        if names != ["arm", "wheel", "pendulum_b1", "pendulum_b2"]:
            raise InputError(f"pig URDF {urdf_path} has joints {names}, expected arm, wheel, pendulum_b1, pendulum_b2")
        b = self.body
        # separate calls: a link call containing a base-only keyword is dropped silently
        p.changeDynamics(b, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        p.changeDynamics(b, -1, maxJointVelocity=10000.0, physicsClientId=c)
        p.changeDynamics(b, -1, lateralFriction=pig.cup_friction, rollingFriction=0.0, spinningFriction=0.0,
                         physicsClientId=c)
        p.changeDynamics(b, 1, lateralFriction=pig.wheel_friction, rollingFriction=0.0, spinningFriction=0.0,
                         physicsClientId=c)
        for j in range(nj):
            p.changeDynamics(b, j, jointDamping=0.0, physicsClientId=c)
        got = (p.getDynamicsInfo(b, -1, physicsClientId=c)[1], p.getDynamicsInfo(b, 1, physicsClientId=c)[1])
        if abs(got[0] - pig.cup_friction) > 1e-6 or abs(got[1] - pig.wheel_friction) > 1e-6:
            raise RuntimeError(f"pybullet did not take the pig friction: {got}")
        p.setJointMotorControlArray(b, list(range(nj)), p.VELOCITY_CONTROL, forces=[0.0] * nj, physicsClientId=c)
        # encoder + bearing drag: a Coulomb friction torque applied explicitly each step
        # (-drag tanh(w / 0.5 rad/s)); a velocity motor as friction made the wheel over-run on some straights
        self.imu_from_com = np.array(pig.imu_offset_m) + np.array([0.0, 0.0, pig.ballast_offset_m])

    def update_window(self, s):
        """Load the sections overlapping [s - behind, s + ahead], remove the others."""
        p, c, cfg = self.p, self.c, self.cfg
        lo, hi = s - cfg.window_behind_m, s + cfg.window_ahead_m
        want = sections_in_window(self._s0s, self._s1s, lo, hi, self._sorted)
        if want == self._loaded.keys():
            return
        for i in list(self._loaded):
            if i not in want:
                body, shape = self._loaded.pop(i)
                # (pybullet 3.2.7 refuses removeCollisionShape of a mesh once used by a body, even after
                # removeBody; the few-MB BVH of a passed section is left allocated)
                p.removeBody(body, physicsClientId=c)
        for i in sorted(want - set(self._loaded)):
            sec = self.sections[i]
            shape = p.createCollisionShape(p.GEOM_MESH, fileName=str(sec.obj), flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                                           physicsClientId=c)
            if shape < 0:
                raise InputError("pybullet could not load the mesh", path=sec.obj)
            body = p.createMultiBody(0, shape, basePosition=list(sec.origin), physicsClientId=c)
            p.changeDynamics(body, -1, lateralFriction=float(sec.friction), rollingFriction=0.0,
                             spinningFriction=0.0, physicsClientId=c)
            if cfg.contact_processing_threshold_m > 0.0:
                # before the first step with this body: a manifold takes the smaller threshold of its two
                # bodies when it is created
                p.changeDynamics(body, -1, contactProcessingThreshold=float(cfg.contact_processing_threshold_m),
                                 physicsClientId=c)
            self._loaded[i] = (body, shape)
        self.n_loaded = len(self._loaded)
        self.max_loaded = max(self.max_loaded, self.n_loaded)

    def close(self):
        try:
            self.p.disconnect(physicsClientId=self.c)
        except Exception:
            pass
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    # ------------------------------------------------------------------ run
    def run(self, progress=None) -> RunResult:
        """Step the twin to the end of the line (or a failure); the physics-rate record and the events.

        Python's cyclic garbage collector is paused for the loop (restored after, also on an error): the
        loop makes no reference cycles; perf put the collector at ~1.5 % of a 60 s run's samples, and an
        in-process A/B over 400 s differed by no more than the host's noise (+-3 %). The trajectory does not
        depend on it (bit-identical)."""
        import gc

        was = gc.isenabled()
        gc.disable()
        try:
            return self._run(progress)
        finally:
            if was:
                gc.enable()

    def _run(self, progress=None) -> RunResult:
        import time as _time

        p, c, b = self.p, self.c, self.body
        cfg, drv, pig, cl = self.cfg, self.drive, self.pig, self.cl
        dt = cfg.physics_dt_s
        prof = _Profile(drv)
        L_end = cl.length_m - cfg.end_margin_m - pig.cup_spacing_m / 2
        mon_every = max(1, int(round(cfg.monitor_every_s / dt)))
        stuck_steps = int(math.ceil(cfg.stuck_timeout_s / dt))
        max_steps = int(cfg.max_time_s / dt) if cfg.max_time_s > 0 else None
        k_stop = max_steps if max_steps is not None else 1 << 62
        k_arm, c_arm, pre = pig.arm_spring_nmprad, pig.arm_damping_nmsprad, pig.arm_preload_nm
        c_pend = pig.pendulum_damping_nmsprad
        creep = drv.creep
        kp = 0.0 if creep else drv.gain_n_per_mps
        ki = drv.creep_gas_stiffness_n_per_m if creep else 2.0 * drv.gain_n_per_mps
        fmax = drv.max_force_n
        bleed = 2.0 * fmax * dt
        breakaway = drv.creep_breakaway_n
        static_s = drv.static_s
        up_step = drv.launch_accel_mps2 * dt      # the slew per step (the same product as inline)
        down_step = drv.decel_mps2 * dt
        k_roll, c_roll = pig.roll_stiffness_nmprad, pig.roll_damping_nmsprad
        roll_on = k_roll > 0.0 or c_roll > 0.0
        stops = [[st, None] for st in drv.stops]   # [Stop, t_started]
        s_basis = prof.basis != "t"               # the target then depends on s only, which changes at monitor steps
        tgt_s, tgt_v = None, 0.0
        tau_noise = 0.2
        a_noise = math.exp(-cfg.monitor_every_s / tau_noise)
        b_noise = drv.pressure_noise_frac * math.sqrt(1 - a_noise * a_noise)
        noise = 0.0
        BLOCK = 8192            # rows per block: a flat Python list, converted to float64 when full
        NCOL = len(RAW_COLUMNS)
        blocks, buf = [], []
        row = 0
        s = cfg.start_s_m
        s_track = [(0.0, s)]
        events: list[dict] = []
        status = "end"
        integ = 0.0
        v_cmd = 0.0
        low_count = 0
        stall_t0 = None
        s_best, t_best = s, 0.0                  # no-progress guard (a pig that oscillates without advancing)
        no_progress_s = max(4.0 * cfg.stuck_timeout_s, 20.0)
        s_idle, t_idle = s, 0.0                  # no-progress guard from t = 0 (whatever is commanded)
        idle_s = cfg.idle_timeout_s
        stuck_latch = creep
        joints = [0, 1, 2, 3]
        tq_joints = [0, 1, 2, 3]
        drag = pig.wheel_bearing_drag_nm
        r_lim = self.r_bore + 0.01
        tanh, atan2, isfinite = math.tanh, math.atan2, math.isfinite
        nearest1 = cl.nearest_s1
        # per physics step: 3 state reads, drive force, joint torques, roll torque, step (positional
        # arguments: pybullet parses keywords ~0.4 us slower per call); the arithmetic is the same
        # expressions in the same order as before, so the trajectory is bit-identical
        getpose, getvel, getjs = p.getBasePositionAndOrientation, p.getBaseVelocity, p.getJointStates
        applyF, setM, step, applyT = p.applyExternalForce, p.setJointMotorControlArray, p.stepSimulation, p.applyExternalTorque
        WF, TQ = p.WORLD_FRAME, p.TORQUE_CONTROL
        # setJointMotorControlArray positionally (bodyUniqueId, jointIndices, controlMode, targetPositions,
        # targetVelocities, forces, positionGains, velocityGains, physicsClientId): in TORQUE_CONTROL pybullet
        # parses the targets and gains but applies only the forces (pybullet.c), and the keyword form cost
        # 0.86 us against 0.49 us per call (measured on this world)
        Z4 = [0.0, 0.0, 0.0, 0.0]
        t0 = _time.perf_counter()
        cpu0 = _time.process_time()
        # pre-roll (not recorded): cups, arm and pendulums settle under gravity, drive off, so that the
        # log starts at rest (the sensors' zero-offset segment); settle_s = 0 starts from the placed pose
        for _ in range(int(round(cfg.settle_s / dt))):
            j0, j1, j2, j3 = getjs(b, joints, c)
            setM(b, tq_joints, TQ, Z4, Z4, [pre - k_arm * j0[0] - c_arm * j0[1], -drag * tanh(2.0 * j1[1]),
                                            -c_pend * j2[1], -c_pend * j3[1]], Z4, Z4, c)
            if roll_on:
                pos, orn = getpose(b, c)
                lin, ang = getvel(b, c)
                x0, x1, x2, x3 = orn
                bx0, bx1, bx2 = 1 - 2 * (x1 * x1 + x2 * x2), 2 * (x0 * x1 + x2 * x3), 2 * (x0 * x2 - x1 * x3)
                roll = atan2(2 * (x1 * x2 + x0 * x3), 1 - 2 * (x0 * x0 + x1 * x1))
                tr = -k_roll * roll - c_roll * (bx0 * ang[0] + bx1 * ang[1] + bx2 * ang[2])
                applyT(b, -1, (tr * bx0, tr * bx1, tr * bx2), WF, c)
            step(c)
        k = 0
        mon_left = mon_every                     # steps to the next monitor (k % mon_every == 0)
        win_left = 5                             # monitors to the next window update (k % (5 mon_every) == 0)
        pos, orn = getpose(b, c)
        force = 0.0
        while True:
            t = k * dt
            lin, ang = getvel(b, c)
            js = getjs(b, joints, c)
            if row == BLOCK:
                blocks.append(np.array(buf, dtype=np.float64).reshape(BLOCK, NCOL))
                buf = []
                row = 0
            j0, j1, j2, j3 = js
            x0, x1, x2, x3 = orn
            # body x axis in world (first column of C_nb)
            bx0, bx1, bx2 = 1 - 2 * (x1 * x1 + x2 * x2), 2 * (x0 * x1 + x2 * x3), 2 * (x0 * x2 - x1 * x3)
            v_fwd = bx0 * lin[0] + bx1 * lin[1] + bx2 * lin[2]
            # ---- commanded speed
            if t < static_s:
                target = 0.0
            else:
                if s_basis:
                    if s != tgt_s:
                        tgt_s, tgt_v = s, prof(t - static_s, s)
                    target = tgt_v
                else:
                    target = prof(t - static_s, s)
                if stops:
                    for st in stops:
                        spec, t_on = st
                        if t_on is None and ((spec.at_t_s is not None and t >= spec.at_t_s) or
                                             (spec.at_s_m is not None and s >= spec.at_s_m)):
                            st[1] = t_on = t
                            events.append({"time_s": t, "event": "stop_commanded", "arclength_m": s,
                                           "value": spec.duration_s,
                                           "detail": f"commanded stop for {spec.duration_s:g} s"})
                        if t_on is not None and t < t_on + spec.duration_s:
                            target = 0.0
            if target > v_cmd:
                v_cmd = min(target, v_cmd + up_step)
            else:
                v_cmd = max(target, v_cmd - down_step)
            if t < static_s:
                force = 0.0
            else:
                # ---- drive force
                e = v_cmd - v_fwd
                integ = min(max(integ + ki * e * dt, 0.0), fmax)
                if v_cmd <= 0.0 and not creep:
                    integ = max(integ - bleed, 0.0)     # flow stopped: pressure bleeds off
                force = min(max(kp * e + integ, 0.0), fmax) * (1.0 + noise)
                if creep:
                    if stuck_latch and force > breakaway:
                        stuck_latch = False
                    elif not stuck_latch and abs(v_fwd) < 0.005:
                        stuck_latch = True
                    if stuck_latch:
                        force = 0.0          # held by static friction (breakaway not reached)
                if force > 0.0:
                    applyF(b, -1, (force * bx0, force * bx1, force * bx2), pos, WF, c)
            # ---- joint torques: arm spring, wheel bearing drag, pendulum damping
            setM(b, tq_joints, TQ, Z4, Z4, [pre - k_arm * j0[0] - c_arm * j0[1], -drag * tanh(2.0 * j1[1]),
                                            -c_pend * j2[1], -c_pend * j3[1]], Z4, Z4, c)
            if roll_on:
                # roll about the body axis relative to gravity (C_nb[2,1], C_nb[2,2])
                roll = atan2(2 * (x1 * x2 + x0 * x3), 1 - 2 * (x0 * x0 + x1 * x1))
                tr = -k_roll * roll - c_roll * (bx0 * ang[0] + bx1 * ang[1] + bx2 * ang[2])
                applyT(b, -1, (tr * bx0, tr * bx1, tr * bx2), WF, c)
            step(c)
            k += 1
            buf += (t, pos[0], pos[1], pos[2], x0, x1, x2, x3, j0[0], j1[0], j2[0], j3[0], j1[1],
                    force, v_cmd, v_fwd, lin[0], lin[1], lin[2], ang[0], ang[1], ang[2])
            row += 1
            pos, orn = getpose(b, c)
            mon_left -= 1
            if mon_left:
                if k >= k_stop:
                    status = "max_time"
                    break
                continue
            # ---- monitor: arclength, window, failures
            mon_left = mon_every
            noise = a_noise * noise + b_noise * float(self.rng.standard_normal())
            tnow = k * dt
            if not (isfinite(pos[0]) and isfinite(pos[1]) and isfinite(pos[2])):
                status = "left_bore"
                events.append({"time_s": tnow, "event": "left_bore", "arclength_m": s, "value": float("nan"),
                               "detail": "numerical failure: non-finite pig state"})
                break
            s = nearest1(pos, s)                 # = float(cl.nearest_s((pos,), s_hint=s)[0]), bit for bit
            s_track.append((tnow, s))
            c0, tg = cl._pt1(s)                  # centreline point and tangent (what position/tangent return)
            dv0, dv1, dv2 = pos[0] - c0[0], pos[1] - c0[1], pos[2] - c0[2]
            along = tg[0] * dv0 + tg[1] * dv1 + tg[2] * dv2
            radial = math.sqrt((dv0 - tg[0] * along) ** 2 + (dv1 - tg[1] * along) ** 2 + (dv2 - tg[2] * along) ** 2)
            if radial > r_lim or abs(along) > 0.5:
                status = "left_bore"
                events.append({"time_s": tnow, "event": "left_bore", "arclength_m": s, "value": radial,
                               "detail": f"pig left the bore: CoM {radial:.3f} m from the centreline "
                                         f"(bore radius {self.r_bore:.3f} m)"})
                break
            win_left -= 1
            if not win_left:
                win_left = 5
                self.update_window(s)
                if progress is not None:
                    progress(s, tnow)
            if s >= L_end:
                status = "end"
                break
            if tnow > static_s and v_cmd > 0.0 and abs(v_fwd) < cfg.stuck_speed_mps:
                if stall_t0 is None:
                    stall_t0 = (tnow, s)
                low_count += mon_every
                if low_count >= stuck_steps:
                    status = "stuck"
                    events.append({"time_s": stall_t0[0], "event": "stuck", "arclength_m": stall_t0[1],
                                   "value": tnow - stall_t0[0], "detail": self._stuck_cause(stall_t0[1], force)})
                    break
            else:
                low_count = 0
                stall_t0 = None
            if s > s_idle + 0.1:
                s_idle, t_idle = s, tnow
            elif idle_s > 0.0 and tnow - t_idle > idle_s:
                status = "stuck"
                events.append({"time_s": t_idle, "event": "stuck", "arclength_m": s_idle, "value": tnow - t_idle,
                               "detail": f"no progress: less than 0.1 m in {idle_s:g} s since t={t_idle:.1f} s "
                                         f"(commanded speed {v_cmd:.3g} m/s; twin.idle_timeout_s); "
                                         + self._stuck_cause(s_idle, force)})
                break
            if s > s_best + 0.1 or v_cmd <= 0.0 or tnow <= static_s:
                s_best, t_best = max(s, s_best), tnow
            elif tnow - t_best > no_progress_s:
                status = "stuck"
                events.append({"time_s": t_best, "event": "stuck", "arclength_m": s_best, "value": tnow - t_best,
                               "detail": "no forward progress (moving without advancing); "
                                         + self._stuck_cause(s_best, force)})
                break
            if k >= k_stop:
                status = "max_time"
                break
        blocks.append(np.array(buf, dtype=np.float64).reshape(row, NCOL))
        raw = np.concatenate(blocks)
        wall = _time.perf_counter() - t0
        cpu = _time.process_time() - cpu0
        return RunResult(raw=raw, status=status, events=events, s_track=np.array(s_track), wall_s=wall, steps=k,
                         info={"physics_dt_s": dt, "sections": len(self.sections), "cpu_s": cpu,
                               "max_sections_loaded": self.max_loaded})

    def _stuck_cause(self, s, force):
        cl = self.cl
        b = cl.bends
        for i in range(len(b["bend_id"])):
            if b["s_start_m"][i] - 1.0 <= s <= b["s_end_m"][i] + 1.0:
                return (f"stopped in/at bend {int(b['bend_id'][i])} (R={b['radius_m'][i]:.3f} m, "
                        f"{b['direction'][i]}); drive force {force:.0f} N")
        w = cl.weld_s()
        if len(w) and np.min(np.abs(w - s)) < self.pig.cup_spacing_m:
            return f"stopped at a weld bead; drive force {force:.0f} N"
        cap = " (drive force at its cap)" if force >= 0.99 * self.drive.max_force_n else ""
        return f"no progress; drive force {force:.0f} N{cap}"
