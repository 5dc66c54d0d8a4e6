"""client.distance and client.distance_and_nodes, and the QueryDistance wire forms."""

import math

import grpc
import numpy as np
import pytest

import dfm
import dfm.client
import dfm.errors
from dfm._stubs import pb


def test_distance_of_a_sphere(client):
    client.scene.sphere(radius=1.5)
    d = client.distance([[6, 1, 0], [-0.5, -0.5, 0], [0, 1.5, 0]])
    assert isinstance(d, np.ndarray) and d.dtype == np.float32 and d.shape == (3,)
    assert d == pytest.approx([4.5828, -0.7929, 0.0], abs=1e-4)


def test_distance_accepts_lists_tuples_and_float64(client):
    client.scene.sphere(radius=1.0)
    assert client.distance(((2, 0, 0),))[0] == pytest.approx(1.0, abs=1e-5)
    pts = np.array([[0, 3, 0], [0, 0, -4]], dtype=np.float64)
    assert client.distance(pts) == pytest.approx([2.0, 3.0], abs=1e-5)
    assert client.distance(pts.T.copy().T) == pytest.approx([2.0, 3.0], abs=1e-5)  # F order
    assert client.distance(np.zeros((0, 3))).shape == (0,)


@pytest.mark.parametrize("bad", [[1, 2, 3], [[1, 2]], np.zeros((2, 4)), np.zeros((2, 3, 1)),
                                 [["a", "b", "c"]], 5.0])
def test_bad_points_shape_is_value_error(client, bad):
    with pytest.raises(ValueError):
        client.distance(bad)


def test_distance_and_nodes(client):
    scene = client.scene
    left = scene.sphere(radius=0.5, name="left")
    left.translate(-2, 0, 0)
    right = scene.box(size=(1, 1, 1), name="right")
    right.translate(2, 0, 0)
    d, ids = client.distance_and_nodes([[-2, 0, 0], [2.0, 0, 0], [-3, 0, 0], [3, 0, 0]])
    assert ids.dtype == np.uint32 and ids.shape == (4,)
    assert d == pytest.approx([-0.5, -0.5, 0.5, 0.5], abs=1e-4)
    assert list(ids) == [left.id, right.id, left.id, right.id]


def test_distance_follows_edits(client):
    s = client.scene.sphere(radius=1.0)
    assert client.distance([[3, 0, 0]])[0] == pytest.approx(2.0, abs=1e-5)
    s.set(radius=2.5)
    assert client.distance([[3, 0, 0]])[0] == pytest.approx(0.5, abs=1e-5)


class _CountingRaw:
    """Wraps the client's raw QueryDistance callable, recording each request's size."""

    def __init__(self, raw, calls):
        self._raw = raw
        self._calls = calls

    def __call__(self, request, **kw):
        self._calls.append(len(request))
        return self._raw(request, **kw)

    def future(self, request, **kw):
        self._calls.append(len(request))
        return self._raw.future(request, **kw)


def test_large_queries_are_split(client, monkeypatch):
    client.scene.sphere(radius=1.0)
    calls = []
    monkeypatch.setattr(client, "_query_distance_raw", _CountingRaw(client._query_distance_raw,
                                                                    calls))
    monkeypatch.setattr(dfm.client, "POINTS_PER_CHUNK", 1000)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-3, 3, size=(2500, 3)).astype(np.float32)
    d = client.distance(pts)
    assert len(calls) == 3
    assert d == pytest.approx(np.linalg.norm(pts, axis=1) - 1.0, abs=1e-4)


def test_more_than_the_request_limit_of_points(client):
    client.scene.sphere(radius=1.0)
    n = dfm.MAX_POINTS_PER_REQUEST + 3
    assert dfm.MAX_POINTS_PER_REQUEST == 1_048_576
    pts = np.zeros((n, 3), np.float32)
    pts[:, 0] = np.linspace(-4, 4, n, dtype=np.float32)
    d, ids = client.distance_and_nodes(pts)
    assert d.shape == (n,)
    assert d[[0, n // 2, -1]] == pytest.approx([3.0, np.abs(pts[n // 2, 0]) - 1.0, 3.0],
                                               abs=1e-4)
    assert np.all(ids != 0)
    assert np.max(np.abs(d - (np.abs(pts[:, 0]) - 1.0))) < 1e-4


def test_empty_scene_is_far_everywhere(client):
    d, ids = client.distance_and_nodes([[0, 0, 0], [1, 2, 3]])
    assert np.all(d > 10) and list(ids) == [0, 0]


def test_distance_uses_the_thesis_sphere_numbers(client):
    # §3.3: sphere r = 1.5, d(6, 1, 0) ≈ 4.58
    client.scene.sphere(radius=1.5)
    assert client.distance([[6, 1, 0]])[0] == pytest.approx(math.sqrt(37) - 1.5, abs=1e-5)


def test_request_over_the_point_limit_is_refused_by_the_server(client, monkeypatch):
    client.scene.sphere()
    monkeypatch.setattr(dfm.client, "POINTS_PER_CHUNK", dfm.MAX_POINTS_PER_REQUEST + 1)
    monkeypatch.setattr(dfm.client, "MAX_POINTS_PER_REQUEST", dfm.MAX_POINTS_PER_REQUEST + 1)
    with pytest.raises(dfm.InvalidArgument, match="at most 1048576 points per query; got 1048577"):
        client.distance(np.zeros((dfm.MAX_POINTS_PER_REQUEST + 1, 3)))


def test_non_finite_points_are_invalid(client):
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(dfm.InvalidArgument, match="point 1 has a non-finite coordinate"):
            client.distance([[0, 0, 0], [bad, 0, 0]])
    # A float64 beyond float32's range becomes infinite in the conversion: refused too.
    with pytest.raises(dfm.InvalidArgument, match="point 0 has a non-finite"):
        client.distance(np.array([[1e300, 0, 0]]))


# -- the packed wire form (DistanceRequest.points_f32) ---------------------------------

def _raw_query(client, request: "pb.DistanceRequest") -> "pb.DistanceResponse":
    """One QueryDistance call with a hand-made request, its reply parsed by protobuf."""
    try:
        raw = client._query_distance_raw(request.SerializeToString(), timeout=30)
    except grpc.RpcError as e:
        raise dfm.errors.from_rpc_error(e) from None
    return pb.DistanceResponse.FromString(raw)


# §3.3's sphere (r = 1.5) at hand-computed points: sqrt(37) - 1.5, |(-.5, -.5, 0)| - 1.5,
# on the surface, and 3 units out along z.
_SPHERE_POINTS = [[6, 1, 0], [-0.5, -0.5, 0], [0, 1.5, 0], [0, 0, 4.5]]
_SPHERE_DISTANCES = [math.sqrt(37) - 1.5, math.sqrt(0.5) - 1.5, 0.0, 3.0]


def test_packed_and_repeated_forms_give_the_hand_computed_distances(client):
    client.scene.sphere(radius=1.5)
    pts = np.array(_SPHERE_POINTS, "<f4")
    packed = _raw_query(client, pb.DistanceRequest(points_f32=pts.tobytes()))
    repeated = _raw_query(client, pb.DistanceRequest(points=pts.reshape(-1).tolist()))
    d_packed = np.frombuffer(packed.distances_f32, "<f4")
    assert d_packed == pytest.approx(_SPHERE_DISTANCES, abs=1e-5)
    assert list(repeated.distances) == d_packed.tolist()  # bit for bit the same evaluator
    # Each form answers in its own fields; the packed one sends no ids unless asked.
    assert len(packed.distances) == 0 and len(packed.node_ids) == 0
    assert packed.node_ids_u32 == b""
    assert repeated.distances_f32 == b"" and len(repeated.node_ids) == 4
    assert packed.scene_revision == repeated.scene_revision == client.info()["scene_revision"]
    assert client.distance(_SPHERE_POINTS) == pytest.approx(_SPHERE_DISTANCES, abs=1e-5)


def test_packed_form_returns_node_ids_when_asked(client):
    scene = client.scene
    left = scene.sphere(radius=0.5, name="left")
    left.translate(-2, 0, 0)
    right = scene.box(size=(1, 1, 1), name="right")
    right.translate(2, 0, 0)
    pts = np.array([[-2, 0, 0], [2, 0, 0], [-3, 0, 0]], "<f4")
    r = _raw_query(client, pb.DistanceRequest(points_f32=pts.tobytes(), want_node_ids=True))
    assert np.frombuffer(r.node_ids_u32, "<u4").tolist() == [left.id, right.id, left.id]
    assert np.frombuffer(r.distances_f32, "<f4") == pytest.approx(
        [-0.5, -0.5, 0.5], abs=1e-4)
    d, ids = client.distance_and_nodes(pts)
    assert ids.tolist() == [left.id, right.id, left.id]
    assert d.tolist() == np.frombuffer(r.distances_f32, "<f4").tolist()


@pytest.mark.parametrize("length", [1, 11, 13, 24 + 5])
def test_bad_byte_lengths_are_refused_and_change_nothing(client, length):
    client.scene.sphere(radius=1.0)
    before = client.info()["scene_revision"], client.dumps()
    with pytest.raises(dfm.InvalidArgument, match=f"got {length} bytes, not a multiple of 12"):
        _raw_query(client, pb.DistanceRequest(points_f32=bytes(length)))
    assert (client.info()["scene_revision"], client.dumps()) == before
    assert client.distance([[3, 0, 0]])[0] == pytest.approx(2.0, abs=1e-5)  # still serving


def test_both_forms_in_one_request_are_refused(client):
    with pytest.raises(dfm.InvalidArgument, match="not both"):
        _raw_query(client, pb.DistanceRequest(points=[0, 0, 0],
                                              points_f32=np.zeros(3, "<f4").tobytes()))


def test_packed_non_finite_point_is_refused_by_the_server(client):
    pts = np.zeros((4, 3), "<f4")
    pts[2, 1] = np.nan
    with pytest.raises(dfm.InvalidArgument, match="point 2 has a non-finite"):
        _raw_query(client, pb.DistanceRequest(points_f32=pts.tobytes()))


def test_query_larger_than_one_message_is_chunked(client, monkeypatch):
    # 2,000,000 points are 24 MB of float32, over the server's 16 MiB message limit: the
    # client sends them in requests that each stay under it, and the answer is whole.
    client.scene.sphere(radius=1.0)
    calls = []
    monkeypatch.setattr(client, "_query_distance_raw", _CountingRaw(client._query_distance_raw,
                                                                    calls))
    n = 2_000_000
    rng = np.random.default_rng(7)
    pts = rng.uniform(-5, 5, size=(n, 3))  # float64, converted by the client
    d = client.distance(pts)
    assert d.shape == (n,) and d.dtype == np.float32
    assert len(calls) > 1 and max(calls) < 16 << 20
    expected = np.linalg.norm(pts.astype(np.float32).astype(np.float64), axis=1) - 1.0
    assert np.max(np.abs(d - expected)) < 1e-5


def test_old_server_without_the_packed_form_is_served_by_the_repeated_one(client,
                                                                         monkeypatch):
    # A server older than points_f32 ignores the unknown field and answers no distances;
    # the client then falls back to the repeated form (and stays with it).
    client.scene.sphere(radius=1.5)
    raw = client._query_distance_raw

    class OldServer:
        def _answer(self, request):
            msg = pb.DistanceRequest.FromString(request)
            if msg.points_f32:
                return pb.DistanceResponse(scene_revision=1).SerializeToString()
            return raw(request, timeout=30)

        def __call__(self, request, **kw):
            return self._answer(request)

        def future(self, request, **kw):
            answer = self._answer(request)

            class Done:
                def result(self):
                    return answer

                def cancel(self):
                    pass
            return Done()

    monkeypatch.setattr(client, "_query_distance_raw", OldServer())
    monkeypatch.setattr(dfm.client, "POINTS_PER_CHUNK", 2)
    assert client.distance(_SPHERE_POINTS) == pytest.approx(_SPHERE_DISTANCES, abs=1e-5)
    assert client._packed_distances is False
    d, ids = client.distance_and_nodes(_SPHERE_POINTS)
    assert d == pytest.approx(_SPHERE_DISTANCES, abs=1e-5) and np.all(ids != 0)


def test_error_in_one_chunk_raises_and_the_client_keeps_working(client, monkeypatch):
    client.scene.sphere(radius=1.0)
    monkeypatch.setattr(dfm.client, "POINTS_PER_CHUNK", 10)
    pts = np.zeros((100, 3))
    pts[:, 0] = 3
    pts[55, 2] = np.inf  # in the sixth request
    with pytest.raises(dfm.InvalidArgument, match="point 5 has a non-finite"):
        client.distance(pts)
    assert client.distance(pts[:50]) == pytest.approx(np.full(50, 2.0), abs=1e-5)
