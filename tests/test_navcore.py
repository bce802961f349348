import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from navcore import geodesy as gd, rotations as rot, schema
from navcore.errors import InputError
from navcore.seeds import stream


def test_euler_dcm_roundtrip_and_meaning():
    rng = np.random.default_rng(1)
    r, p, h = rng.uniform(-3, 3, 50), rng.uniform(-1.5, 1.5, 50), rng.uniform(0, 6.28, 50)
    c = rot.dcm_from_euler(r, p, h)
    r2, p2, h2 = rot.euler_from_dcm(c)
    assert np.allclose(rot.wrap_pi(r2 - r), 0, atol=1e-12)
    assert np.allclose(p2, p, atol=1e-12)
    assert np.allclose(rot.wrap_pi(h2 - h), 0, atol=1e-12)
    # heading 90 deg (east), level: body x points east
    c = rot.dcm_from_euler(0.0, 0.0, np.pi / 2)
    assert np.allclose(c @ [1, 0, 0], [1, 0, 0], atol=1e-15)
    # pitch nose up: forward gets +up component
    c = rot.dcm_from_euler(0.0, 0.1, 0.0)
    assert (c @ [1, 0, 0])[2] > 0
    # roll right side down: body -y (right) gets negative up
    c = rot.dcm_from_euler(0.1, 0.0, 0.0)
    assert (c @ [0, -1, 0])[2] < 0


def test_quaternion_matches_scipy_scalar_last():
    rng = np.random.default_rng(2)
    q = rot.quat_normalize(rng.normal(size=(20, 4)))
    assert np.allclose(rot.dcm_from_quat(q), Rotation.from_quat(q).as_matrix(), atol=1e-13)
    q2 = rot.quat_from_dcm(rot.dcm_from_quat(q))
    assert np.allclose(np.abs(np.sum(q2 * q, axis=1)), 1, atol=1e-12)
    v = rng.normal(size=(20, 3)) * 0.5
    assert np.allclose(rot.quat_from_rotvec(v), Rotation.from_rotvec(v).as_quat() * np.sign(Rotation.from_rotvec(v).as_quat()[:, 3:]), atol=1e-13)
    assert np.allclose(rot.rotvec_from_quat(rot.quat_from_rotvec(v)), v, atol=1e-12)
    a, b = q[:10], q[10:]
    assert np.allclose(rot.dcm_from_quat(rot.quat_multiply(a, b)),
                       rot.dcm_from_quat(a) @ rot.dcm_from_quat(b), atol=1e-13)


def test_geodesy_roundtrips():
    lat, lon, h = np.deg2rad(41.736), np.deg2rad(123.244), 55.0
    xyz = gd.geodetic_to_ecef(lat, lon, h)
    lat2, lon2, h2 = gd.ecef_to_geodetic(xyz)
    assert abs(lat2 - lat) < 1e-13 and abs(lon2 - lon) < 1e-13 and abs(h2 - h) < 1e-7
    d = np.array([10.0, -20.0, 3.0])
    la, lo, hh = gd.enu_offset_to_geodetic(lat, lon, h, d)
    assert np.allclose(gd.geodetic_to_enu(la, lo, hh, lat, lon, h), d, atol=1e-8)
    # meridian arc derivative is M
    m, _ = gd.radii(lat)
    e = 1e-6
    assert abs((gd.meridian_arc(lat + e) - gd.meridian_arc(lat - e)) / (2 * e) - m) < 1e-3
    # normal gravity at equator/pole
    assert abs(gd.normal_gravity(0.0, 0.0) - 9.7803253359) < 1e-10
    assert abs(gd.normal_gravity(np.pi / 2, 0.0) - 9.8321849378) < 1e-8


def test_seed_streams_are_named_and_independent():
    a = stream(7, "imu").normal(size=5)
    b = stream(7, "imu").normal(size=5)
    c = stream(7, "odometer").normal(size=5)
    assert np.array_equal(a, b) and not np.allclose(a, c)


def _imu(n=10):
    t = np.arange(n) * 0.005
    d = {"time_s": t}
    for p in ("gyro", "accel", "dtheta", "dvel"):
        u = {"gyro": "_radps", "accel": "_mps2", "dtheta": "_rad", "dvel": "_mps"}[p]
        for a in "xyz":
            d[f"{p}_{a}{u}"] = np.zeros(n)
    return d


def test_schema_roundtrip_and_metadata(tmp_path):
    p = schema.write_table(tmp_path / "imu.parquet", "imu", _imu(), metadata={"rate_hz": 200})
    back = schema.read_table(p, "imu")
    assert np.array_equal(back["time_s"], _imu()["time_s"])
    assert schema.read_metadata(p)["rate_hz"] == 200
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize("breaker, field, row", [
    (lambda d: d.pop("gyro_x_radps"), "gyro_x_radps", None),
    (lambda d: d.__setitem__("time_s", np.r_[0, 1, 1, 2, 3, 4, 5, 6, 7, 8.0]), "time_s", 2),
    (lambda d: d.__setitem__("time_s", np.r_[0, 1, 2, 1.5, 3, 4, 5, 6, 7, 8.0]), "time_s", 3),
    (lambda d: d["accel_z_mps2"].__setitem__(4, np.nan), "accel_z_mps2", 4),
    (lambda d: d.__setitem__("dvel_y_mps", np.zeros(10, dtype=np.int64)), "dvel_y_mps", None),
])
def test_schema_errors_name_file_column_row(tmp_path, breaker, field, row):
    d = _imu()
    breaker(d)
    with pytest.raises(InputError) as ei:
        schema.validate("imu", d, path=tmp_path / "x.parquet")
    msg = str(ei.value)
    assert "\n" not in msg and field in msg and "x.parquet" in msg
    if row is not None:
        assert f"row {row}" in msg


def test_newer_schema_version_refused(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    t = pa.table({k: v for k, v in _imu().items()}).replace_schema_metadata(
        {b"pigtwin.schema_version": b"99", b"pigtwin.table": b"imu"})
    pq.write_table(t, tmp_path / "new.parquet")
    with pytest.raises(InputError, match="schema_version 99"):
        schema.read_table(tmp_path / "new.parquet")


def test_truncated_file_is_one_line_error(tmp_path):
    p = schema.write_table(tmp_path / "imu.parquet", "imu", _imu())
    raw = p.read_bytes()
    p.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(InputError) as ei:
        schema.read_table(p)
    assert "\n" not in str(ei.value) and "imu.parquet" in str(ei.value)


def test_atomic_write_leaves_old_file_on_crash(tmp_path):
    p = tmp_path / "a.json"
    schema.write_json_atomic(p, {"x": 1})
    with pytest.raises(RuntimeError):
        with schema.atomic_path(p) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash")
    assert p.read_text().strip().startswith("{") and not list(tmp_path.glob(".*.tmp"))


def test_atomic_files_get_normal_permissions(tmp_path):
    import os
    p = schema.write_json_atomic(tmp_path / "p.json", {"a": 1})
    umask = os.umask(0)
    os.umask(umask)
    assert (p.stat().st_mode & 0o777) == (0o666 & ~umask)


def test_compiled_helpers_match_the_numpy_ones():
    """navcore.nbgeo (the one numba copy) against navcore.geodesy / navcore.rotations."""
    from navcore import nbgeo
    rng = np.random.default_rng(4)
    for _ in range(50):
        lat, h = rng.uniform(-1.5, 1.5), rng.uniform(-500, 5000)
        m, n = nbgeo.radii_nb(lat)
        mr, nr = gd.radii(lat)
        assert abs(m - mr) < 1e-8 * mr and abs(n - nr) < 1e-8 * nr
        assert abs(nbgeo.normal_gravity_nb(lat, h) - gd.normal_gravity(lat, h)) < 1e-13
        assert np.allclose(nbgeo.earth_rate_nb(lat), gd.earth_rate_n(lat)[1:], rtol=1e-15, atol=0)
        p, q = rot.quat_normalize(rng.normal(size=4)), rot.quat_normalize(rng.normal(size=4))
        assert np.allclose(nbgeo.quat_mul_nb(*p, *q), rot.quat_multiply(p, q), rtol=0, atol=1e-15)
        c = np.array(nbgeo.dcm_nb(*p)).reshape(3, 3)
        assert np.allclose(c, rot.dcm_from_quat(p), atol=1e-15)
        C = np.zeros((3, 3))
        nbgeo.dcm_into_nb(p, C)
        assert np.array_equal(C, c)
        assert np.allclose(nbgeo.euler_nb(*p), np.array(rot.euler_from_dcm(c)), atol=1e-12)
        for scale in (1e-8, 1e-3, 0.5):
            v = rng.normal(size=3) * scale
            assert np.allclose(nbgeo.quat_from_rotvec_nb(*v), rot.quat_from_rotvec(v), rtol=1e-14, atol=1e-16)
            R = np.zeros((3, 3))
            nbgeo.rotvec_dcm_into_nb(*v, R)
            assert np.allclose(R, rot.dcm_from_quat(rot.quat_from_rotvec(v)), atol=1e-15)
            q1 = p.copy()
            nbgeo.quat_rotvec_left_nb(q1, *v)
            q2 = rot.quat_normalize(rot.quat_multiply(rot.quat_from_rotvec(v), p))
            q2 = q2 if q2[3] >= 0 else -q2
            assert np.allclose(q1, q2, atol=1e-15)
