"""Pipeline centreline geometry: exactness, frames, the geodetic mapping and labels (no pybullet)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import quad

from navcore import geodesy
from navcore.rotations import dcm_from_euler, wrap_pi
from navcore.schema import read_table, validate
from twin.pipeline import Centreline, load_spec, parse_spec

PIPES = Path(__file__).resolve().parents[1] / "pipelines"
REFS = ["yang2012-track-v1", "bends-v1", "hilly-10km-v1"]


@pytest.fixture(scope="module", params=REFS)
def ref(request):
    path = PIPES / request.param / "spec.yaml"
    return yaml.safe_load(path.read_text()), Centreline(load_spec(path))


def _spec(segments, *, lat=41.736, lon=123.244, h=0.0, heading=0.0, pitch=0.0, **extra):
    d = {"name": "t", "inner_diameter_m": 0.3,
         "launch": {"lat_deg": lat, "lon_deg": lon, "h_m": h, "heading_deg": heading, "pitch_deg": pitch},
         "segments": segments}
    d.update(extra)
    return parse_spec(d)


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.einsum("...i,...i", a, b))


# ---------------------------------------------------------------------------------------------- length
def test_length_equals_spec_sum(ref):
    raw, cl = ref
    total = 0.0
    for sg in raw["segments"]:
        if sg["type"] == "straight":
            total += sg["length_m"]
        else:
            r = sg["radius_m"] if "radius_m" in sg else sg["radius_D"] * raw["inner_diameter_m"]
            total += r * math.radians(sg["angle_deg"])
    assert cl.length_m == pytest.approx(total, rel=1e-14, abs=1e-9)
    # arclength parametrisation: the polyline through fine samples converges to the same length
    s = np.linspace(0.0, cl.length_m, 200001)
    chord = np.linalg.norm(np.diff(cl.position(s), axis=0), axis=1).sum()
    assert chord == pytest.approx(cl.length_m, abs=2e-5 * cl.length_m / 400)
    assert cl.length_m >= chord


def test_unit_speed_and_tangent_is_derivative(ref):
    _, cl = ref
    s = np.random.default_rng(1).uniform(0.01, cl.length_m - 0.01, 400)
    h = 1e-4
    dp = (cl.position(s + h) - cl.position(s - h)) / (2 * h)
    # across a segment boundary the central difference mixes two pieces: skip those samples
    ok = np.abs(s[:, None] - cl.seg_s0[None, :]).min(axis=1) > 2 * h
    np.testing.assert_allclose(dp[ok], cl.tangent(s)[ok], atol=2e-7)
    np.testing.assert_allclose(np.linalg.norm(cl.tangent(s), axis=1), 1.0, atol=1e-14)


# ---------------------------------------------------------------------------------------------- bends
def test_bend_angle_between_tangents_equals_spec(ref):
    raw, cl = ref
    b = cl.bends
    bend_specs = [sg for sg in raw["segments"] if sg["type"] == "bend"]
    assert len(b["bend_id"]) == len(bend_specs)
    t0, t1 = cl.tangent(b["s_start_m"]), cl.tangent(b["s_end_m"])
    expected = np.radians([sg["angle_deg"] for sg in bend_specs])
    np.testing.assert_allclose(_angle(t0, t1), expected, atol=1e-9, rtol=0)
    np.testing.assert_allclose(b["angle_rad"], expected, atol=1e-15)
    # tangent is continuous at every segment joint (G1 curve)
    s = cl.seg_s0[1:]
    np.testing.assert_allclose(_angle(cl.tangent(s - 1e-9), cl.tangent(s)), 0.0, atol=1e-8)
    # bend end points in the label table are the centreline positions
    np.testing.assert_allclose(np.c_[b["start_e_m"], b["start_n_m"], b["start_u_m"]], cl.position(b["s_start_m"]),
                               atol=1e-12)
    np.testing.assert_allclose(np.c_[b["end_e_m"], b["end_n_m"], b["end_u_m"]], cl.position(b["s_end_m"]), atol=1e-12)


def test_curvature_is_inverse_radius_in_bends_and_zero_on_straights(ref):
    _, cl = ref
    for i in range(len(cl.seg_len)):
        s = cl.seg_s0[i] + cl.seg_len[i] * np.array([0.1, 0.5, 0.9])
        kappa = cl.curvature(s)
        # independent: second difference of the positions
        h = min(1e-2, 0.05 * cl.seg_len[i])
        kfd = np.linalg.norm(cl.position(s + h) - 2 * cl.position(s) + cl.position(s - h), axis=1) / h**2
        if cl.kind_bend[i]:
            np.testing.assert_allclose(kappa, 1.0 / cl.radius[i], rtol=1e-15)
            np.testing.assert_allclose(kfd, 1.0 / cl.radius[i], rtol=1e-4)
        else:
            assert np.all(kappa == 0.0)
            assert np.all(kfd < 1e-6)


def test_bend_directions_left_right_up_down():
    segs = [{"type": "straight", "length_m": 10.0}]
    for d in ["left", "right", "up", "down"]:
        spec = _spec(segs + [{"type": "bend", "angle_deg": 90.0, "radius_m": 2.0, "direction": d},
                             {"type": "straight", "length_m": 1.0}], heading=0.0)
        cl = Centreline(spec)
        t_end = cl.tangent(cl.length_m)[0]
        expect = {"left": [-1, 0, 0], "right": [1, 0, 0], "up": [0, 0, 1], "down": [0, 0, -1]}[d]
        np.testing.assert_allclose(t_end, expect, atol=1e-15)
        # exact closed form: end of the arc is 10 m north + R along the turn + R along the new tangent
        p_end = cl.position(10.0 + math.pi)[0]
        np.testing.assert_allclose(p_end, [0, 12.0, 0] + 2.0 * np.array(expect), atol=1e-13)


def test_track_closes_exactly_and_stays_level():
    cl = Centreline(load_spec(PIPES / "yang2012-track-v1" / "spec.yaml"))
    np.testing.assert_allclose(cl.position(cl.length_m)[0], [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(cl.tangent(cl.length_m)[0], [0, 1, 0], atol=1e-15)
    s = cl.stations()
    assert np.all(cl.position(s)[:, 2] == 0.0)
    lat, lon, h = cl.geodetic(s)
    assert np.all(np.abs(h) < 1e-9)
    # On the ellipsoid the same heading sequence does not close exactly: the west-going half circle
    # runs at higher latitude than the east-going one (by 84.39 m + 2 * R pi/4 on average), where a
    # metre east is more longitude (meridian convergence). The mismatch is therefore east-west and
    # ~ 2R tan(lat) dN / M = 1.45 mm: a property of the documented mapping, not integration error.
    m, n = geodesy.radii(lat[0])
    pred = 2 * 36.5 * math.tan(lat[0]) * (84.39 + 2 * 36.5 * math.pi / 4) / m
    de = (lon[-1] - lon[0]) * n * math.cos(lat[0])
    dn = (lat[-1] - lat[0]) * m
    assert de == pytest.approx(-pred, rel=0.02)
    assert abs(dn) < 0.02 * pred
    # the track is 168.78 m of straights plus two half circles of 36.5 m
    assert cl.length_m == pytest.approx(2 * 84.39 + 2 * math.pi * 36.5, abs=1e-12)
    hd, pt = cl.heading_pitch([10.0, 84.39 + 36.5 * math.pi / 2, 250.0])
    np.testing.assert_allclose(wrap_pi(hd - [0.0, 1.5 * math.pi, math.pi]), 0.0, atol=1e-12)
    np.testing.assert_allclose(pt, 0.0, atol=1e-15)


def test_many_segments_do_not_drift():
    # 100 km made of 1000 (left 90, right 90) zig-zags: the composition of exact rotations stays exact
    segs = []
    for _ in range(250):
        segs += [{"type": "straight", "length_m": 50.0},
                 {"type": "bend", "angle_deg": 90.0, "radius_m": 10.0, "direction": "left"},
                 {"type": "straight", "length_m": 50.0},
                 {"type": "bend", "angle_deg": 90.0, "radius_m": 10.0, "direction": "right"}]
    cl = _geometry_only(_spec(segs))      # geometry only: skip the geodetic ODE to keep the test fast
    # one unit: north 50, quarter left (-10 e, +10 n), west 50, quarter right (-10 e, +10 n)
    np.testing.assert_allclose(cl.p0[-1], [-250 * 70.0, 250 * 70.0, 0.0], atol=1e-8)
    assert cl.length_m == pytest.approx(250 * (100.0 + 10.0 * math.pi), rel=1e-14)
    F = cl.F0[-1]
    np.testing.assert_allclose(F, dcm_from_euler(0.0, 0.0, 0.0), atol=1e-12)


def _geometry_only(spec):
    import twin.pipeline as tp

    orig = tp.Centreline._integrate_geodetic
    try:
        tp.Centreline._integrate_geodetic = lambda self, rtol: None
        return tp.Centreline(spec)
    finally:
        tp.Centreline._integrate_geodetic = orig


# ---------------------------------------------------------------------------------------------- frame
def test_frame_is_orthonormal_rmf_and_roll_free_when_level(ref):
    _, cl = ref
    s = cl.stations()
    F = cl.frame(s)
    np.testing.assert_allclose(np.einsum("nji,njk->nik", F, F), np.broadcast_to(np.eye(3), F.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(F), 1.0, atol=1e-12)
    np.testing.assert_allclose(F[:, :, 0], cl.tangent(s), atol=1e-15)
    # rotation-minimising: the normals do not twist about the tangent (l' . u = 0)
    sm = 0.5 * (s[1:] + s[:-1])
    h = 1e-5
    dl = (cl.frame(sm + h)[:, :, 1] - cl.frame(sm - h)[:, :, 1]) / (2 * h)
    twist = np.einsum("ni,ni->n", dl, cl.frame(sm)[:, :, 2])
    assert np.max(np.abs(twist)) < 1e-7
    # where the pipe is level and l is horizontal, frame == roll-free dcm_from_euler(0, pitch, heading)
    hd, pt = cl.heading_pitch(s)
    level_l = np.abs(F[:, 2, 1]) < 1e-12
    assert level_l.mean() > 0.5
    np.testing.assert_allclose(F[level_l], dcm_from_euler(0.0, pt[level_l], hd[level_l]), atol=1e-12)


def test_hilly_frame_is_roll_free_everywhere():
    cl = Centreline(load_spec(PIPES / "hilly-10km-v1" / "spec.yaml"))
    assert cl.max_frame_roll_rad < 1e-12
    assert cl.length_m == pytest.approx(10000.0, abs=1e-3)
    hd, pt = cl.heading_pitch(cl.stations())
    assert np.degrees(np.max(np.abs(pt))) == pytest.approx(15.0, abs=1e-9)


# ---------------------------------------------------------------------------------------------- geodetic
@pytest.mark.parametrize("h0", [0.0, 800.0])
def test_10km_level_north_line_is_meridian_arc(h0):
    cl = Centreline(_spec([{"type": "straight", "length_m": 10000.0}], lat=41.736, h=h0, heading=0.0))
    s = np.linspace(0.0, 10000.0, 11)
    lat, lon, h = cl.geodetic(s)
    assert np.max(np.abs(h - h0)) < 1e-9                      # constant ellipsoidal height
    assert np.max(np.abs(lon - lon[0])) < 1e-15               # on the meridian
    arc = np.array([quad(lambda x: geodesy.radii(x)[0] + h0, lat[0], la, epsabs=1e-7, epsrel=1e-13)[0]
                    for la in lat])
    np.testing.assert_allclose(arc, s, atol=1e-3)             # 10 km of meridian (at height h0) to 1 mm
    if h0 == 0.0:
        m = geodesy.meridian_arc(lat) - geodesy.meridian_arc(lat[0])
        assert abs(m[-1] - 10000.0) < 1e-3
        np.testing.assert_allclose(m, s, atol=1e-3)


def test_100km_level_east_line_keeps_height_and_latitude():
    lat0 = math.radians(41.736)
    cl = Centreline(_spec([{"type": "straight", "length_m": 100000.0}], h=37.0, heading=90.0))
    lat, lon, h = cl.geodetic(np.linspace(0, 1e5, 6))
    assert np.max(np.abs(h - 37.0)) < 1e-9
    assert np.max(np.abs(lat - lat0)) < 1e-14                 # heading east = along the parallel
    _, n = geodesy.radii(lat0)
    assert (lon[-1] - lon[0]) * (n + 37.0) * math.cos(lat0) == pytest.approx(1e5, abs=1e-3)
    # a tangent plane would have climbed d^2 / (2 R) = 785 m: the pipe follows the ground instead
    _, _, h_plane = geodesy.enu_offset_to_geodetic(lat0, cl.spec.launch.lon_rad, 37.0, np.array([1e5, 0, 0]))
    assert h_plane - 37.0 == pytest.approx(1e10 / (2 * (n + 37.0)), rel=0.01)


def test_geodetic_slope_and_short_range_agreement_with_tangent_plane():
    # a 1 km line at +5 degrees grade: h rises by L sin(theta), the ground distance is L cos(theta)
    cl = Centreline(_spec([{"type": "straight", "length_m": 1000.0}], h=10.0, heading=30.0, pitch=5.0))
    lat, lon, h = cl.geodetic([0.0, 1000.0])
    th = math.radians(5.0)
    assert h[1] - h[0] == pytest.approx(1000.0 * math.sin(th), abs=1e-8)
    d = geodesy.horizontal_distance_m(lat[0], lon[0], lat[1], lon[1], h=0.5 * (h[0] + h[1]))
    assert d == pytest.approx(1000.0 * math.cos(th), abs=1e-3)
    # a level 1 km line: the tangent-plane ENU point lies d^2 / (2 R_az) above the ground-following
    # end point. Horizontally the ground-following line keeps its heading (a rhumb line) while the
    # tangent-plane chord is a geodesic whose azimuth turns by sin(psi) tan(lat) / N per metre
    # (meridian convergence): the two ends are d^2 sin(psi) tan(lat) / (2 N) apart (3.5 cm here).
    cl = Centreline(_spec([{"type": "straight", "length_m": 1000.0}], h=10.0, heading=30.0))
    lat, lon, h = cl.geodetic([0.0, 1000.0])
    p = cl.position(1000.0)[0]
    lat_p, lon_p, h_p = geodesy.enu_offset_to_geodetic(lat[0], lon[0], h[0], p)
    m, n = geodesy.radii(lat[0])
    az = math.radians(30.0)
    r_az = 1.0 / (math.cos(az) ** 2 / (m + 10.0) + math.sin(az) ** 2 / (n + 10.0))
    assert h_p - h[1] == pytest.approx(1e6 / (2 * r_az), rel=1e-3)
    lateral = geodesy.horizontal_distance_m(lat_p, lon_p, lat[1], lon[1])
    assert lateral == pytest.approx(1e6 * math.sin(az) * math.tan(lat[0]) / (2 * n), rel=0.02)


def test_geodetic_of_launch_and_world_to_geodetic_round_trip(ref):
    _, cl = ref
    L = cl.spec.launch
    lat, lon, h = cl.geodetic(0.0)
    assert (lat[0], lon[0], h[0]) == (L.lat_rad, L.lon_rad, L.h_m)
    rng = np.random.default_rng(7)
    s = np.sort(rng.uniform(0, cl.length_m, 300))
    F = cl.frame(s)
    ang = rng.uniform(0, 2 * np.pi, len(s))
    rad = rng.uniform(0, 0.14, len(s))
    off = rad[:, None] * (np.cos(ang)[:, None] * F[:, :, 1] + np.sin(ang)[:, None] * F[:, :, 2])
    pts = cl.position(s) + off
    # the nearest station of a point in the bore's normal plane is s itself
    np.testing.assert_allclose(cl.nearest_s(pts), s, atol=1e-9)
    np.testing.assert_allclose(cl.nearest_s(pts, s_hint=s + rng.uniform(-2, 2, len(s))), s, atol=1e-9)
    got = cl.world_to_geodetic(pts, s_hint=s)
    want = geodesy.enu_offset_to_geodetic(*cl.geodetic(s), off)
    np.testing.assert_allclose(np.c_[got[:2]], np.c_[want[:2]], rtol=0, atol=1e-13)
    np.testing.assert_allclose(got[2], want[2], rtol=0, atol=1e-8)
    # on the centreline the map is geodetic(s) (to the ECEF round-off of a nanometre)
    got = cl.world_to_geodetic(cl.position(s))
    want = cl.geodetic(s)
    np.testing.assert_allclose(np.c_[got[:2]], np.c_[want[:2]], rtol=0, atol=1e-14)
    np.testing.assert_allclose(got[2], want[2], rtol=0, atol=1e-8)


def test_nearest_s_uses_hint_where_the_pipe_comes_back():
    # hairpin: the return leg passes 1 m from the outgoing leg; the hint picks the right one
    spec = _spec([{"type": "straight", "length_m": 100.0},
                  {"type": "bend", "angle_deg": 180.0, "radius_m": 0.5, "direction": "left"},
                  {"type": "straight", "length_m": 100.0}])
    cl = _geometry_only(spec)
    p = np.array([[-0.45, 50.0, 0.0]])                       # outgoing leg at x=0, return leg at x=-1
    assert cl.nearest_s(p)[0] == pytest.approx(50.0, abs=1e-12)
    s_back = 100.0 + 0.5 * math.pi + 50.0
    assert cl.nearest_s(p, s_hint=s_back - 0.3)[0] == pytest.approx(s_back, abs=1e-12)
    # a long trajectory with hints is answered exactly and vectorised
    s = np.linspace(0, cl.length_m, 20001)
    np.testing.assert_allclose(cl.nearest_s(cl.position(s), s_hint=s - 0.01), s, atol=1e-9)


def test_extension_beyond_the_ends():
    cl = Centreline(load_spec(PIPES / "bends-v1" / "spec.yaml"))
    np.testing.assert_allclose(cl.position(-2.0)[0], [-2.0, 0.0, 0.0], atol=1e-12)
    assert cl.curvature([-1.0, cl.length_m + 1.0]).tolist() == [0.0, 0.0]
    lat, lon, h = cl.geodetic([-2.0])
    want = geodesy.enu_offset_to_geodetic(cl.spec.launch.lat_rad, cl.spec.launch.lon_rad, cl.spec.launch.h_m,
                                          np.array([-2.0, 0.0, 0.0]))
    np.testing.assert_allclose([lat[0], lon[0], h[0]], want, atol=1e-13)


# ---------------------------------------------------------------------------------------------- labels
def test_labels_sections_and_friction():
    cl = Centreline(load_spec(PIPES / "bends-v1" / "spec.yaml"))
    for name in ("bends", "welds", "friction_zones"):
        validate(name, getattr(cl, name))
    validate("centreline", cl.centreline_table())
    w = cl.welds
    np.testing.assert_allclose(np.diff(w["s_m"]), 12.0, atol=1e-12)
    assert w["s_m"][0] == 12.0 and w["s_m"][-1] < cl.length_m
    assert set(cl.bends["direction"]) == {"left", "right", "up", "down", "roll"}
    np.testing.assert_allclose(cl.bends["plane_roll_rad"][cl.bends["direction"] == "roll"], math.radians(30.0))
    z = cl.friction_zones
    assert z["s_start_m"].tolist() == [255.0] and z["s_end_m"].tolist() == [270.0] and z["friction"].tolist() == [0.05]
    assert cl.friction_at([254.999, 255.0, 269.999, 270.0]).tolist() == [1.0, 0.05, 0.05, 1.0]
    sec = cl.section_bounds()
    edges = np.array([(a, b) for a, b, _ in sec])
    assert edges[0, 0] == 0.0 and edges[-1, 1] == cl.length_m
    np.testing.assert_array_equal(edges[1:, 0], edges[:-1, 1])           # contiguous
    assert np.all(edges[:, 1] - edges[:, 0] <= cl.spec.mesh.chunk_m + 1e-9)
    for a, b, mu in sec:                                                  # one segment, one friction each
        assert cl.segment_index(a + 1e-9)[0] == cl.segment_index(b - 1e-9)[0]
        assert cl.friction_at(a + 1e-9)[0] == cl.friction_at(b - 1e-9)[0] == mu
    assert {255.0, 270.0} <= set(edges.ravel().tolist())


def test_committed_label_files_match_the_geometry():
    folder = PIPES / "bends-v1"
    cl = Centreline(load_spec(folder / "spec.yaml"))
    b = read_table(folder / "labels" / "bends.parquet", "bends")
    np.testing.assert_allclose(b["s_end_m"], cl.bends["s_end_m"], atol=1e-12)
    c = read_table(folder / "centreline.parquet", "centreline")
    lat, lon, h = cl.geodetic(c["s_m"])
    np.testing.assert_allclose(c["lat_rad"], lat, atol=1e-14)
    np.testing.assert_allclose(c["height_m"], h, atol=1e-9)
    np.testing.assert_allclose(np.c_[c["e_m"], c["n_m"], c["u_m"]], cl.position(c["s_m"]), atol=1e-12)


def test_scalar_fast_path_matches_vector_path(ref):
    # one-point calls (every physics step) take a plain-float path; it must agree with the arrays
    _, cl = ref
    rng = np.random.default_rng(11)
    s = rng.uniform(-1.0, cl.length_m + 1.0, 300)
    pts = cl.position(s) + 0.05 * rng.normal(size=(300, 3))
    hint = s + rng.uniform(-1.0, 1.0, 300)
    one_p = np.array([cl.position(float(x))[0] for x in s])
    one_t = np.array([cl.tangent(np.array([x]))[0] for x in s])
    i, sig, ext = cl._local(s)
    pv, tv, _ = cl._eval(i, sig)
    np.testing.assert_allclose(one_p, pv + ext[:, None] * tv, atol=1e-12)
    np.testing.assert_allclose(one_t, tv, atol=1e-15)
    one_s = np.array([cl.nearest_s(pts[k:k + 1], s_hint=hint[k])[0] for k in range(len(s))])
    np.testing.assert_allclose(one_s, cl.nearest_s(pts, s_hint=hint), atol=1e-9)
    # the float-only entry the twin's monitor calls (plain tuples in, a float out)
    one_f = np.array([cl.nearest_s1(tuple(pts[k].tolist()), float(hint[k])) for k in range(len(s))])
    np.testing.assert_allclose(one_f, cl.nearest_s(pts, s_hint=hint), atol=1e-9)


def test_zone_boundary_near_a_segment_end_snaps_to_it():
    spec = _spec([{"type": "straight", "length_m": 10.0},
                  {"type": "bend", "angle_deg": 90.0, "radius_m": 2.0, "direction": "left"},
                  {"type": "straight", "length_m": 10.0}],
                 friction_zones=[{"start_m": 9.9995, "length_m": 5.0, "friction": 0.1}])
    cl = _geometry_only(spec)
    sec = cl.section_bounds()
    starts = [a for a, _, _ in sec]
    assert 10.0 in starts and 9.9995 not in starts
    for a, b, mu in sec:
        assert cl.segment_index(a + 1e-9)[0] == cl.segment_index(b - 1e-9)[0]
    assert [mu for a, _, mu in sec if a == 10.0] == [0.1]
