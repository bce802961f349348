"""The log schema: every table pigtwin writes or reads, with column names, dtypes and units.

Writers (``twin``, ``sensors``, ``pipelines`` build) and the reader (``estimator``, which also
runs on real field logs) import this one module. Units and frames follow docs/conventions.md.

- Versioned: ``SCHEMA_VERSION`` is stored in each Parquet file's metadata
  (``pigtwin.schema_version``, ``pigtwin.table``); a file from a newer version is refused.
- ``write_table`` validates, then writes to a temporary name in the same folder and renames, so a
  crash never leaves half a file.
- ``read_table`` validates: a missing column, wrong dtype, NaN/inf, non-monotonic or duplicated
  time, or a newer schema version raises ``InputError`` naming file, column and row.
  Extra columns are allowed and returned.

Changing a released column's meaning requires a new ``SCHEMA_VERSION``; adding tables or optional
columns does not.
"""
from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Mapping

import numpy as np

from .errors import InputError

SCHEMA_VERSION = 1
_META_VERSION = b"pigtwin.schema_version"
_META_TABLE = b"pigtwin.table"
_META_EXTRA = b"pigtwin.meta"


@dataclass(frozen=True)
class Column:
    name: str
    dtype: str          # 'float64' | 'float32' (stored so; read back as float64) | 'int64' | 'bool' | 'string'
    unit: str
    description: str
    finite: bool = True  # NaN / inf refused (floats only)


@dataclass(frozen=True)
class Table:
    name: str
    columns: tuple[Column, ...]
    description: str
    time_column: str | None = "time_s"   # strictly increasing if set
    optional: tuple[Column, ...] = field(default=())

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.columns]

    def column(self, name: str) -> Column:
        for c in self.columns + self.optional:
            if c.name == name:
                return c
        raise KeyError(name)


def _f(name, unit, desc, finite=True):
    return Column(name, "float64", unit, desc, finite)


def _i(name, unit, desc):
    return Column(name, "int64", unit, desc)


def _vec(prefix, unit, desc, axes=("x", "y", "z"), suffix="", dtype="float64"):
    return tuple(Column(f"{prefix}_{a}{suffix}", dtype, unit, f"{desc} ({a})") for a in axes)


TIME = _f("time_s", "s", "time since the start of the log")
_LLH = (_f("lat_rad", "rad", "WGS84 geodetic latitude"), _f("lon_rad", "rad", "WGS84 longitude"),
        _f("height_m", "m", "WGS84 ellipsoidal height"))
_VEL = (_f("vel_e_mps", "m/s", "velocity east"), _f("vel_n_mps", "m/s", "velocity north"),
        _f("vel_u_mps", "m/s", "velocity up"))
_QUAT = tuple(_f(f"q_{a}", "1", f"attitude quaternion q_nb, scalar-last, component {a}") for a in "xyzw")
_EULER = (_f("roll_rad", "rad", "roll, right side down positive"),
          _f("pitch_rad", "rad", "pitch, nose up positive"),
          _f("heading_rad", "rad", "heading, clockwise from north, [0, 2pi)"))

TABLES: dict[str, Table] = {}


def _register(t: Table) -> Table:
    TABLES[t.name] = t
    return t


TRUTH = _register(Table(
    "truth",
    (TIME, *_LLH,
     _f("pos_e_m", "m", "position east in the launch ENU / pybullet world frame"),
     _f("pos_n_m", "m", "position north in the launch ENU / pybullet world frame"),
     _f("pos_u_m", "m", "position up in the launch ENU / pybullet world frame"),
     *_VEL,
     _f("acc_e_mps2", "m/s^2", "d(vel_e)/dt"), _f("acc_n_mps2", "m/s^2", "d(vel_n)/dt"),
     _f("acc_u_mps2", "m/s^2", "d(vel_u)/dt"),
     *_QUAT, *_EULER,
     *_vec("omega_nb", "rad/s", "body rate relative to the nav frame, body axes", suffix="_radps"),
     _f("arclength_m", "m", "centreline arclength of the pig's nearest station"),
     _f("wheel_distance_m", "m", "true distance along the odometer wheel's contact path"),
     _f("wheel_rolled_m", "m", "distance the wheel rolled (wheel angle x radius), slip included"),
     _f("b1_rad", "rad", "pendulum B1 joint angle (x-z plane), true"),
     _f("b2_rad", "rad", "pendulum B2 joint angle (y-z plane), true"),
     Column("wheel_contact", "bool", "1", "odometer wheel touches the wall"),
     _f("speed_mps", "m/s", "speed along the body x axis")),
    "Kinematic truth at the sensor rate (position, velocity, attitude mutually consistent).",
    optional=(*_vec("f_b", "m/s^2", "specific force, body axes", suffix="_mps2"),
              *_vec("omega_ib", "rad/s", "inertial body rate, body axes", suffix="_radps")),
))

IMU = _register(Table(
    "imu",
    (TIME,
     *_vec("gyro", "rad/s", "angular rate omega_ib_b, mean over the interval", suffix="_radps"),
     *_vec("accel", "m/s^2", "specific force f_b, mean over the interval", suffix="_mps2"),
     *_vec("dtheta", "rad", "angle increment over (t_prev, t]", suffix="_rad"),
     *_vec("dvel", "m/s", "velocity increment over (t_prev, t]", suffix="_mps")),
    "Calibrated IMU in body axes (x forward, y left, z up).",
))

ODOMETER = _register(Table(
    "odometer",
    (TIME, _i("odo_count", "tick", "cumulative encoder ticks"),
     _f("odo_distance_m", "m", "cumulative measured distance")),
    "Odometer wheel encoder.",
))

PENDULUM = _register(Table(
    "pendulum",
    (TIME, _f("b1_rad", "rad", "pendulum B1 angle, body x-z plane"),
     _f("b2_rad", "rad", "pendulum B2 angle, body y-z plane")),
    "Pendulum angle sensors.",
))

MARKERS = _register(Table(
    "markers",
    (Column("marker_id", "string", "1", "marker name"),
     _f("time_s", "s", "time the pig passed the marker (detected)"),
     _f("arclength_m", "m", "nominal chainage of the marker"),
     *_LLH,
     _f("sigma_h_m", "m", "survey standard deviation, horizontal"),
     _f("sigma_v_m", "m", "survey standard deviation, vertical")),
    "Above-ground markers: surveyed positions and pass times.",
))

RAW_ADC = _register(Table(
    "raw_adc",
    (TIME, *(_i(f"ch{i}", "count", f"ADC channel {i}") for i in range(10))),
    "The seed logger's raw form: 10 channels of 12-bit counts (see logs/meta.json for the map).",
))

SOLUTION = _register(Table(
    "solution",
    (TIME, _f("arclength_m", "m", "distance travelled along the solution"), *_LLH, *_VEL, *_EULER,
     _f("sigma_e_m", "m", "1-sigma position east"), _f("sigma_n_m", "m", "1-sigma position north"),
     _f("sigma_u_m", "m", "1-sigma position up"),
     _f("sigma_vel_e_mps", "m/s", "1-sigma vel east"), _f("sigma_vel_n_mps", "m/s", "1-sigma vel north"),
     _f("sigma_vel_u_mps", "m/s", "1-sigma vel up"),
     _f("sigma_roll_rad", "rad", "1-sigma attitude error east"),
     _f("sigma_pitch_rad", "rad", "1-sigma attitude error north"),
     _f("sigma_heading_rad", "rad", "1-sigma attitude error up"),
     *_vec("gyro_bias", "rad/s", "estimated gyro bias", suffix="_radps"),
     *_vec("accel_bias", "m/s^2", "estimated accelerometer bias", suffix="_mps2")),
    "The estimator's navigation solution.",
))

EVENTS = _register(Table(
    "events",
    (TIME, Column("event", "string", "1", "event kind: bend_entry, bend_exit, weld, slip_start, ..."),
     _f("arclength_m", "m", "centreline arclength"),
     _f("value", "1", "event value (slip ratio, weld id, ...)", finite=False),
     Column("detail", "string", "1", "free text")),
    "Twin events in time order.",
))

CENTRELINE = _register(Table(
    "centreline",
    (_f("s_m", "m", "arclength"), _f("e_m", "m", "east (world)"), _f("n_m", "m", "north (world)"),
     _f("u_m", "m", "up (world)"), _f("t_e", "1", "unit tangent east"), _f("t_n", "1", "unit tangent north"),
     _f("t_u", "1", "unit tangent up"), _f("curvature_1pm", "1/m", "curvature"), *_LLH,
     _f("heading_rad", "rad", "tangent heading"), _f("pitch_rad", "rad", "tangent grade angle")),
    "Sampled pipeline centreline.",
    time_column="s_m",
))

BENDS = _register(Table(
    "bends",
    (_i("bend_id", "1", "bend number"), _f("s_start_m", "m", "start arclength"),
     _f("s_end_m", "m", "end arclength"), _f("angle_rad", "rad", "bend angle"),
     _f("radius_m", "m", "bend radius"), Column("direction", "string", "1", "left/right/up/down/roll"),
     _f("plane_roll_rad", "rad", "bend-plane roll angle: 0 left, pi/2 up (rotation of the plane about the tangent)"),
     _f("start_e_m", "m", "start east"), _f("start_n_m", "m", "start north"), _f("start_u_m", "m", "start up"),
     _f("end_e_m", "m", "end east"), _f("end_n_m", "m", "end north"), _f("end_u_m", "m", "end up")),
    "Bend labels (pipeline spec or estimator detections).",
    time_column="s_start_m",
))

# issue 16: the bending-strain profile along the line (estimator.strain), as in-line inspection reports give it
STRAIN = _register(Table(
    "strain",
    (_f("s_m", "m", "chainage (arclength)"), _f("time_s", "s", "time the pig passed"),
     _f("kappa_h_1pm", "1/m", "horizontal curvature (towards the pipe's left positive)"),
     _f("kappa_v_1pm", "1/m", "vertical curvature (towards up positive)"),
     _f("strain_h", "1", "horizontal bending strain kappa_h x outer radius (x 100 for %)"),
     _f("strain_v", "1", "vertical bending strain kappa_v x outer radius"),
     _f("strain_total", "1", "total bending strain hypot(strain_h, strain_v)")),
    "Bending-strain profile: curvature x pipe outer radius along the line.",
    time_column="s_m",
))

WELDS = _register(Table(
    "welds",
    (_i("weld_id", "1", "weld number"), _f("s_m", "m", "arclength"), _f("bead_height_m", "m", "bead height")),
    "Girth weld labels.",
    time_column="s_m",
    optional=(_f("dogleg_rad", "rad", "angular misalignment built into the centreline at the weld (pipeline "
                 "spec welds.dogleg_sigma_deg; 0 in bends)"),
              _f("dogleg_plane_roll_rad", "rad", "plane of the misalignment: rotation of the tangent towards "
                 "cos(r) l + sin(r) u of the frame at the weld (0 left, pi/2 up)")),
))

FRICTION_ZONES = _register(Table(
    "friction_zones",
    (_i("zone_id", "1", "zone number"), _f("s_start_m", "m", "start arclength"),
     _f("s_end_m", "m", "end arclength"), _f("friction", "1", "wall friction coefficient in the zone")),
    "Friction (odometer slip) zone labels.",
    time_column="s_start_m",
))

SLIPS = _register(Table(
    "slips",
    (_i("slip_id", "1", "slip interval number"), _f("t_start_s", "s", "start time"),
     _f("t_end_s", "s", "end time"), _f("s_start_m", "m", "start arclength"), _f("s_end_m", "m", "end arclength"),
     _f("slip_distance_m", "m", "true contact-path distance minus wheel distance over the interval"),
     _f("slip_ratio", "1", "1 - wheel distance / true distance"),
     Column("kind", "string", "1", "slip | liftoff | overread (the wheel rolled more than its contact travelled)")),
    "Odometer slip / lift-off / over-read labels.",
    time_column="t_start_s",
))


WELD_CROSSINGS = _register(Table(
    "weld_crossings",
    (TIME, _i("weld_id", "1", "weld number (labels/welds.parquet)"),
     Column("cup", "string", "1", "front | rear: the cup whose lip reaches the bead at time_s"),
     _f("arclength_m", "m", "weld arclength"),
     _f("imu_arclength_m", "m", "IMU-point arclength when this cup reaches the bead"),
     _f("speed_mps", "m/s", "pig speed on the bead"),
     _f("bead_height_m", "m", "bead height"),
     _f("peak_f_mps2", "m/s^2", "peak |specific force| this crossing added to the truth at the IMU point "
        "(band-limited as the truth; 0 with twin.weld_response off)"),
     _f("peak_f_raw_mps2", "m/s^2", "the model's full-bandwidth peak |specific force| at the IMU point "
        "(twin/weldshock.py; also with the model off)")),
    "Weld-crossing labels: one row per weld and cup (issue 15).",
))

WELD_TALLY = _register(Table(
    "weld_tally",
    (TIME, _f("distance_m", "m", "odometer distance when the pig centre was on the weld"),
     _f("confidence", "1", "0..1: how far the weld's shocks stand above the background (estimator.welds)")),
    "Girth welds detected from the logs (pigtwin estimate welds.parquet, issue 16).",
    optional=(_i("weld_id", "1", "detected weld number"),
              _i("n_shocks", "1", "2: both cups' kicks seen, 1: one"),
              _f("pair_spacing_m", "m", "odometer distance between the two kicks (NaN for one)", finite=False),
              _f("snr", "1", "largest kick over its detection threshold"),
              _f("curvature_step_1pm", "1/m", "path-curvature step at the weld (an elbow's, not a weld's, "
                 "when large)", finite=False)),
))

JOINT_SLIPS = _register(Table(
    "joint_slips",
    (_f("t_start_s", "s", "start: the weld opening the joint(s) where the odometer lost distance"),
     _f("t_end_s", "s", "end: the weld closing it"),
     _f("distance_lost_m", "m", "reference joint length minus odometer distance (negative: an over-read)"),
     _f("confidence", "1", "1 - exp(-(lost / sigma)^2 / 2)")),
    "Odometer slips found from the joint lengths (pigtwin estimate slips.parquet, issue 16).",
    time_column="t_start_s",
    optional=(_i("slip_id", "1", "slip number"), _f("distance_start_m", "m", "odometer distance at the start"),
              _f("distance_end_m", "m", "odometer distance at the end"),
              _f("sigma_m", "m", "1-sigma of distance_lost_m")),
))


TRUTH_HF = _register(Table(
    "truth_hf",
    (TIME, *_vec("omega_hf", "rad/s", "body-frame angular rate of the pig's weld / vibration motion above the "
                 "truth's band", suffix="_radps", dtype="float32"),
     *_vec("f_hf", "m/s^2", "body-frame specific force at the IMU point of the same motion", suffix="_mps2",
           dtype="float32")),
    "The weld-crossing and cup-wall vibration motion between 0.4 x the truth rate and 0.4 x this table's rate "
    "(twin.imu_hf_rate_hz; twin/weldshock.py HighBand), on the grid time_s = j / rate from the truth's t = 0: "
    "what the truth at the sensor rate cannot carry, for the IMU model's bandwidth, range and sampling "
    "(sensors/imu_hf.py). Not part of the pose (it integrates to micrometres).",
))


# ----------------------------------------------------------------------------- atomic files
@contextmanager
def atomic_path(path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename onto ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes 0600; a finished file gets the usual permissions
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def check_out_dir(path, field: str = "--out") -> Path:
    """Refuse an output folder that cannot be written, before any work is done (InputError):
    an existing file, a path under a file, or a folder (or its nearest existing parent) where a
    probe file cannot be created (read-only, no permission, a read-only file system). Creates
    nothing that stays behind: the probe is removed at once."""
    out = Path(path)
    if str(out) == "" or "\x00" in str(out):
        raise InputError("empty or invalid output path", path=out, field=field)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", path=out, field=field)
    base = out
    while not base.exists():
        if base.parent == base:
            break
        base = base.parent
    if not base.is_dir():
        raise InputError(f"{base} is not a folder", path=out, field=field)
    try:
        fd, probe = tempfile.mkstemp(prefix=".pigtwin-write-probe-", dir=base)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise InputError(f"not writable ({e.strerror or type(e).__name__} in {base})", path=out, field=field) from None
    return out


def write_json_atomic(path, obj) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")
    return Path(path)


def read_json_or_none(path):
    """JSON file contents, or None when the file does not exist."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise InputError(f"not valid JSON ({e.msg} at line {e.lineno})", path=path) from None


def write_text_atomic(path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


# ----------------------------------------------------------------------------- validation
def _kind_ok(dtype: str, arr: np.ndarray) -> bool:
    k = arr.dtype.kind
    if dtype in ("float64", "float32"):
        return k == "f"
    if dtype == "int64":
        return k in "iu"
    if dtype == "bool":
        return k == "b"
    if dtype == "string":
        return k in "OUT"
    raise ValueError(dtype)


def _validate(path, table: Table, data: Mapping[str, np.ndarray]) -> None:
    n = None
    for col in table.columns:
        if col.name not in data:
            raise InputError(f"missing column of table '{table.name}' (expected {col.dtype} [{col.unit}])",
                             path=path, field=col.name)
    for name, arr in data.items():
        if n is None:
            n = len(arr)
        elif len(arr) != n:
            raise InputError(f"length {len(arr)} differs from {n}", path=path, field=name)
    for col in table.columns + table.optional:
        if col.name not in data:
            continue
        arr = np.asarray(data[col.name])
        if not _kind_ok(col.dtype, arr):
            raise InputError(f"wrong dtype {arr.dtype}, expected {col.dtype} [{col.unit}]", path=path, field=col.name)
        if col.dtype in ("float64", "float32") and col.finite:
            bad = ~np.isfinite(arr)
            if bad.any():
                raise InputError("NaN or inf where a finite value is required", path=path, field=col.name,
                                 row=int(np.argmax(bad)))
    if table.time_column is not None and n:
        t = np.asarray(data[table.time_column], dtype=float)
        d = np.diff(t)
        bad = ~(d > 0)
        if bad.any():
            i = int(np.argmax(bad)) + 1
            what = "duplicated" if d[i - 1] == 0 else "non-monotonic (decreasing)"
            raise InputError(f"{what} {table.time_column}: {t[i]!r} after {t[i - 1]!r}",
                             path=path, field=table.time_column, row=i)


def validate(table_name: str, data: Mapping[str, np.ndarray], path="<memory>") -> None:
    _validate(path, TABLES[table_name], data)


# ----------------------------------------------------------------------------- Parquet I/O
def write_table(path, table_name: str, data, metadata: dict | None = None) -> Path:
    """Validate ``data`` (mapping of column -> array, or a pandas DataFrame) and write it atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = TABLES[table_name]
    if hasattr(data, "to_dict") and hasattr(data, "columns"):
        data = {c: data[c].to_numpy() for c in data.columns}
    cols = {k: np.asarray(v) for k, v in data.items()}
    _validate(path, table, cols)
    order = [c for c in table.names] + [c for c in cols if c not in table.names]
    arrays = []
    for name in order:
        arr = cols[name]
        try:
            spec = table.column(name)
        except KeyError:
            spec = None
        if spec is not None and spec.dtype == "float64":
            arr = arr.astype(np.float64, copy=False)
        elif spec is not None and spec.dtype == "float32":
            arr = arr.astype(np.float32)
        elif spec is not None and spec.dtype == "int64":
            arr = arr.astype(np.int64, copy=False)
        elif arr.dtype.kind in "OUT":
            arr = arr.astype(str)
        arrays.append(pa.array(arr))
    meta = {_META_VERSION: str(SCHEMA_VERSION).encode(), _META_TABLE: table_name.encode()}
    if metadata:
        meta[_META_EXTRA] = json.dumps(metadata, sort_keys=True, default=_json_default).encode()
    pat = pa.Table.from_arrays(arrays, names=order).replace_schema_metadata(meta)
    with atomic_path(path) as tmp:
        pq.write_table(pat, tmp, compression="zstd")
    return Path(path)


def read_table(path, table_name: str | None = None, *, validate: bool = True) -> dict[str, np.ndarray]:
    """Read and validate a table. Returns column -> numpy array (strings as object arrays)."""
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.exists():
        raise InputError("file not found", path=path)
    try:
        pf = pq.read_table(path)
    except Exception as e:  # pyarrow raises many kinds for truncated/corrupt files
        raise InputError(f"not a readable Parquet file ({type(e).__name__}: {str(e).splitlines()[0][:120]})",
                         path=path) from None
    meta = pf.schema.metadata or {}
    if _META_VERSION in meta:
        try:
            ver = int(meta[_META_VERSION])
        except ValueError:
            raise InputError("unreadable schema version", path=path, field="schema_version") from None
        if ver > SCHEMA_VERSION:
            raise InputError(f"schema_version {ver} is newer than this pigtwin's {SCHEMA_VERSION}; upgrade pigtwin",
                             path=path, field="schema_version")
    stored = meta.get(_META_TABLE, b"").decode() or None
    name = table_name or stored
    if name is None:
        raise InputError("no table name in metadata and none given", path=path)
    if name not in TABLES:
        raise InputError(f"unknown table '{name}'", path=path)
    if stored is not None and table_name is not None and stored != table_name:
        raise InputError(f"file holds table '{stored}', expected '{table_name}'", path=path)
    out = {}
    for i, cname in enumerate(pf.column_names):
        col = pf.column(i)
        if col.null_count:
            raise InputError("null values", path=path, field=cname,
                             row=int(np.argmax(np.asarray(col.is_null()))))
        out[cname] = col.to_numpy(zero_copy_only=False)
        if out[cname].dtype == np.float32:
            out[cname] = out[cname].astype(np.float64)   # float32 columns are a storage format only
    if validate:
        _validate(path, TABLES[name], out)
    return out


def read_metadata(path) -> dict:
    """The extra metadata dict stored by ``write_table(..., metadata=...)``."""
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    raw = meta.get(_META_EXTRA)
    return json.loads(raw) if raw else {}


def describe_markdown() -> str:
    """The schema as Markdown tables (used for the dataset card and docs)."""
    lines = [f"Log schema version {SCHEMA_VERSION}.", ""]
    for t in TABLES.values():
        lines += [f"### `{t.name}`", "", t.description, "", "| column | dtype | unit | description |",
                  "|---|---|---|---|"]
        for c in t.columns:
            lines.append(f"| `{c.name}` | {c.dtype} | {c.unit} | {c.description} |")
        for c in t.optional:
            lines.append(f"| `{c.name}` (optional) | {c.dtype} | {c.unit} | {c.description} |")
        lines.append("")
    return "\n".join(lines)
