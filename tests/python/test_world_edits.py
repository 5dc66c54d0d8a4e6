"""Edits mean what they say (python_client/README.md, "One rule for placing objects"):
translate, rotate and scale act in world units on the object as it is placed, in any
order, and operators take objects with the wrappers that place them. Each case is
checked where it matters: by the distance field the server evaluates."""

import itertools
import math

import numpy as np
import pytest


def dist(client, *points):
    return client.distance(np.array(points, dtype=np.float32))


def sphere_at(client, centre, radius):
    """Asserts that the field is a sphere of `radius` at `centre` along all three axes."""
    c = np.array(centre, dtype=np.float32)
    points = [c] + [c + radius * 2 * np.eye(3, dtype=np.float32)[k] for k in range(3)]
    assert dist(client, *points) == pytest.approx([-radius] + [radius] * 3, abs=2e-3 * radius)


def test_scale_then_translate_moves_by_world_units(client):
    s = client.scene.sphere(radius=1.0)
    s.scale(10)
    s.translate(0, -0.33, 0)
    sphere_at(client, (0, -0.33, 0), 10)


@pytest.mark.parametrize("order", list(itertools.permutations(["move", "scale", "move2"])))
def test_any_order_of_moves_and_scales_gives_the_same_object(client, order):
    s = client.scene.sphere(radius=1.0)
    for step in order:
        if step == "move":
            s.translate(3, 0, 0)
        elif step == "move2":
            s.translate(0, 1, -1)
        else:
            s.scale(2)
    sphere_at(client, (3, 1, -1), 2)


@pytest.mark.parametrize("order", list(itertools.permutations(["move", "turn", "scale"])))
def test_any_order_of_move_turn_and_scale_gives_the_same_box(client, order):
    """A 2x1x1 box, scaled 2, turned 90 degrees about z, moved to x = 5: long along y."""
    b = client.scene.box(size=(2, 1, 1))
    for step in order:
        if step == "move":
            b.translate(5, 0, 0)
        elif step == "turn":
            b.rotate("z", 90)
        else:
            b.scale(2)
    # half extents after the scale (2, 1, 1); after the turn (1, 2, 1) about (5, 0, 0)
    assert dist(client, (5, 0, 0), (5, 3, 0), (7, 0, 0), (5, 0, 2)) == pytest.approx(
        [-1.0, 1.0, 1.0, 1.0], abs=2e-3)


def test_rotate_turns_about_the_objects_origin_where_it_is(client):
    b = client.scene.box(size=(2, 1, 1))
    b.translate(4, 0, 0)
    b.scale(3)            # inside the transform: in place
    b.rotate("y", 90)     # about (4, 0, 0): the long side now along z
    assert dist(client, (4, 0, 0), (4, 0, 4), (4, 3.5, 0), (7, 0, 0)) == pytest.approx(
        [-1.5, 1.0, 2.0, 1.5], abs=2e-3)


def test_union_takes_a_moved_object_where_it_is(client):
    scene = client.scene
    a = scene.sphere(radius=1.0)
    b = scene.sphere(radius=1.0)
    tb = b.translate(0.8, 0, 0)
    u = scene.union(a, b)   # used to fail: the union took b out of its own transform
    assert u.children == [a, tb]
    assert tb.children == [b]
    assert dist(client, (-2, 0, 0), (2.8, 0, 0)) == pytest.approx([1.0, 1.0], abs=2e-3)


def test_difference_never_scales_the_cutter_by_the_object_it_cuts(client):
    scene = client.scene
    big = scene.sphere(radius=1.0)
    big.scale(10)
    big.translate(0, -0.33, 0)
    cutter = scene.box(size=(1, 1, 1))
    cutter.translate(0, 9.67, 0)           # centred on the big sphere's top
    d = scene.difference(big, cutter)
    assert d.children == [big.placed(), cutter.placed()]
    # at the cutter's centre: the sphere's surface (0), carved by 0.5 -> 0.5
    # beside the cutter, on the sphere's surface: untouched (0)
    top = np.array((0, 9.67, 0), dtype=np.float32)
    side = np.array((0, -0.33, 0), dtype=np.float32) + 10 * np.array(
        (math.sin(0.3), math.cos(0.3), 0), dtype=np.float32)
    assert dist(client, top, side) == pytest.approx([0.5, 0.0], abs=2e-3)


def test_a_moved_object_inside_a_scaled_group_moves_by_world_units(client):
    scene = client.scene
    a = scene.sphere(radius=1.0)
    b = scene.sphere(radius=1.0)
    b.translate(6, 0, 0)
    group = scene.union(a, b)
    group.scale(2)                      # a is now radius 2 at the origin
    a.translate(0, 5, 0)                # five world units, not ten
    sphere_at(client, (0, 5, 0), 2)


def test_operators_on_plain_nodes_and_wrapper_chains(client):
    scene = client.scene
    a = scene.sphere(radius=1.0)
    b = scene.sphere(radius=1.0)
    sa = a.scale(2)
    ta = a.translate(0, 0, -10)
    assert a.placement()[0].id == sa.id and a.placement()[-1].id == ta.id
    assert a.placed() == ta and b.placed() == b
    u = scene.smooth_union(a, b, radius=0.1)
    assert u.children == [ta, b]
    sphere_at(client, (0, 0, -10), 2)


def test_translate_moves_a_light_and_errors_change_nothing(client):
    light = client.scene.light(position=(1, 2, 3))
    assert light.translate(1, 0, 0) == light
    assert light["position"] == pytest.approx((2, 2, 3))
    s = client.scene.sphere(radius=1.0)
    revision = client.scene.get().revision
    with pytest.raises(ValueError):
        s.rotate((0, 0, 0), 10)
    with pytest.raises(ValueError):
        s.rotate("w", 10)
    assert client.scene.get().revision == revision
