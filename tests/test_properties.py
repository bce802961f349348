"""Property-based tests (hypothesis) of the readers: generated malformed inputs (types, ranges,
NaN/inf, truncation, encodings, missing/extra keys, path tricks) give either a result or one
``InputError`` line naming the input; never another exception, never more than a bounded time.
Each surface runs ``EXAMPLES`` examples (derandomized: the same examples on every run)."""
from __future__ import annotations

import math
import time

import pytest

hyp = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from navcore.errors import InputError  # noqa: E402

EXAMPLES = 200
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck))
BOUND_S = 5.0

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                    st.sampled_from(["1.0e6", "../x", "/etc/passwd", "\x00", "nan", "inf", "-1", "1e400"]))
values = st.recursive(scalars, lambda c: st.one_of(st.lists(c, max_size=4),
                                                   st.dictionaries(st.text(max_size=8), c, max_size=4)),
                      max_leaves=8)


def check(fn, *a, **kw):
    t0 = time.perf_counter()
    try:
        res = fn(*a, **kw)
    except InputError as e:
        msg = str(e)
        assert msg and "\n" not in msg and "Traceback" not in msg
        res = None
    assert time.perf_counter() - t0 < BOUND_S
    return res


def mutate(base: dict, path, value, drop: bool):
    """base with the key at ``path`` (a list of keys) replaced by value, or removed."""
    import copy

    d = copy.deepcopy(base)
    cur = d
    for k in path[:-1]:
        nxt = cur.get(k) if isinstance(cur, dict) else None
        if not isinstance(nxt, dict):
            return d
        cur = nxt
    if drop:
        cur.pop(path[-1], None)
    else:
        cur[path[-1]] = value
    return d


# ----------------------------------------------------------------------------- YAML text
@SETTINGS
@given(st.one_of(st.text(max_size=200), st.binary(max_size=200),
                 st.text(alphabet="[]{}&*!:-,| \nab1.e%'\"", max_size=120)))
def test_yaml_reader(text):
    from navcore.yamlio import load_yaml

    check(load_yaml, text, "gen.yaml")


# ----------------------------------------------------------------------------- scenario mapping
SCEN = {"id": "t", "pipeline": "short-v1", "description": "x", "seed": 1,
        "drive": {"profile": [[0.0, 1.0]], "basis": "s", "static_s": 2.0, "launch_accel_mps2": 0.5,
                  "stops": [{"at_s_m": 5.0, "duration_s": 1.0}]},
        "twin": {"sensor_rate_hz": 200.0, "idle_timeout_s": 600.0}, "sensors": {}, "estimator": {}}
SCEN_PATHS = [["id"], ["pipeline"], ["description"], ["seed"], ["drive"], ["drive", "profile"], ["drive", "basis"],
              ["drive", "static_s"], ["drive", "launch_accel_mps2"], ["drive", "stops"], ["drive", "creep"],
              ["twin"], ["twin", "sensor_rate_hz"], ["twin", "physics_dt_s"], ["twin", "idle_timeout_s"],
              ["twin", "max_time_s"], ["pig"], ["sensors"], ["estimator"], ["extra_key"], ["drive", "bogus"]]


@SETTINGS
@given(st.sampled_from(SCEN_PATHS), values, st.booleans())
def test_scenario_parser(path, value, drop):
    from scenarios.simulate_cli import preflight
    from scenarios.spec import parse_scenario

    sc = check(parse_scenario, mutate(SCEN, path, value, drop), "gen.yaml")
    if sc is not None:
        check(preflight, sc)
        assert sc.drive.launch_accel_mps2 > 0 and any(v > 0 for _, v in sc.drive.profile)
        assert sc.drive.static_s < sc.twin.idle_timeout_s or sc.twin.idle_timeout_s == 0


# ----------------------------------------------------------------------------- pipeline spec
SPEC = {"name": "p", "inner_diameter_m": 0.3, "wall_friction": 1.0,
        "launch": {"lat_deg": 41.7, "lon_deg": 123.2, "h_m": 0.0, "heading_deg": 45.0, "pitch_deg": 0.0},
        "segments": [{"type": "straight", "length_m": 10.0},
                     {"type": "bend", "angle_deg": 90.0, "radius_D": 5.0, "direction": "right"}],
        "welds": {"spacing_m": 12.0, "bead_height_m": 0.002}, "friction_zones": [],
        "mesh": {"ring_vertices": 32, "max_spacing_m": 1.0}}
SPEC_PATHS = [["name"], ["inner_diameter_m"], ["wall_friction"], ["launch"], ["launch", "lat_deg"],
              ["launch", "heading_deg"], ["launch", "pitch_deg"], ["segments"], ["welds"], ["welds", "spacing_m"],
              ["welds", "bead_height_m"], ["friction_zones"], ["mesh"], ["mesh", "ring_vertices"],
              ["mesh", "max_spacing_m"], ["mesh", "chord_tol_m"], ["extra"]]


@SETTINGS
@given(st.sampled_from(SPEC_PATHS), values, st.booleans(),
       st.lists(st.fixed_dictionaries({"type": st.sampled_from(["straight", "bend", "x"]),
                                       "length_m": st.floats(-1, 1e9), "angle_deg": st.floats(-10, 400),
                                       "radius_D": st.floats(-1, 1e6), "direction": st.sampled_from(["left", "up", "?"])}),
                max_size=3))
def test_pipeline_spec_parser(path, value, drop, segs):
    from twin.pipeline import MAX_LENGTH_M, Centreline, parse_spec

    d = mutate(SPEC, path, value, drop)
    if segs and path != ["segments"]:
        d["segments"] = [{k: v for k, v in s.items() if (k == "type" or (k == "length_m") == (s["type"] == "straight"))}
                         for s in segs]
    spec = check(parse_spec, d, "gen.yaml")
    if spec is not None:
        assert 0 < spec.length_m <= MAX_LENGTH_M
        check(Centreline, spec)


# ----------------------------------------------------------------------------- noise model
NOISE_KEYS = ["gyro_arw_radps_rthz", "accel_vrw_mps2_rthz", "odometer_mps", "nhc_mps", "pendulum_rad", "zupt_mps",
              "not_a_key"]


@SETTINGS
@given(st.dictionaries(st.sampled_from(NOISE_KEYS), scalars, max_size=4))
def test_noise_model_reader(d):
    from estimator.config import NoiseModel

    nm = check(NoiseModel.from_dict, d, "gen.yaml")
    if nm is not None:
        for k, v in d.items():
            assert not isinstance(v, bool)


# ----------------------------------------------------------------------------- --initial CSV
FIELDS = "time_s,lat_deg,lon_deg,height_m,vel_e,vel_n,vel_u,roll_deg,pitch_deg,heading_deg"


@SETTINGS
@given(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5)), min_size=0,
                max_size=12),
       st.sampled_from([FIELDS, FIELDS.replace("vel_e", "v_e"), FIELDS + ",extra", ""]),
       st.sampled_from(["utf-8", "latin-1", "binary", "truncate"]))
def test_initial_csv_reader(tmp_path_factory, row, header, enc):
    from estimator.init import MAX_INITIAL_SPEED_MPS, read_initial_csv

    p = tmp_path_factory.mktemp("ini") / "ini.csv"
    text = header + "\n" + ",".join(str(x) for x in row) + "\n"
    if enc == "binary":
        p.write_bytes(b"\x00\xff" + text.encode())
    elif enc == "truncate":
        p.write_text(text[: len(text) // 2])
    else:
        p.write_bytes(text.encode(enc, errors="replace"))
    r = check(read_initial_csv, p)
    if r is not None:
        assert all(math.isfinite(float(x)) for x in r["vel_n"])
        assert sum(float(x) ** 2 for x in r["vel_n"]) <= MAX_INITIAL_SPEED_MPS ** 2 + 1e-6


# ----------------------------------------------------------------------------- log metadata
META_KEYS = ["launch_lat_rad", "launch_lat_deg", "launch_lon_deg", "launcher_azimuth_deg", "launcher_azimuth_rad",
             "launch_height_m", "static_s", "launch_chainage_m", "static_segment", "odometer_lever_arm_m", "launch"]


@SETTINGS
@given(st.dictionaries(st.sampled_from(META_KEYS), values, max_size=5))
def test_log_metadata_checker(meta):
    from estimator.io import check_meta, launch_from_meta

    if check(check_meta, meta) is None:
        try:
            check_meta(meta)
        except InputError:
            return
        vals = launch_from_meta(meta)
        assert all(v is None or math.isfinite(v) for v in vals)


# ----------------------------------------------------------------------------- CLI options (in process)
@SETTINGS
@given(st.sampled_from(["simulate", "dataset", "estimate", "pipeline"]),
       st.sampled_from(["--seed", "--max-time", "--static-s", "--runs", "--out"]),
       st.one_of(st.integers(-10**20, 10**20).map(str), st.floats().map(str), st.text(max_size=6)))
def test_cli_options(tmp_path_factory, capsys, cmd, opt, val):
    from scenarios.cli import main

    out = tmp_path_factory.mktemp("cli")
    args = {"simulate": ["simulate", str(out / "missing.yaml"), "--out", str(out / "o")],
            "dataset": ["dataset", str(out / "missing.yaml"), "--runs", "1", "--out", str(out / "o")],
            "estimate": ["estimate", str(out / "nologs"), "--out", str(out / "o")],
            "pipeline": ["pipeline", "build", str(out / "missing.yaml"), "--out", str(out / "o")]}[cmd]
    if opt in args:
        args[args.index(opt) + 1] = val
    else:
        args += [opt, val]
    t0 = time.perf_counter()
    try:
        rc = main(args)
    except SystemExit as e:                 # argparse: usage line, exit 2
        rc = e.code
    assert time.perf_counter() - t0 < BOUND_S
    err = capsys.readouterr().err
    assert rc == 2, err                     # every input here is bad (missing files, bad options)
    assert "Traceback" not in err
    assert [ln for ln in err.splitlines() if ln.strip() and "usage:" not in ln][-1].startswith("pigtwin")
    assert not (out / "o").exists()
