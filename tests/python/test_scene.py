"""client.scene: adding nodes by kind, operators, finding, editing, manipulators."""

import os
import math

import numpy as np
import pytest

import dfm
from dfm.scene import axis_angle_quat, _quat_mul


def dist(client, *points):
    return client.distance(np.array(points, dtype=np.float32))


def same_rotation(q, r, tol=1e-5):
    """Quaternions q and -q are the same rotation."""
    q, r = np.array(q), np.array(r)
    return np.allclose(q, r, atol=tol) or np.allclose(q, -r, atol=tol)


# -- the fixed nodes and lookups --------------------------------------------------------

def test_fixed_nodes(client):
    scene = client.scene
    assert (scene.root.id, scene.distance_field.id, scene.lighting.id) == (1, 2, 3)
    assert scene.root.kind == "root"
    assert scene.distance_field.parent == scene.root
    assert scene.root.parent is None
    assert scene.root.children == [scene.distance_field, scene.lighting]
    assert scene.distance_field.children == []
    assert [n.kind for n in scene.lighting.children] == ["point_light", "point_light"]
    assert len(scene.lighting.params["background"]) == 3


def test_nodes_node_and_find(client):
    scene = client.scene
    a = scene.sphere(name="A")
    b = scene.box(name="B")
    nodes = scene.nodes()
    ids = [n.id for n in nodes]
    assert ids[:2] == [1, 2] and ids[2:4] == [a.id, b.id]     # pre-order from the root
    assert ids[4] == 3 and len(ids) == 7                      # Lighting and its two lights
    assert nodes[nodes.index(a)].snapshot.name == "A"
    assert scene.node(b.id) == b and scene.node(b.id).kind == "box"
    assert scene.find("B") == b
    assert scene.find("nothing called this") is None
    assert scene.find_all(kind="sphere") == [a]
    with pytest.raises(dfm.NotFound) as e:
        scene.node(999999)
    assert "999999" in e.value.message


def test_scene_data_and_revisions(client):
    data = client.scene.get()
    assert data.revision == client.scene.revision
    assert data.node(2).snapshot.kind == "distance_field"
    assert "max_steps" in data.render_settings
    s = client.scene.sphere()
    after_add = client.scene.get()
    assert after_add.revision == data.revision + 1
    assert after_add.topology_revision > data.topology_revision
    s.set(radius=2)
    after_set = client.scene.get()
    assert after_set.revision == after_add.revision + 1
    assert after_set.topology_revision == after_add.topology_revision  # params only


def test_parameter_edits_never_recompile(client):
    s = client.scene.sphere()
    client.render(16, 12)
    generation = client.info()["program_generation"]
    s.set(radius=1.5, color=(0, 1, 0))
    client.render(16, 12)
    assert client.info()["program_generation"] == generation
    client.scene.box()
    client.render(16, 12)
    assert client.info()["program_generation"] > generation


# -- primitives ---------------------------------------------------------------------------

def primitive_kinds():
    # The catalogue of this source tree (node_kinds.def: primitives are numbered 10-39);
    # the server's is checked against it below.
    import re
    path = os.path.join(os.path.dirname(__file__), "..", "..", "server", "scene", "node_kinds.def")
    with open(path) as f:
        kinds = re.findall(r'^DFM_NODE_KIND\(\w+, (\d+), "(\w+)"\)', f.read(), re.M)
    return [name for number, name in kinds if 10 <= int(number) < 40]


@pytest.mark.parametrize("kind", primitive_kinds())
def test_every_primitive_adds_with_its_defaults(client, kind):
    info = client.catalogue()[kind]
    assert info.category == "primitive"
    node = getattr(client.scene, kind)()
    assert node.kind == kind
    assert node.parent == client.scene.distance_field
    assert node.name.startswith(info.display_name + " ")
    params = node.params
    assert list(params) == list(info.params)
    for name, spec in info.params.items():
        assert params[name] == pytest.approx(spec.default, abs=1e-6), name


def test_server_catalogue_has_every_primitive(client):
    served = [k for k, v in client.catalogue().items() if v.category == "primitive"]
    assert sorted(served) == sorted(primitive_kinds())


def test_sphere_distance_matches_eq_3_1(client):
    s = client.scene.sphere(radius=1.5)
    assert s["radius"] == pytest.approx(1.5)
    d = dist(client, (6, 1, 0), (-0.5, -0.5, 0), (0, 0, 0))
    assert d == pytest.approx([math.sqrt(37) - 1.5, math.sqrt(0.5) - 1.5, -1.5], abs=1e-4)


def test_vector_params_accept_sequences_and_arrays(client):
    box = client.scene.box(size=np.array([2.0, 4.0, 6.0]), exact=True)
    assert box["size"] == pytest.approx((2, 4, 6))
    assert box["exact"] == 1.0
    assert dist(client, (0, 5, 0)) == pytest.approx([3.0], abs=1e-4)
    box.set(size=[1, 1, 1], exact=False)
    assert box["size"] == pytest.approx((1, 1, 1)) and box["exact"] == 0.0
    plane = client.scene.plane(normal=(0, 1, 0), offset=-2)
    assert plane["offset"] == pytest.approx(-2)


def test_cylinder_torus_cone_params(client):
    c = client.scene.cylinder(radius=0.5, height=2.0)
    assert (c["radius"], c["height"]) == pytest.approx((0.5, 2.0))
    c.delete()
    t = client.scene.torus(outer_radius=2.0, inner_radius=0.5)
    assert dist(client, (2, 0, 0), (0, 0, 0)) == pytest.approx([-0.5, 1.5], abs=1e-4)
    t.delete()
    k = client.scene.cone(radius=1.0, height=2.0)
    assert k.params["height"] == pytest.approx(2.0)


# -- validation before sending, and by the server ---------------------------------------

def test_unknown_kind_param_and_bad_values_are_caught_before_sending(client):
    scene = client.scene
    revision = scene.revision
    with pytest.raises(ValueError, match="unknown node kind 'blob'"):
        scene.add("blob")
    with pytest.raises(ValueError, match="has no parameter 'radiuss'"):
        scene.sphere(radiuss=1)
    with pytest.raises(ValueError, match="3 component"):
        scene.box(size=1.0)
    with pytest.raises(ValueError, match="3 component"):
        scene.box(size=(1, 2))
    with pytest.raises(TypeError):
        scene.sphere(radius="big")
    with pytest.raises(TypeError):
        scene.add(7)
    with pytest.raises(ValueError, match="fixed node"):
        scene.add("distance_field")
    with pytest.raises(TypeError):
        scene.sphere(1.5)  # parameters are keyword-only
    with pytest.raises(TypeError):
        scene.union("not a node")
    s = scene.sphere()
    revision = scene.revision
    with pytest.raises(ValueError, match="has no parameter 'size'"):
        s.set(size=(1, 1, 1))
    with pytest.raises(ValueError, match="unknown render setting"):
        scene.set_render_settings(max_stepz=3)
    assert scene.revision == revision  # nothing reached the server


def test_out_of_range_values_are_the_servers_invalid_argument(client):
    scene = client.scene
    revision = scene.revision
    with pytest.raises(dfm.InvalidArgument, match=r"radius must be in \[.+, 10000\], got -1"):
        scene.sphere(radius=-1)
    assert scene.revision == revision  # a rejected edit changes nothing
    s = scene.sphere(radius=1)
    revision = scene.revision
    with pytest.raises(dfm.InvalidArgument, match="radius"):
        s.set(radius=0)
    with pytest.raises(dfm.InvalidArgument):
        scene.plane(normal=(0, 0, 0))
    with pytest.raises(dfm.InvalidArgument):
        s.set(color=(2, 0, 0))
    assert s["radius"] == pytest.approx(1)
    assert scene.revision == revision


# -- node edits ---------------------------------------------------------------------------

def test_params_are_fetched_fresh_and_set_returns_the_node(client):
    s = client.scene.sphere(radius=1)
    other_handle = client.scene.node(s.id)
    assert s.set(radius=2) is s
    assert other_handle["radius"] == pytest.approx(2)
    other_handle["radius"] = 3
    assert s.params["radius"] == pytest.approx(3)
    assert isinstance(s.params["color"], tuple) and len(s.params["color"]) == 3
    with pytest.raises(KeyError, match="height"):
        s["height"]
    assert dist(client, (5, 0, 0)) == pytest.approx([2.0], abs=1e-4)


def test_node_identity_and_repr(client):
    s = client.scene.sphere(name="Ball")
    same = client.scene.node(s.id)
    assert s == same and hash(s) == hash(same)
    assert s != client.scene.box()
    assert "sphere" in repr(same) and "'Ball'" in repr(same) and str(s.id) in repr(same)


def test_rename(client):
    s = client.scene.sphere()
    assert s.rename("Moon") is s
    assert s.name == "Moon"
    assert client.scene.find("Moon") == s
    with pytest.raises(dfm.InvalidArgument):
        s.rename("")
    with pytest.raises(dfm.InvalidArgument):
        s.rename("x" * 129)
    assert s.name == "Moon"


def test_delete_leaf_and_subtree(client):
    scene = client.scene
    s = scene.sphere()
    revision = s.delete()
    assert revision == scene.revision
    assert not s.exists()
    with pytest.raises(dfm.NotFound):
        s.set(radius=2)
    with pytest.raises(dfm.NotFound):
        s.delete()
    a, b = scene.sphere(), scene.box()
    u = scene.union(a, b)
    with pytest.raises(dfm.DfmError) as e:
        u.delete()  # has children: only with subtree=True
    assert isinstance(e.value, (dfm.InvalidArgument, dfm.FailedPrecondition))
    assert u.exists() and a.exists()
    u.delete(subtree=True)
    assert not (u.exists() or a.exists() or b.exists())
    assert scene.distance_field.children == []


def test_move_reparents_and_reorders(client):
    scene = client.scene
    a, b, c = scene.sphere(name="a"), scene.sphere(name="b"), scene.sphere(name="c")
    u = scene.union(a, b)
    assert c.move(u, index=0) is c
    assert u.children == [c, a, b]
    assert c.parent == u
    a.move(scene.distance_field)
    assert scene.distance_field.children == [u, a]
    with pytest.raises(dfm.DfmError):
        u.move(c)  # below itself / under a primitive
    assert u.parent == scene.distance_field


# -- operators ------------------------------------------------------------------------------

def test_union_intersection_difference(client):
    scene = client.scene
    big = scene.sphere(radius=1.0, name="big")
    small = scene.sphere(radius=0.5, name="small")
    diff = scene.difference(big, small)
    assert diff.kind == "difference"
    assert diff.children == [big, small]              # order kept: first minus the rest
    assert diff.parent == scene.distance_field
    assert big.parent == diff
    # max(d_big, -d_small): at the centre the hollow is 0.5 deep, at (0.75, 0, 0) inside
    assert dist(client, (0, 0, 0), (0.75, 0, 0), (3, 0, 0)) == pytest.approx(
        [0.5, -0.25, 2.0], abs=1e-4)
    diff.delete(subtree=True)

    a = scene.sphere(radius=1.0)
    b = scene.sphere(radius=1.0).translate(1.5, 0, 0)
    inter = scene.intersection(a, b)
    assert inter.children == [a, b]
    # max of the two: at (0.75, 0, 0) both are -0.25
    assert dist(client, (0.75, 0, 0), (-1, 0, 0)) == pytest.approx([-0.25, 1.5], abs=1e-4)
    inter.delete(subtree=True)

    a, b = scene.sphere(radius=1.0), scene.sphere(radius=1.0).translate(3, 0, 0)
    u = scene.union(a, b, name="pair")
    assert u.name == "pair" and u.children == [a, b]
    assert dist(client, (-2, 0, 0), (5, 0, 0)) == pytest.approx([1.0, 1.0], abs=1e-4)


def test_smooth_union_blends(client):
    scene = client.scene
    a = scene.sphere(radius=1.0)
    b = scene.sphere(radius=1.0).translate(2.2, 0, 0)
    sharp = dist(client, (1.1, 0, 0))[0]
    assert sharp == pytest.approx(math.hypot(1.1, 0) - 1.0, abs=1e-4)
    su = scene.smooth_union(a, b, radius=0.5)
    assert su.kind == "smooth_union" and su["radius"] == pytest.approx(0.5)
    smooth = dist(client, (1.1, 0, 0))[0]
    assert smooth < sharp - 0.01  # the fillet fills the gap between the spheres
    assert dist(client, (-3, 0, 0))[0] == pytest.approx(2.0, abs=1e-3)  # far side unchanged
    with pytest.raises(dfm.InvalidArgument):
        su.set(radius=-0.1)


def test_operator_with_too_few_children_is_rejected(client):
    a = client.scene.sphere()
    with pytest.raises((dfm.InvalidArgument, dfm.FailedPrecondition), match="children"):
        client.scene.difference(a)
    with pytest.raises(dfm.NotFound):
        client.scene.union(a, 999999)
    assert a.parent == client.scene.distance_field


def test_generic_add_with_parent_index_and_children(client):
    scene = client.scene
    a = scene.add("sphere", radius=0.25, name="first")
    b = scene.add("box", name="second", index=0)
    assert scene.distance_field.children == [b, a]
    u = scene.add("union", a, b, name="group")
    assert u.children == [a, b]
    c = scene.add("torus", parent=u, index=1, outer_radius=2)
    assert u.children == [a, c, b]
    assert c["outer_radius"] == pytest.approx(2)


# -- manipulators -------------------------------------------------------------------------

def test_translate_wraps_then_reuses_the_transform(client):
    scene = client.scene
    s = scene.sphere(radius=1.0)
    assert dist(client, (3, 0, 0)) == pytest.approx([2.0], abs=1e-4)
    t = s.translate(1, 0, 0)
    assert t.kind == "rigid_transform"
    assert s.parent == t and t.children == [s]
    assert t.parent == scene.distance_field
    assert t["translation"] == pytest.approx((1, 0, 0))
    assert dist(client, (3, 0, 0)) == pytest.approx([1.0], abs=1e-4)
    t2 = s.translate((0, 2, 0))
    assert t2 == t
    assert t["translation"] == pytest.approx((1, 2, 0))
    assert len(scene.find_all(kind="rigid_transform")) == 1
    assert dist(client, (1, 2, 0)) == pytest.approx([-1.0], abs=1e-4)


def test_wrapping_a_nested_node_takes_its_place(client):
    """dfm.proto AddNodeRequest.adopt: the new node takes the place of the first adopted
    node when `parent` is 0 (what the client sends by default) or its parent."""
    scene = client.scene
    a, b = scene.sphere(), scene.box()
    u = scene.union(a, b)
    t = a.translate(0, 3, 0)               # AddNode(rigid_transform, parent=0, adopt=[a])
    assert t.children == [a]
    assert t.parent == u, "the transform must take a's place inside the union"
    assert u.children == [t, b]


def test_wrapping_with_an_explicit_parent(client):
    scene = client.scene
    a, b, c = scene.sphere(), scene.box(), scene.cone()
    u = scene.union(a, b, c)
    t = scene.add("rigid_transform", b, parent=u, translation=(0, 1, 0))
    assert u.children == [a, t, c]
    assert t.children == [b]
    # a transform that holds siblings too is not reused: a new one wraps the node
    c.move(t)
    s = scene.add("uniform_scale", c, parent=t, factor=2)
    assert t.children == [b, s] and s.children == [c]


def test_translate_moves_a_light_itself(client):
    light = client.scene.light(position=(1, 2, 3), intensity=0.5)
    assert light.kind == "point_light" and light.parent == client.scene.lighting
    assert light.translate(1, 0, -1) == light
    assert light["position"] == pytest.approx((2, 2, 2))


def test_rotate_composes_quaternions(client):
    scene = client.scene
    box = scene.box(size=(2, 1, 1))
    assert dist(client, (0, 1.5, 0)) == pytest.approx([1.0], abs=1e-4)
    t = box.rotate("z", 90)
    assert t.kind == "rigid_transform"
    assert same_rotation(t["rotation"], (0, 0, math.sin(math.pi / 4), math.cos(math.pi / 4)))
    assert dist(client, (0, 1.5, 0)) == pytest.approx([0.5], abs=1e-4)  # long side up
    assert box.rotate((0, 0, 2), 90) == t                                # axis normalized
    assert same_rotation(t["rotation"], (0, 0, 1, 0))
    assert dist(client, (0, 1.5, 0)) == pytest.approx([1.0], abs=1e-4)

    ball = scene.box(size=(1, 2, 3))
    r = ball.rotate("x", 90)
    ball.rotate("y", 90)
    qx, qy = axis_angle_quat("x", 90), axis_angle_quat("y", 90)
    assert same_rotation(r["rotation"], _quat_mul(qy, qx))      # new = delta * old
    assert not same_rotation(_quat_mul(qy, qx), _quat_mul(qx, qy))
    with pytest.raises(ValueError):
        ball.rotate((0, 0, 0), 10)


def test_rotate_and_translate_share_one_transform(client):
    s = client.scene.box(size=(2, 1, 1))
    t = s.translate(5, 0, 0)
    assert s.rotate("y", 90) == t
    assert t["translation"] == pytest.approx((5, 0, 0))
    # rotated about its own centre: now long along z, centred at x = 5
    assert dist(client, (5, 0, 2)) == pytest.approx([1.0], abs=1e-4)


def test_scale_uniform_and_non_uniform(client):
    scene = client.scene
    s = scene.sphere(radius=1.0)
    u = s.scale(2)
    assert u.kind == "uniform_scale" and u["factor"] == pytest.approx(2)
    assert dist(client, (3, 0, 0)) == pytest.approx([1.0], abs=1e-4)
    assert s.scale(1.5) == u
    assert u["factor"] == pytest.approx(3)
    assert dist(client, (4, 0, 0)) == pytest.approx([1.0], abs=1e-4)
    u.delete(subtree=True)

    box = scene.box(size=(1, 1, 1))
    assert dist(client, (0.9, 0, 0))[0] > 0
    sc = box.scale((2, 1, 1))
    assert sc.kind == "scale" and sc["factors"] == pytest.approx((2, 1, 1))
    assert dist(client, (0.9, 0, 0))[0] < 0           # now 2 wide
    assert dist(client, (0, 2, 0)) == pytest.approx([1.5], abs=1e-4)
    assert box.scale((1, 3, 1)) == sc
    assert sc["factors"] == pytest.approx((2, 3, 1))
    with pytest.raises(dfm.InvalidArgument):
        box.scale(-1)


# -- render settings and lights ---------------------------------------------------------

def test_render_settings(client):
    scene = client.scene
    revision = scene.set_render_settings(max_steps=128, epsilon=0.002)
    assert revision == scene.revision
    settings = scene.render_settings()
    assert settings["max_steps"] == 128
    assert settings["epsilon"] == pytest.approx(0.002)
    with pytest.raises(dfm.InvalidArgument):
        scene.set_render_settings(max_steps=128, epsilon=5.0)   # all or none
    assert scene.render_settings()["max_steps"] == 128
    assert scene.revision == revision


def test_light_and_lighting_params(client):
    light = client.scene.light(name="Rim", position=(0, 5, -5), color=(1, 0.5, 0.2),
                               intensity=2, shadow=1)
    assert light.name == "Rim"
    assert light in client.scene.lighting.children
    assert light["intensity"] == pytest.approx(2) and light["shadow"] == 1
    client.scene.lighting.set(background=(0, 0, 0))
    assert client.scene.lighting["background"] == pytest.approx((0, 0, 0))


def test_clear(client):
    scene = client.scene
    scene.union(scene.sphere(), scene.box())
    scene.sphere()
    scene.clear()
    assert scene.distance_field.children == []
    assert len(scene.lighting.children) == 2
    client.undo()  # one step
    assert len(scene.distance_field.children) == 2


def test_fixed_nodes_stay(client):
    scene = client.scene
    for node in (scene.root, scene.distance_field, scene.lighting):
        with pytest.raises(dfm.DfmError):
            node.rename("Other")
        with pytest.raises(dfm.DfmError):
            node.delete(subtree=True)
    with pytest.raises(dfm.DfmError):
        scene.distance_field.move(scene.lighting)
    assert [scene.root.name, scene.distance_field.name, scene.lighting.name] == [
        "Scene", "Distance Field", "Lighting"]


def test_placement_rules(client):
    scene = client.scene
    with pytest.raises(dfm.DfmError, match="Lighting"):
        scene.sphere(parent=scene.lighting)       # only lights under Lighting
    with pytest.raises(dfm.DfmError, match="Lighting"):
        scene.light(parent=scene.distance_field)
    with pytest.raises(dfm.InvalidArgument, match="index"):
        scene.sphere(index=99)
    assert scene.distance_field.children == []
