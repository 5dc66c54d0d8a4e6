"""Client-side pieces that need no server: values, quaternions, wire parsing, frames."""

import io
import math

import numpy as np
import pytest
from PIL import Image

import dfm
from dfm._stubs import pb
from dfm._values import components
from dfm.client import _pack_points, _pack_points_repeated, _points_array, _unpack_distances
from dfm.scene import _quat_mul, axis_angle_quat


def test_components():
    assert components(2, 1, "x") == [2.0]
    assert components([2], 1, "x") == [2.0]
    assert components(np.array([1, 2, 3]), 3, "x") == [1.0, 2.0, 3.0]
    assert components((np.float32(1), 2, 3.5), 3, "x") == [1.0, 2.0, 3.5]
    with pytest.raises(ValueError):
        components(1.0, 3, "x")
    with pytest.raises(ValueError):
        components([1, 2, 3, 4], 3, "x")
    with pytest.raises(TypeError):
        components("abc", 3, "x")
    with pytest.raises(TypeError):
        components([1, "2", 3], 3, "x")
    with pytest.raises(TypeError):
        components(None, 1, "x")


def test_quaternions():
    q = axis_angle_quat("y", 90)
    assert q == pytest.approx((0, math.sqrt(0.5), 0, math.sqrt(0.5)))
    assert axis_angle_quat((0, 5, 0), 90) == pytest.approx(q)
    assert _quat_mul(q, q) == pytest.approx(axis_angle_quat("y", 180))
    identity = (0, 0, 0, 1)
    assert _quat_mul(identity, q) == pytest.approx(q)
    with pytest.raises(ValueError):
        axis_angle_quat("w", 10)


def test_distance_wire_format_round_trip():
    pts = np.arange(30, dtype=np.float32).reshape(10, 3)
    msg = pb.DistanceRequest.FromString(_pack_points(pts))
    assert msg.points_f32 == pts.astype("<f4").tobytes() and not msg.want_node_ids
    assert len(msg.points) == 0
    assert pb.DistanceRequest.FromString(_pack_points(pts, want_ids=True)).want_node_ids
    assert pb.DistanceRequest.FromString(_pack_points(pts[:0], want_ids=False)) == \
        pb.DistanceRequest()
    old = pb.DistanceRequest.FromString(_pack_points_repeated(pts))
    assert list(old.points) == list(pts.reshape(-1)) and old.points_f32 == b""
    # Replies in either form.
    ids = [0, 1, 127, 128, 300000, 2**32 - 1]
    resp = pb.DistanceResponse(distances=[0.5, -1, 2, 3, 4, 5], node_ids=ids, scene_revision=7)
    d, i = _unpack_distances(resp.SerializeToString())
    assert d.tolist() == [0.5, -1, 2, 3, 4, 5]
    assert i.tolist() == ids
    d, i = _unpack_distances(pb.DistanceResponse(distances=[1.0]).SerializeToString())
    assert d.tolist() == [1.0] and i.size == 0
    packed = pb.DistanceResponse(
        distances_f32=np.array([0.5, -1, 2, 3, 4, 5], "<f4").tobytes(),
        node_ids_u32=np.array(ids, "<u4").tobytes(), scene_revision=7)
    d, i = _unpack_distances(packed.SerializeToString())
    assert d.tolist() == [0.5, -1, 2, 3, 4, 5] and i.tolist() == ids
    d, i = _unpack_distances(pb.DistanceResponse(
        distances_f32=np.array([2.5], "<f4").tobytes()).SerializeToString())
    assert d.tolist() == [2.5] and i.size == 0
    with pytest.raises(ValueError, match="not whole float32"):
        _unpack_distances(pb.DistanceResponse(distances_f32=b"abcde").SerializeToString())


def test_points_are_converted_once_to_float32():
    p64 = np.array([[1.5, 2.25, -3.0]], dtype=np.float64)
    out = _points_array(p64)
    assert out.dtype == np.dtype("<f4") and out.flags.c_contiguous and out.shape == (1, 3)
    assert out.tolist() == [[1.5, 2.25, -3.0]]
    assert _points_array(np.asfortranarray(np.ones((4, 3)))).flags.c_contiguous
    assert _points_array([(1, 2, 3)]).tolist() == [[1, 2, 3]]
    with pytest.raises(ValueError, match="array of numbers"):
        _points_array([["a", "b", "c"]])
    with pytest.raises(ValueError, match="shape"):
        _points_array(np.zeros((3,)))


def test_frame_decodes_raw_and_png():
    rgb = np.random.default_rng(0).integers(0, 256, size=(4, 5, 3), dtype=np.uint8)
    raw = dfm.Frame(pb.Frame(width=5, height=4, encoding=pb.ENCODING_RAW_RGB,
                             data=rgb.tobytes()))
    assert np.array_equal(raw.image, rgb)
    buf = io.BytesIO()
    Image.fromarray(rgb).save(buf, format="PNG")
    png = dfm.Frame(pb.Frame(width=5, height=4, encoding=pb.ENCODING_PNG, data=buf.getvalue()))
    assert np.array_equal(png.image, rgb)
    assert png._repr_png_() == buf.getvalue()
    bad = dfm.Frame(pb.Frame(width=5, height=4, encoding=pb.ENCODING_RAW_RGB, data=b"xx"))
    with pytest.raises(ValueError):
        bad.image


def test_error_classes():
    import grpc
    from dfm.errors import error_for
    e = error_for(grpc.StatusCode.NOT_FOUND, "no node 7")
    assert isinstance(e, dfm.NotFound) and isinstance(e, dfm.DfmError)
    assert str(e) == "no node 7" and e.code == grpc.StatusCode.NOT_FOUND
    assert type(error_for(grpc.StatusCode.UNAUTHENTICATED, "x")) is dfm.Unauthenticated
    assert type(error_for(grpc.StatusCode.FAILED_PRECONDITION, "x")) is dfm.FailedPrecondition


def test_stubs_dir_error_names_both_places(tmp_path):
    import subprocess
    import sys
    from conftest import REPO
    # A copy of the package outside the repository, DFM_STUBS_DIR naming an empty folder:
    # neither place holds the stubs.
    env = {"DFM_STUBS_DIR": str(tmp_path), "PATH": "/usr/bin:/bin"}
    pkg = tmp_path / "pkg"
    (pkg / "dfm").mkdir(parents=True)
    for f in (REPO / "python_client" / "dfm").glob("*.py"):
        (pkg / "dfm" / f.name).write_text(f.read_text())
    code = "import sys; sys.path.insert(0, %r); import dfm" % str(pkg)
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode != 0
    assert "ImportError" in r.stderr
    assert "DFM_STUBS_DIR" in r.stderr and str(tmp_path) in r.stderr
    assert "build" in r.stderr
