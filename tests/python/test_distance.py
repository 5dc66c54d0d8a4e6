"""client.distance and client.distance_and_nodes."""

import math

import numpy as np
import pytest

import dfm
import dfm.client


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


def test_large_queries_are_split(client, monkeypatch):
    client.scene.sphere(radius=1.0)
    calls = []
    raw = client._query_distance_raw

    def counting(request, **kw):
        calls.append(len(request))
        return raw(request, **kw)

    monkeypatch.setattr(client, "_query_distance_raw", counting)
    monkeypatch.setattr(dfm.client, "MAX_POINTS_PER_REQUEST", 1000)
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
    monkeypatch.setattr(dfm.client, "MAX_POINTS_PER_REQUEST", dfm.MAX_POINTS_PER_REQUEST + 1)
    with pytest.raises(dfm.InvalidArgument, match="1048576"):
        client.distance(np.zeros((dfm.MAX_POINTS_PER_REQUEST + 1, 3)))


def test_non_finite_points_are_invalid(client):
    with pytest.raises(dfm.InvalidArgument):
        client.distance([[0, 0, 0], [np.nan, 0, 0]])
