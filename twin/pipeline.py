"""Pipeline geometry: YAML centreline spec -> exact centreline, geodetic mapping, labels.

No pybullet here (scoring code uses the geometry without the simulator); the mesh, URDF and
asset build live in ``twin.pipeline_mesh``.

Public API
----------
    spec = load_spec(path) -> PipelineSpec            (strict; raises navcore.errors.InputError)
    spec = parse_spec(mapping, source="<memory>")      (same, from an already-loaded dict)
    cl = Centreline(spec);  cl.length_m
    cl.position(s) -> (N,3) world ENU [m]      cl.tangent(s) -> (N,3) unit
    cl.curvature(s) -> (N,) [1/m]              cl.frame(s) -> (N,3,3) columns [t, l, u]
    cl.heading_pitch(s) -> (heading_rad in [0,2pi), pitch_rad)
    cl.geodetic(s) -> (lat_rad, lon_rad, h_m)
    cl.nearest_s(points, s_hint=None) -> (N,) arclength of the nearest centreline point
    cl.world_to_geodetic(points, s_hint=None) -> (lat_rad, lon_rad, h_m)
    cl.bends / cl.welds / cl.friction_zones -> dict of columns in the navcore schema tables
        'bends', 'welds', 'friction_zones';  cl.centreline_table(s=None) -> 'centreline' table
    cl.friction_at(s) -> wall friction coefficient (pybullet lateralFriction of the pipe there)
    cl.section_bounds() -> list of (s0, s1, friction): the mesh sections
    cl.stations() -> adaptive sample arclengths (segment ends exact, dense in bends)
    build_pipeline(spec_path, out_dir) -> manifest dict      (in twin.pipeline_mesh, re-exported)
    pipeline_assets(name) -> Path of a built reference pipeline (twin.pipeline_mesh, re-exported)

Arclength arguments may be scalars or arrays; outputs are always arrays with a leading N axis.
Outside [0, L] the centreline is extended along the end tangents (curvature 0).

Geometry in the flat world (pybullet world = launch ENU, origin at s = 0)
-------------------------------------------------------------------------
The centreline is a chain of straights and circular arcs. Each segment starts with a frame
F0 = [t0, l0, u0] (unit tangent, left normal, up normal; right-handed, u = t x l). At launch the
frame is roll-free: t0 from (heading, pitch), l0 horizontal (= z x t0 normalised), u0 = t0 x l0,
i.e. F0 = navcore.rotations.dcm_from_euler(0, pitch, heading).
- straight of length L: p(s) = p0 + s t0, frame constant.
- bend of angle A, radius R, plane roll phi (left = 0, up = +pi/2, right = pi, down = -pi/2): the
  bend direction is d = cos(phi) l0 + sin(phi) u0 and the frame rotates rigidly about the fixed
  axis k = t0 x d by a = s/R:  p(s) = p0 + R sin(a) t0 + R (1 - cos a) d,
  t(s) = cos(a) t0 + sin(a) d.  A rigid rotation about the binormal of a planar arc is exactly the
  parallel-transported (rotation-minimising) frame, so the frame is the RMF of the whole curve,
  composed in closed form segment by segment (no integration, no drift).
Consequences: "left/right" bend the pipe horizontally and "up/down" vertically whenever l is
horizontal, which holds from launch through any sequence of vertical-plane (up/down) bends and
horizontal (left/right) bends made while the pipe is level. A bend in a tilted plane, or a
left/right bend on a sloped pipe, gives the transported frame a (small) roll relative to the
local horizontal; that roll is real geometry of the parallel-transported frame and is reported
as ``Centreline.max_frame_roll_rad``. A roll-free frame is always available as
dcm_from_euler(0, pitch, heading) from ``heading_pitch`` (undefined for vertical tangents, where
the heading returned is atan2(0, 0) = 0; the RMF itself is fine for vertical risers).

Geodetic mapping (docs/conventions.md, "the pipe follows the ground"): per segment the ODE
dlat/ds = t_n/(M+h), dlon/ds = t_e/((N+h) cos lat), dh/ds = t_u (t = the flat-world tangent, i.e.
heading/grade applied in the local ENU frame) is integrated with DOP853 (rtol 1e-12, atol 1e-14
rad / 1e-9 m) with dense output, so geodetic(s) is available anywhere. A flat-world point p maps
through its nearest station s*: geo(s*) (+) (p - c(s*)) in the local ENU frame at geo(s*).
Properties of this mapping worth knowing (asserted in tests/test_pipeline.py): a straight keeps its
heading, so on the ellipsoid it is a rhumb line, not the tangent-plane chord: over a level line of
length d at heading psi the two differ laterally by d^2 sin(psi) tan(lat) / (2 N) (3.5 cm per km at
psi = 30 deg, lat 41.7 deg) and vertically by d^2 / (2 R_psi) (the chord leaves the ground); and a
loop that closes in the flat world closes on the ellipsoid only to meridian-convergence order (the
398 m track: 1.45 mm east-west). Lengths, headings, grades and heights are exact.

Spec format: see pipelines/README.md.
"""
from __future__ import annotations

import bisect
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from navcore import geodesy
from navcore.errors import InputError

GENERATOR_VERSION = "pigtwin.pipeline/2"

# input limits (README "Input limits"): what the mesh build and the twin handle in bounded time/memory
MAX_LENGTH_M = 100_000.0          # 100 km of pipe (10 km builds in ~2.5 s, 28 MB of assets)
MAX_SEGMENTS = 10_000
MIN_INNER_DIAMETER_M = 0.02
MAX_INNER_DIAMETER_M = 3.0
MAX_WELDS = 1_000_000
MAX_RINGS = 2_000_000             # length / mesh.max_spacing_m on straights

DIRECTIONS = {"left": 0.0, "up": 0.5 * math.pi, "right": math.pi, "down": -0.5 * math.pi}


# ============================================================================ spec dataclasses
@dataclass(frozen=True)
class Launch:
    lat_rad: float
    lon_rad: float
    h_m: float
    heading_rad: float
    pitch_rad: float = 0.0


@dataclass(frozen=True)
class Segment:
    kind: str                 # 'straight' | 'bend'
    length_m: float           # arclength (bends: radius * angle)
    angle_rad: float = 0.0
    radius_m: float = 0.0
    plane_roll_rad: float = 0.0
    direction: str = ""       # left/right/up/down/roll ('' for straights)


@dataclass(frozen=True)
class Welds:
    spacing_m: float
    bead_height_m: float
    offset_m: float           # arclength of the first weld
    width_m: float = 0.02     # axial width of the bead band in the mesh
    dogleg_sigma_deg: float = 0.0   # per-weld random angular misalignment (sigma of each of two components)
    dogleg_seed: int = 0            # the pipeline's own seed for the doglegs (stream 'pipeline.dogleg')


@dataclass(frozen=True)
class FrictionZone:
    start_m: float
    length_m: float
    friction: float


@dataclass(frozen=True)
class MeshParams:
    ring_vertices: int = 32           # polygon sides (multiple of 4: flats at bottom/top/left/right)
    max_spacing_m: float = 1.0        # ring spacing on straights
    max_bend_step_rad: float = math.radians(2.0)
    chord_tol_m: float = 0.0005       # max chord sag of the bore between rings in bends
    chunk_m: float = 50.0             # maximum section length (straights are chunked)
    max_links: int = 100              # pybullet links in the URDF (sections share links beyond)


@dataclass(frozen=True)
class PipelineSpec:
    name: str
    inner_diameter_m: float
    launch: Launch
    segments: tuple[Segment, ...]
    welds: Welds | None = None
    friction_zones: tuple[FrictionZone, ...] = ()
    wall_friction: float = 1.0
    mesh: MeshParams = field(default_factory=MeshParams)
    description: str = ""
    source: str = "<memory>"          # file it was read from
    spec_sha256: str = ""             # sha256 of the file bytes ('' for in-memory specs)

    @property
    def length_m(self) -> float:
        return float(sum(sg.length_m for sg in self.segments))


# ============================================================================ strict parsing
class _Reader:
    """Strict access to a YAML mapping with key-path error messages."""

    def __init__(self, source, data, path: str, known: tuple[str, ...]):
        self.source, self.path = source, path
        if not isinstance(data, Mapping):
            raise InputError(f"expected a mapping, got {type(data).__name__}", path=source, field=path or "<top>")
        self.data = dict(data)
        self.used: set[str] = set()
        for k in self.data:
            if k not in known:
                raise self.err(str(k), f"unknown key (allowed: {', '.join(known)})")

    def _p(self, key):
        return f"{self.path}.{key}" if self.path else key

    def err(self, key, msg):
        return InputError(msg, path=self.source, field=self._p(key))

    def has(self, key):
        return key in self.data

    def raw(self, key, default=KeyError):
        self.used.add(key)
        if key not in self.data:
            if default is KeyError:
                raise self.err(key, "missing required key")
            return default
        return self.data[key]

    def num(self, key, default=KeyError, *, gt=None, ge=None, le=None, lt=None) -> float:
        v = self.raw(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.err(key, f"expected a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.err(key, f"expected a finite number, got {v!r}")
        if gt is not None and not v > gt:
            raise self.err(key, f"must be > {gt:g}, got {v:g}")
        if ge is not None and not v >= ge:
            raise self.err(key, f"must be >= {ge:g}, got {v:g}")
        if lt is not None and not v < lt:
            raise self.err(key, f"must be < {lt:g}, got {v:g}")
        if le is not None and not v <= le:
            raise self.err(key, f"must be <= {le:g}, got {v:g}")
        return v

    def integer(self, key, default=KeyError, *, ge=None) -> int:
        v = self.raw(key, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(key, f"expected an integer, got {v!r}")
        if ge is not None and v < ge:
            raise self.err(key, f"must be >= {ge}, got {v}")
        return int(v)

    def string(self, key, default=KeyError) -> str:
        v = self.raw(key, default)
        if not isinstance(v, str):
            raise self.err(key, f"expected a string, got {v!r}")
        return v

    def sub(self, key, known, default=KeyError):
        v = self.raw(key, default)
        if v is None and default is not KeyError:
            return None
        return _Reader(self.source, v, self._p(key), known)

    def seq(self, key, default=KeyError) -> list:
        v = self.raw(key, default)
        if v is None and default is not KeyError:
            return []
        if not isinstance(v, list):
            raise self.err(key, f"expected a list, got {type(v).__name__}")
        return v

    def done(self):
        extra = [k for k in self.data if k not in self.used]
        if extra:
            raise self.err(str(extra[0]), "key not allowed here")


_TOP_KEYS = ("name", "description", "inner_diameter_m", "wall_friction", "launch", "segments", "welds",
             "friction_zones", "mesh")
_LAUNCH_KEYS = ("lat_deg", "lon_deg", "h_m", "heading_deg", "pitch_deg")
_STRAIGHT_KEYS = ("type", "length_m")
_BEND_KEYS = ("type", "angle_deg", "radius_m", "radius_D", "direction", "plane_roll_deg")
_WELD_KEYS = ("spacing_m", "bead_height_m", "offset_m", "width_m", "dogleg_sigma_deg", "dogleg_seed")
_ZONE_KEYS = ("start_m", "length_m", "friction")
_MESH_KEYS = ("ring_vertices", "max_spacing_m", "max_bend_step_deg", "chord_tol_m", "chunk_m", "max_links")


def _parse_segment(source, item, i, id_m) -> Segment:
    path = f"segments[{i}]"
    kind = item.get("type") if isinstance(item, Mapping) else None
    r = _Reader(source, item, path, _STRAIGHT_KEYS if kind == "straight" else _BEND_KEYS if kind == "bend"
                else tuple(dict.fromkeys(_STRAIGHT_KEYS + _BEND_KEYS)))
    kind = r.string("type")
    if kind == "straight":
        length = r.num("length_m", gt=0.0)
        r.done()
        return Segment("straight", length)
    if kind != "bend":
        raise r.err("type", f"expected 'straight' or 'bend', got {kind!r}")
    angle = math.radians(r.num("angle_deg", gt=0.0, le=180.0))
    if r.has("radius_m") and r.has("radius_D"):
        raise r.err("radius_D", "give either radius_m or radius_D, not both")
    if r.has("radius_m"):
        key, radius = "radius_m", r.num("radius_m", gt=0.0)
    elif r.has("radius_D"):
        key, radius = "radius_D", r.num("radius_D", gt=0.0) * id_m
    else:
        raise r.err("radius_m", "missing required key (radius_m or radius_D)")
    if not radius > 0.5 * id_m:
        raise r.err(key, f"bend radius {radius:g} m must exceed ID/2 = {0.5 * id_m:g} m")
    if r.has("direction") and r.has("plane_roll_deg"):
        raise r.err("plane_roll_deg", "give either direction or plane_roll_deg, not both")
    if r.has("direction"):
        direction = r.string("direction")
        if direction not in DIRECTIONS:
            raise r.err("direction", f"expected one of left/right/up/down, got {direction!r}")
        roll = DIRECTIONS[direction]
    elif r.has("plane_roll_deg"):
        roll = math.radians(r.num("plane_roll_deg", ge=-360.0, le=360.0))
        roll = math.atan2(math.sin(roll), math.cos(roll))
        direction = "roll"
    else:
        raise r.err("direction", "missing required key (direction or plane_roll_deg)")
    r.done()
    return Segment("bend", radius * angle, angle, radius, roll, direction)


def parse_spec(data, source="<memory>", spec_sha256="") -> PipelineSpec:
    """Validate a spec mapping (as loaded from YAML) into a frozen PipelineSpec."""
    top = _Reader(source, data, "", _TOP_KEYS)
    name = top.string("name")
    description = top.string("description", "")
    id_m = top.num("inner_diameter_m", ge=MIN_INNER_DIAMETER_M, le=MAX_INNER_DIAMETER_M)
    wall_mu = top.num("wall_friction", 1.0, ge=0.0)

    lr = top.sub("launch", _LAUNCH_KEYS)
    launch = Launch(math.radians(lr.num("lat_deg", ge=-89.0, le=89.0)), math.radians(lr.num("lon_deg", ge=-180.0, le=360.0)),
                    lr.num("h_m", ge=-1.0e4, le=1.0e5), math.radians(lr.num("heading_deg", ge=-360.0, le=360.0)),
                    math.radians(lr.num("pitch_deg", 0.0, ge=-90.0, le=90.0)))
    lr.done()

    items = top.seq("segments")
    if not items:
        raise top.err("segments", "need at least one segment")
    if len(items) > MAX_SEGMENTS:
        raise top.err("segments", f"{len(items)} segments, more than the limit of {MAX_SEGMENTS}")
    segs = []
    length = 0.0
    for i, it in enumerate(items):
        sg = _parse_segment(source, it, i, id_m)
        length += sg.length_m
        if length > MAX_LENGTH_M:
            raise InputError(f"the pipeline reaches {length:g} m here, more than the limit of {MAX_LENGTH_M:g} m",
                             path=source, field=f"segments[{i}]")
        segs.append(sg)
    segs = tuple(segs)

    welds = None
    wr = top.sub("welds", _WELD_KEYS, None)
    if wr is not None:
        spacing = wr.num("spacing_m", gt=0.0)
        bead = wr.num("bead_height_m", ge=0.0, lt=0.25 * id_m)
        offset = wr.num("offset_m", spacing, ge=0.0)
        width = wr.num("width_m", 0.02, gt=0.0, le=1.0)
        dsig = wr.num("dogleg_sigma_deg", 0.0, ge=0.0, le=5.0)
        dseed = wr.num("dogleg_seed", 0.0, ge=0.0)
        if dseed != int(dseed) or dseed >= 2 ** 63:
            raise wr.err("dogleg_seed", f"must be an integer in [0, 2**63), got {dseed:g}")
        wr.done()
        if length / spacing > MAX_WELDS:
            raise wr.err("spacing_m", f"{length / spacing:.3g} welds over {length:g} m, more than the limit of {MAX_WELDS}")
        welds = Welds(spacing, bead, offset, width, dsig, int(dseed))
        if dsig > 0:
            segs = _insert_doglegs(segs, welds, length)

    zones = []
    for i, it in enumerate(top.seq("friction_zones", None)):
        zr = _Reader(source, it, f"friction_zones[{i}]", _ZONE_KEYS)
        z = FrictionZone(zr.num("start_m", ge=0.0), zr.num("length_m", gt=0.0), zr.num("friction", ge=0.0))
        zr.done()
        if z.start_m + z.length_m > length + 1e-9:
            raise zr.err("length_m", f"zone ends at {z.start_m + z.length_m:g} m, beyond the pipe end {length:g} m")
        if zones and z.start_m < zones[-1].start_m + zones[-1].length_m:
            raise zr.err("start_m", "zones must be in increasing order and must not overlap")
        zones.append(z)

    mesh = MeshParams()
    mr = top.sub("mesh", _MESH_KEYS, None)
    if mr is not None:
        mesh = MeshParams(mr.integer("ring_vertices", mesh.ring_vertices, ge=8),
                          mr.num("max_spacing_m", mesh.max_spacing_m, gt=0.0),
                          math.radians(mr.num("max_bend_step_deg", math.degrees(mesh.max_bend_step_rad), gt=0.0, le=30.0)),
                          mr.num("chord_tol_m", mesh.chord_tol_m, gt=0.0),
                          mr.num("chunk_m", mesh.chunk_m, gt=0.0),
                          mr.integer("max_links", mesh.max_links, ge=1))
        if mesh.max_links > 127:
            raise mr.err("max_links", f"pybullet handles at most 127 links per multibody, got {mesh.max_links}")
        if mesh.ring_vertices > 256:
            raise mr.err("ring_vertices", f"must be <= 256, got {mesh.ring_vertices}")
        if length / mesh.max_spacing_m > MAX_RINGS:
            raise mr.err("max_spacing_m", f"{length / mesh.max_spacing_m:.3g} rings, more than the limit of {MAX_RINGS}")
        if mesh.chord_tol_m < 1e-5:
            raise mr.err("chord_tol_m", f"must be >= 1e-05 m, got {mesh.chord_tol_m:g}")
        if mesh.chunk_m < 1.0:
            raise mr.err("chunk_m", f"must be >= 1 m, got {mesh.chunk_m:g}")
        if mesh.ring_vertices % 4:
            raise mr.err("ring_vertices", f"must be a multiple of 4, got {mesh.ring_vertices}")
        mr.done()
    top.done()
    return PipelineSpec(name, id_m, launch, segs, welds, tuple(zones), wall_mu, mesh, description,
                        str(source), spec_sha256)


def weld_positions(welds: Welds, length_m: float) -> np.ndarray:
    """Arclengths of the girth welds (offset, offset + spacing, ... inside (0, length))."""
    if welds is None or welds.offset_m > length_m:
        return np.zeros(0)
    n = int(math.floor((length_m - welds.offset_m) / welds.spacing_m + 1e-9)) + 1
    s = welds.offset_m + welds.spacing_m * np.arange(n)
    return s[(s > 0.0) & (s < length_m)]


def dogleg_angles(welds: Welds, length_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(angle, plane roll) [rad] of every weld's misalignment: two N(0, sigma) components (in the plane's left
    and up directions), one draw per weld in weld order from stream 'pipeline.dogleg' of ``dogleg_seed``."""
    from navcore.seeds import stream

    s = weld_positions(welds, length_m)
    if welds is None or welds.dogleg_sigma_deg <= 0:
        return np.zeros(len(s)), np.zeros(len(s))
    d = stream(welds.dogleg_seed, "pipeline.dogleg").standard_normal((len(s), 2)) * math.radians(welds.dogleg_sigma_deg)
    return np.hypot(d[:, 0], d[:, 1]), np.arctan2(d[:, 1], d[:, 0])


def _insert_doglegs(segs, welds: Welds, length_m: float):
    """Each weld on a straight (at least half a bead width from its ends) becomes a short 'dogleg' bend of its
    misalignment angle over the bead width centred on the weld: the line's length and weld arclengths stay,
    the tangent turns by the dogleg across the joint. Welds in bends keep no dogleg (label 0)."""
    s_w = weld_positions(welds, length_m)
    ang, roll = dogleg_angles(welds, length_m)
    w = welds.width_m
    out = []
    s0 = 0.0
    j = 0
    for sg in segs:
        s1 = s0 + sg.length_m
        if sg.kind != "straight":
            out.append(sg)
            s0 = s1
            continue
        cur = s0
        while j < len(s_w) and s_w[j] < s1:
            sw = s_w[j]
            if sw - w / 2 >= cur and sw + w / 2 <= s1 and ang[j] > 0:
                if sw - w / 2 > cur:
                    out.append(Segment("straight", sw - w / 2 - cur))
                out.append(Segment("dogleg", w, float(ang[j]), w / float(ang[j]), float(roll[j]), "dogleg"))
                cur = sw + w / 2
            j += 1
        if s1 > cur:
            out.append(Segment("straight", s1 - cur))
        s0 = s1
    return tuple(out)


def load_spec(path) -> PipelineSpec:
    """Read and strictly validate a YAML pipeline spec (raises InputError naming file and key path)."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise InputError("spec file not found", path=path)
    from navcore.yamlio import MAX_YAML_BYTES, load_yaml

    if path.stat().st_size > MAX_YAML_BYTES:
        raise InputError("spec file larger than 4 MiB", path=path)
    raw = path.read_bytes()
    data = load_yaml(raw, source=path)
    return parse_spec(data, source=path, spec_sha256=hashlib.sha256(raw).hexdigest())


# ============================================================================ centreline
def _unit(v):
    return v / np.linalg.norm(v)


def _as_s(s):
    return np.atleast_1d(np.asarray(s, dtype=float))


class Centreline:
    """Exact centreline of a PipelineSpec (see the module docstring for the frame and mapping)."""

    def __init__(self, spec: PipelineSpec, *, ode_rtol: float = 1e-12):
        self.spec = spec
        n = len(spec.segments)
        self.kind_bend = np.array([sg.kind in ("bend", "dogleg") for sg in spec.segments])   # geometry
        self.kind_dogleg = np.array([sg.kind == "dogleg" for sg in spec.segments])
        self.seg_len = np.array([sg.length_m for sg in spec.segments])
        self.seg_s0 = np.concatenate([[0.0], np.cumsum(self.seg_len)[:-1]])
        self.seg_s1 = self.seg_s0 + self.seg_len
        self.length_m = float(self.seg_s1[-1])
        self.radius = np.array([sg.radius_m if sg.kind in ("bend", "dogleg") else np.inf for sg in spec.segments])
        self.p0 = np.zeros((n + 1, 3))
        self.F0 = np.zeros((n + 1, 3, 3))     # frame at each segment start (and at the end)
        self.d = np.zeros((n, 3))             # bend direction
        self.k = np.zeros((n, 3))             # bend axis
        from navcore.rotations import dcm_from_euler

        F = dcm_from_euler(0.0, spec.launch.pitch_rad, spec.launch.heading_rad)
        p = np.zeros(3)
        for i, sg in enumerate(spec.segments):
            self.p0[i], self.F0[i] = p, F
            t0, l0, u0 = F[:, 0], F[:, 1], F[:, 2]
            if sg.kind == "straight":
                p = p + sg.length_m * t0
            else:
                cr, sr = math.cos(sg.plane_roll_rad), math.sin(sg.plane_roll_rad)
                d = cr * l0 + sr * u0
                k = -sr * l0 + cr * u0          # = t0 x d
                self.d[i], self.k[i] = d, k
                a = sg.angle_rad
                p = p + sg.radius_m * math.sin(a) * t0 + sg.radius_m * (1.0 - math.cos(a)) * d
                t1 = math.cos(a) * t0 + math.sin(a) * d
                d1 = math.cos(a) * d - math.sin(a) * t0
                l1 = cr * d1 - sr * k
                u1 = sr * d1 + cr * k
                # re-orthonormalise against rounding (keeps 1e-16 level errors from growing)
                t1 = _unit(t1)
                l1 = _unit(l1 - (l1 @ t1) * t1)
                u1 = np.cross(t1, l1)
                F = np.stack([t1, l1, u1], axis=1)
        self.p0[n], self.F0[n] = p, F
        self._kd = None
        # plain-float copies for the scalar fast path (one point per call, e.g. every physics step)
        self._s0_list = self.seg_s0.tolist()
        self._py = [(bool(self.kind_bend[i]), float(self.seg_s0[i]), float(self.seg_len[i]),
                     float(self.radius[i]) if self.kind_bend[i] else 0.0, tuple(self.p0[i].tolist()),
                     tuple(self.F0[i, :, 0].tolist()), tuple(self.d[i].tolist())) for i in range(n)]
        self._p_end = [tuple(self.p0[i + 1].tolist()) for i in range(n)]   # segment end points (nearest_s1)
        self._integrate_geodetic(ode_rtol)
        st = self.stations()
        fr = self.frame(st)
        self.max_frame_roll_rad = float(np.max(np.abs(np.arcsin(np.clip(fr[:, 2, 1], -1, 1))))) if len(st) else 0.0

    # ------------------------------------------------------------------ segment lookup
    def segment_index(self, s):
        s = _as_s(s)
        return np.clip(np.searchsorted(self.seg_s0, s, side="right") - 1, 0, len(self.seg_len) - 1)

    def _local(self, s):
        """(segment index, local arclength clipped to the segment, extension beyond the ends)."""
        s = _as_s(s)
        sc = np.clip(s, 0.0, self.length_m)
        i = self.segment_index(sc)
        sig = np.clip(sc - self.seg_s0[i], 0.0, self.seg_len[i])
        return i, sig, s - sc

    def _eval(self, i, sig, with_frame: bool = True):
        """Position, tangent and frame on segment(s) i at local arclength sig (frame None without
        ``with_frame``: position and tangent are the same expressions, the Rodrigues rotation of the frame
        was ~2/3 of the cost of a position or nearest-station query of the truth post-processing)."""
        t0 = self.F0[i, :, 0]
        bend = self.kind_bend[i]
        R = np.where(bend, self.radius[i], 1.0)
        a = np.where(bend, sig / R, 0.0)
        ca, sa = np.cos(a), np.sin(a)
        d = self.d[i]
        pos_b = self.p0[i] + (R * sa)[:, None] * t0 + (R * (1.0 - ca))[:, None] * d
        pos_s = self.p0[i] + sig[:, None] * t0
        pos = np.where(bend[:, None], pos_b, pos_s)
        tan = np.where(bend[:, None], ca[:, None] * t0 + sa[:, None] * d, t0)
        if not with_frame:
            return pos, tan, None
        # frame: rotate F0 about k by a (Rodrigues on each column)
        k = self.k[i]
        F0 = self.F0[i]
        kx = np.cross(k[:, None, :], np.swapaxes(F0, 1, 2))         # (N,3cols,3)
        kdot = np.einsum("nj,njc->nc", k, F0)                     # (N,3cols)
        Fr = (ca[:, None, None] * np.swapaxes(F0, 1, 2) + sa[:, None, None] * kx
              + (1.0 - ca)[:, None, None] * kdot[:, :, None] * k[:, None, :])
        Fr = np.swapaxes(Fr, 1, 2)
        frame = np.where(bend[:, None, None], Fr, F0)
        return pos, tan, frame

    # ------------------------------------------------------------------ scalar fast path
    @staticmethod
    def _scalar(s):
        """float(s) if s is a scalar or a 1-element array, else None."""
        if isinstance(s, (float, int)):
            return float(s)
        if isinstance(s, np.ndarray) and s.size == 1:
            return float(s.reshape(-1)[0])
        if isinstance(s, (list, tuple)) and len(s) == 1 and isinstance(s[0], (float, int)):
            return float(s[0])
        return None

    def _pt1(self, s: float):
        """Position and tangent tuples at one arclength (same formulas as _eval, plain floats)."""
        L = self.length_m
        sc = 0.0 if s < 0.0 else (L if s > L else s)
        i = min(max(bisect.bisect_right(self._s0_list, sc) - 1, 0), len(self._py) - 1)
        bend, s0, ln, R, p0, t0, d = self._py[i]
        sig = min(max(sc - s0, 0.0), ln)
        if bend:
            a = sig / R
            ca, sa = math.cos(a), math.sin(a)
            pos = [p0[k] + R * sa * t0[k] + R * (1.0 - ca) * d[k] for k in range(3)]
            tan = [ca * t0[k] + sa * d[k] for k in range(3)]
        else:
            pos = [p0[k] + sig * t0[k] for k in range(3)]
            tan = list(t0)
        ext = s - sc
        if ext != 0.0:
            pos = [pos[k] + ext * tan[k] for k in range(3)]
        return pos, tan

    # ------------------------------------------------------------------ public evaluators
    def position(self, s):
        x = self._scalar(s)
        if x is not None:
            return np.array([self._pt1(x)[0]])
        i, sig, ext = self._local(s)
        pos, tan, _ = self._eval(i, sig, with_frame=False)
        return pos + ext[:, None] * tan

    def tangent(self, s):
        x = self._scalar(s)
        if x is not None:
            return np.array([self._pt1(x)[1]])
        i, sig, _ = self._local(s)
        return self._eval(i, sig, with_frame=False)[1]

    def frame(self, s):
        i, sig, _ = self._local(s)
        return self._eval(i, sig)[2]

    def curvature(self, s):
        s = _as_s(s)
        i = self.segment_index(np.clip(s, 0.0, self.length_m))
        inside = (s >= 0.0) & (s <= self.length_m)
        return np.where(self.kind_bend[i] & inside, 1.0 / self.radius[i], 0.0)

    def heading_pitch(self, s):
        t = self.tangent(s)
        heading = np.mod(np.arctan2(t[:, 0], t[:, 1]), 2 * np.pi)
        pitch = np.arctan2(t[:, 2], np.hypot(t[:, 0], t[:, 1]))
        return heading, pitch

    # ------------------------------------------------------------------ geodetic
    def _integrate_geodetic(self, rtol):
        from scipy.integrate import solve_ivp

        L = self.spec.launch
        y = np.array([L.lat_rad, L.lon_rad, L.h_m])
        self._geo_sol = []
        self.geo_at_seg_start = np.zeros((len(self.seg_len) + 1, 3))
        for i in range(len(self.seg_len)):
            self.geo_at_seg_start[i] = y
            idx = np.array([i])

            def rhs(sig, yy, idx=idx):
                t = self._eval(idx, np.array([sig]), with_frame=False)[1][0]
                m, n = geodesy.radii(yy[0])
                return [t[1] / (m + yy[2]), t[0] / ((n + yy[2]) * math.cos(yy[0])), t[2]]

            sol = solve_ivp(rhs, (0.0, self.seg_len[i]), y, method="DOP853", rtol=rtol,
                            atol=[1e-14, 1e-14, 1e-9], dense_output=True)
            if not sol.success:  # pragma: no cover - smooth ODE
                raise RuntimeError(f"geodetic integration failed on segment {i}: {sol.message}")
            self._geo_sol.append(sol.sol)
            y = sol.y[:, -1]
        self.geo_at_seg_start[-1] = y

    def geodetic(self, s):
        """(lat_rad, lon_rad, h_m) of the centreline at arclength(s)."""
        i, sig, ext = self._local(s)
        out = np.empty((len(i), 3))
        for j in np.unique(i):
            m = i == j
            out[m] = self._geo_sol[j](sig[m]).T
        m = ext != 0.0
        if m.any():
            t = self.tangent(np.asarray(s, float).reshape(-1)[m])
            lat, lon, h = geodesy.enu_offset_to_geodetic(out[m, 0], out[m, 1], out[m, 2], ext[m, None] * t)
            out[m] = np.stack([lat, lon, h], axis=1)
        return out[:, 0], out[:, 1], out[:, 2]

    # ------------------------------------------------------------------ nearest station
    def _closest_on_segment(self, j, pts):
        """Local arclength of the closest point of segment(s) j to pts, and the distance."""
        t0 = self.F0[j, :, 0]
        rel = pts - self.p0[j]
        bend = self.kind_bend[j]
        Lj = self.seg_len[j]
        sig_s = np.clip(np.einsum("ni,ni->n", rel, t0), 0.0, Lj)
        R = np.where(bend, self.radius[j], 1.0)
        d = self.d[j]
        v = rel - R[:, None] * d                                   # from the bend centre
        alpha = np.arctan2(np.einsum("ni,ni->n", v, t0), -np.einsum("ni,ni->n", v, d))
        A = np.where(bend, Lj / R, 0.0)
        inside = (alpha >= 0.0) & (alpha <= A)
        # outside the arc's angular range: the nearer end
        p_start = self.p0[j]
        p_end = self.p0[j + 1]
        d0 = np.linalg.norm(pts - p_start, axis=1)
        d1 = np.linalg.norm(pts - p_end, axis=1)
        sig_b = np.where(inside, alpha * R, np.where(d0 <= d1, 0.0, Lj))
        sig = np.where(bend, sig_b, sig_s)
        dist = np.linalg.norm(pts - self._eval(j, sig, with_frame=False)[0], axis=1)
        return sig, dist

    def _station_tree(self):
        if self._kd is None:
            from scipy.spatial import cKDTree

            st = self.stations(max_spacing_m=0.5)
            self._kd = (cKDTree(self.position(st)), st)
        return self._kd

    def nearest_s(self, points, s_hint=None, *, window_m: float = 5.0):
        """Arclength of the nearest centreline point for each point (N,3).

        With ``s_hint`` (scalar or (N,)), only the segments overlapping [hint - window, hint + window]
        are searched (O(1) per point along a trajectory; resolves self-approaching pipes). Without,
        the nearest station of a 0.5 m table is found with a KD-tree and refined exactly on its
        segment and the two neighbours. Points beyond the ends project onto the end points.
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if len(pts) == 1 and s_hint is not None and np.size(s_hint) == 1:
            return np.array([self._nearest1(pts[0].tolist(), float(np.reshape(s_hint, -1)[0]), window_m)])
        nseg = len(self.seg_len)
        if s_hint is None:
            tree, st = self._station_tree()
            _, idx = tree.query(pts)
            si = self.segment_index(st[idx])
            lo, hi = np.maximum(si - 1, 0), np.minimum(si + 1, nseg - 1)
        else:
            h = np.broadcast_to(np.asarray(s_hint, dtype=float), (len(pts),))
            lo = self.segment_index(np.clip(h - window_m, 0.0, self.length_m))
            hi = self.segment_index(np.clip(h + window_m, 0.0, self.length_m))
        best_s = np.zeros(len(pts))
        best_d = np.full(len(pts), np.inf)
        for off in range(int(np.max(hi - lo)) + 1 if len(pts) else 0):
            j = lo + off
            m = j <= hi
            if not m.any():
                break
            sig, dist = self._closest_on_segment(j[m], pts[m])
            better = dist < best_d[m]
            idx = np.flatnonzero(m)[better]
            best_d[idx] = dist[better]
            best_s[idx] = self.seg_s0[j[m][better]] + sig[better]
        return best_s

    def _nearest1(self, p, hint, window_m):
        """nearest_s for one point with a hint, in plain floats (same rules as the vector path)."""
        return self.nearest_s1(p, hint, window_m)

    def nearest_s1(self, p, hint: float, window_m: float = 5.0) -> float:
        """``nearest_s`` of one point ``p`` (3 floats) with a scalar hint, as a float: the same arithmetic as
        ``nearest_s((p,), s_hint=hint)[0]`` without the array conversions (bit-identical to the previous
        one-point path on 80,000 random points of the four reference pipelines; agrees with the vector path
        within 1e-9 m, tests/test_pipeline.py). The twin's monitor calls it every ``monitor_every_s``."""
        L = self.length_m
        s0l, py, dist, pt1 = self._s0_list, self._py, math.dist, self._pt1
        lo = bisect.bisect_right(s0l, min(max(hint - window_m, 0.0), L)) - 1
        hi = bisect.bisect_right(s0l, min(max(hint + window_m, 0.0), L)) - 1
        p0x, p1x, p2x = p[0], p[1], p[2]
        best_s, best_d = 0.0, math.inf
        for j in range(max(lo, 0), min(hi, len(py) - 1) + 1):
            bend, s0, ln, R, p0, t0, d = py[j]
            r0, r1, r2 = p0x - p0[0], p1x - p0[1], p2x - p0[2]
            if bend:
                v0, v1, v2 = r0 - R * d[0], r1 - R * d[1], r2 - R * d[2]
                # 0.0 + ...: the left-to-right float sum of the former sum(generator) (Python 3.11)
                alpha = math.atan2(0.0 + v0 * t0[0] + v1 * t0[1] + v2 * t0[2],
                                   -(0.0 + v0 * d[0] + v1 * d[1] + v2 * d[2]))
                if 0.0 <= alpha <= ln / R:
                    sig = alpha * R
                else:
                    sig = 0.0 if dist(p, p0) <= dist(p, self._p_end[j]) else ln
            else:
                sig = min(max(0.0 + r0 * t0[0] + r1 * t0[1] + r2 * t0[2], 0.0), ln)
            dd = dist(p, pt1(s0 + sig)[0])
            if dd < best_d:
                best_d, best_s = dd, s0 + sig
        return best_s

    def world_to_geodetic(self, points, s_hint=None):
        """Map flat-world points to (lat, lon, h) through their nearest station (conventions.md)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        s = self.nearest_s(pts, s_hint)
        lat, lon, h = self.geodetic(s)
        return geodesy.enu_offset_to_geodetic(lat, lon, h, pts - self.position(s))

    # ------------------------------------------------------------------ sampling
    def stations(self, max_spacing_m: float | None = None, max_step_rad: float | None = None):
        """Increasing sample arclengths: every segment end exactly, <= max_spacing on straights,
        <= min(max_spacing, R * max_step) in bends."""
        mp = self.spec.mesh
        ds = mp.max_spacing_m if max_spacing_m is None else max_spacing_m
        da = mp.max_bend_step_rad if max_step_rad is None else max_step_rad
        out = [np.array([0.0])]
        for i in range(len(self.seg_len)):
            step = ds if not self.kind_bend[i] else min(ds, self.radius[i] * da)
            n = max(1, int(math.ceil(self.seg_len[i] / step - 1e-9)))
            out.append(self.seg_s0[i] + self.seg_len[i] * np.arange(1, n + 1) / n)
        s = np.concatenate(out)
        s[-1] = self.length_m
        return s

    def centreline_table(self, s=None) -> dict:
        """Columns of the navcore 'centreline' table at arclengths s (default: stations())."""
        s = self.stations() if s is None else _as_s(s)
        p, t = self.position(s), self.tangent(s)
        lat, lon, h = self.geodetic(s)
        hd, pt = self.heading_pitch(s)
        return {"s_m": s, "e_m": p[:, 0], "n_m": p[:, 1], "u_m": p[:, 2], "t_e": t[:, 0], "t_n": t[:, 1],
                "t_u": t[:, 2], "curvature_1pm": self.curvature(s), "lat_rad": lat, "lon_rad": lon,
                "height_m": h, "heading_rad": hd, "pitch_rad": pt}

    # ------------------------------------------------------------------ labels
    @property
    def bends(self) -> dict:
        idx = np.flatnonzero(self.kind_bend & ~self.kind_dogleg)     # doglegs are weld labels, not bends
        segs = self.spec.segments
        ps, pe = self.p0[idx], self.p0[idx + 1]
        return {"bend_id": np.arange(len(idx), dtype=np.int64), "s_start_m": self.seg_s0[idx],
                "s_end_m": self.seg_s1[idx], "angle_rad": np.array([segs[i].angle_rad for i in idx], float),
                "radius_m": np.array([segs[i].radius_m for i in idx], float),
                "direction": np.array([segs[i].direction for i in idx], dtype=object),
                "plane_roll_rad": np.array([segs[i].plane_roll_rad for i in idx], float),
                "start_e_m": ps[:, 0], "start_n_m": ps[:, 1], "start_u_m": ps[:, 2],
                "end_e_m": pe[:, 0], "end_n_m": pe[:, 1], "end_u_m": pe[:, 2]}

    def weld_s(self) -> np.ndarray:
        return weld_positions(self.spec.welds, self.length_m)

    @property
    def welds(self) -> dict:
        s = self.weld_s()
        w = self.spec.welds
        bead = w.bead_height_m if w else 0.0
        out = {"weld_id": np.arange(len(s), dtype=np.int64), "s_m": s, "bead_height_m": np.full(len(s), bead)}
        if w is not None and w.dogleg_sigma_deg > 0:
            # the misalignment built into the centreline (0 where the weld sits in a bend)
            built = {round(float(s0 + 0.5 * ln), 9): (sg.angle_rad, sg.plane_roll_rad)
                     for sg, s0, ln in zip(self.spec.segments, self.seg_s0, self.seg_len) if sg.kind == "dogleg"}
            got = [built.get(round(float(x), 9), (0.0, 0.0)) for x in s]
            out["dogleg_rad"] = np.array([g[0] for g in got], float)
            out["dogleg_plane_roll_rad"] = np.array([g[1] for g in got], float)
        return out

    @property
    def friction_zones(self) -> dict:
        z = self.spec.friction_zones
        return {"zone_id": np.arange(len(z), dtype=np.int64), "s_start_m": np.array([q.start_m for q in z], float),
                "s_end_m": np.array([q.start_m + q.length_m for q in z], float),
                "friction": np.array([q.friction for q in z], float)}

    def friction_at(self, s):
        s = _as_s(s)
        mu = np.full(s.shape, self.spec.wall_friction)
        for z in self.spec.friction_zones:
            mu = np.where((s >= z.start_m) & (s < z.start_m + z.length_m), z.friction, mu)
        return mu

    def section_bounds(self) -> list[tuple[float, float, float]]:
        """Mesh sections (s0, s1, friction): split at every segment end and friction-zone boundary,
        and chunked to at most spec.mesh.chunk_m."""
        seg_cuts = np.array(sorted(set(self.seg_s0.tolist()) | {self.length_m}))
        # a zone boundary within 1 mm of a segment end (or of another kept cut) snaps to it: no slivers,
        # and every section stays inside one segment
        keep = list(seg_cuts)
        for z in self.spec.friction_zones:
            for c in (z.start_m, min(z.start_m + z.length_m, self.length_m)):
                if np.min(np.abs(np.array(keep) - c)) > 1e-3:
                    keep.append(c)
        keep = sorted(keep)
        out = []
        for a, b in zip(keep[:-1], keep[1:]):
            n = max(1, int(math.ceil((b - a) / self.spec.mesh.chunk_m - 1e-9)))
            edges = a + (b - a) * np.arange(n + 1) / n
            edges[-1] = b
            for x0, x1 in zip(edges[:-1], edges[1:]):
                out.append((float(x0), float(x1), float(self.friction_at(0.5 * (x0 + x1))[0])))
        return out


def build_pipeline(spec_path, out_dir):
    """Build the assets of a spec into out_dir (see twin.pipeline_mesh.build_pipeline)."""
    from .pipeline_mesh import build_pipeline as _b

    return _b(spec_path, out_dir)


def pipeline_assets(name: str) -> Path:
    """Folder of a built reference pipeline (see twin.pipeline_mesh.pipeline_assets)."""
    from .pipeline_mesh import pipeline_assets as _a

    return _a(name)
