"""What a user sees of picked nodes, drags, mesh placement and the catalogue's names
(issue 15): ``repr`` of a node, ``viewer.drag`` from a picked point, ``import_mesh``'s
``fit`` and ``scale``, display names for every parameter, errors that name the fix."""

import grpc
import numpy as np
import pytest

import dfm
from dfm._stubs import pb
from conftest import CAMERA


def cube_off(path, centre, side):
    """An OFF cube of ``side`` around ``centre``: twelve triangles."""
    c, h = np.asarray(centre, float), side / 2
    verts = [c + h * np.array([2 * (i & 1) - 1, 2 * ((i >> 1) & 1) - 1, 2 * ((i >> 2) & 1) - 1])
             for i in range(8)]
    quads = [(0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6)]
    tris = [t for a, b, c2, d in quads for t in ((a, b, c2), (a, c2, d))]
    lines = ["OFF", f"8 {len(tris)} 0"] + [f"{v[0]} {v[1]} {v[2]}" for v in verts]
    lines += [f"3 {a} {b} {c2}" for a, b, c2 in tris]
    path.write_text("\n".join(lines) + "\n")
    return path


# -- repr --------------------------------------------------------------------------

def test_a_picked_node_shows_its_id_kind_and_name(client):
    ball = client.scene.sphere(radius=1, name="Ball")
    picked = client.pick(320, 240, 640, 480, CAMERA)
    assert picked == ball
    assert repr(picked) == f"<dfm.Node {ball.id} sphere 'Ball'>"
    # A handle built from an id alone (a viewer's selection) fetches what it shows.
    assert repr(client.scene.node(ball.id)) == f"<dfm.Node {ball.id} sphere 'Ball'>"


def test_repr_of_a_deleted_node_does_not_raise(client):
    ball = client.scene.sphere(radius=1)
    handle = client.scene.node(ball.id)
    ball.delete()
    assert repr(handle).startswith(f"<dfm.Node {ball.id}")


# -- viewer.drag ---------------------------------------------------------------------

def test_drag_from_a_picked_point_moves_the_object_and_says_what_it_moved(client):
    ball = client.scene.sphere(radius=1, name="Ball")
    with client.open_viewer(640, 480, camera=CAMERA) as viewer:
        viewer.update(mode="translate")
        assert viewer.pick(320, 240, select=True) == ball   # a point on the object
        before = client.scene.revision
        moved = viewer.drag((320, 240), (400, 240), handle="translate_x")
        assert moved is not None, "a named handle is grabbed wherever the drag starts"
        assert moved["handle"] == "translate_x"
        node = moved["node"]
        assert node.kind == "rigid_transform"
        tx, ty, tz = node.data().params["translation"]
        assert tx > 0.3 and abs(ty) < 1e-4 and abs(tz) < 1e-4, (tx, ty, tz)
        assert moved["translation"] == pytest.approx((tx, ty, tz), abs=1e-5)
        assert client.scene.revision > before
        # One undo step takes the whole drag back.
        client.undo()
        assert client.distance([(0, 0, 0)])[0] == pytest.approx(-1.0, abs=1e-4)


def test_drag_that_grabs_nothing_returns_none_and_changes_nothing(client):
    client.scene.sphere(radius=1)
    with client.open_viewer(640, 480, camera=CAMERA) as viewer:
        viewer.update(mode="translate")
        assert viewer.pick(5, 5, select=True) is None     # the background: no selection
        before = client.dumps()
        assert viewer.drag((5, 5), (60, 5)) is None
        assert client.dumps() == before


# -- import_mesh fit / scale ---------------------------------------------------------------

def test_fit_sizes_the_object_and_stands_it_on_the_ground_at_the_origin(client, tmp_path):
    path = cube_off(tmp_path / "cube.off", centre=(5, 7, -3), side=0.5)
    result = client.import_mesh(path, resolution=48, fit=2.0)
    assert result.node.kind == "distance_grid"
    # The unit cube is now 2 on a side, on y = 0 .. 2, centred on x = z = 0.
    d = client.distance([(0, 1, 0), (0, 3, 0), (1.5, 1, 0), (0, 1, -1.5), (0, -0.5, 0)])
    assert d == pytest.approx([-1.0, 1.0, 0.5, 0.5, 0.5], abs=0.05)
    # And nothing is left where the file put it.
    assert client.distance([(5, 7, -3)])[0] > 5


def test_scale_multiplies_the_files_coordinates(client, tmp_path):
    path = cube_off(tmp_path / "cube.off", centre=(1, 0, 0), side=1.0)
    client.import_mesh(path, resolution=40, scale=3.0)
    # Side 3 around (3, 0, 0).
    d = client.distance([(3, 0, 0), (3, 2.5, 0), (5.5, 0, 0)])
    assert d == pytest.approx([-1.5, 1.0, 1.0], abs=0.06)


def test_the_bunny_fits_the_demo_camera(client):
    from conftest import DATA
    bunny = DATA.parent.parent / "data" / "meshes" / "stanford-bunny.obj"
    client.import_mesh(bunny, resolution=32, fit=1.5)
    image = client.render(96, 72, dfm.Camera(eye=(0, 1.5, 4), target=(0, 0.7, 0)))
    assert image.std() > 10, "the fitted bunny fills part of the view"


def test_placement_errors_are_refused_and_change_nothing(client, tmp_path):
    path = cube_off(tmp_path / "cube.off", centre=(0, 0, 0), side=1.0)
    before = client.dumps()
    with pytest.raises(ValueError, match="not both"):
        client.import_mesh(path, fit=1.0, scale=2.0)
    with pytest.raises(ValueError, match="fit"):
        client.import_mesh(path, fit=-1.0)
    # The server refuses them too, before anything is uploaded or added.
    for fields, message in (({"fit": 1.0, "scale": 2.0}, "not both"), ({"scale": float("nan")}, "scale"),
                            ({"fit": 1e9}, "fit")):
        with pytest.raises(grpc.RpcError) as e:
            list(client._transport.stream("ImportMesh", pb.ImportMeshRequest(upload_id="x", **fields)))
        assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
        assert message in e.value.details()
    assert client.dumps() == before


def test_an_unknown_extension_lists_every_format_with_df(client, tmp_path):
    (tmp_path / "mesh.xyz").write_text("1 2 3\n")
    with pytest.raises(dfm.InvalidArgument, match=r"\.stl.*\.df"):
        client.import_mesh(tmp_path / "mesh.xyz")


# -- the catalogue's display names ---------------------------------------------------------

def test_every_parameter_has_a_display_name(client):
    cat = client._transport.call("GetCatalogue", pb.GetCatalogueRequest())
    specs = [p for k in cat.kinds for p in k.params] + list(cat.render_settings)
    assert specs
    for p in specs:
        assert p.display_name, p.name
        assert p.display_name[0].isupper(), f"{p.name}: {p.display_name!r} (missing from the table?)"
        assert "_" not in p.display_name, p.display_name
    names = {p.name: p.display_name for p in specs}
    assert names["ao_k1"] == "AO strength (k1)"
    assert names["outer_radius"] == "Outer radius"
    assert names["normal_h"] == "Normal spacing"
    assert names["specular_exponent"] == "Specular exponent"


def test_fit_places_a_df_grid_by_its_inside_samples(client, tmp_path):
    client.scene.clear(lights=False)
    client.scene.sphere(radius=0.5)
    client.export_mesh(tmp_path / "ball.df", ((-1, -1, -1), (1, 1, 1)), samples_per_unit=32)
    client.scene.clear(lights=False)
    client.import_mesh(tmp_path / "ball.df", fit=3.0)
    # A ball 3 across, standing on y = 0: centre (0, 1.5, 0).
    d = client.distance([(0, 1.5, 0), (0, 4.0, 0), (2.5, 1.5, 0)])
    assert d == pytest.approx([-1.5, 1.0, 1.0], abs=0.12)


def test_an_orthographic_side_view_shows_the_ground_below_the_horizon_not_black(fresh_client):
    # Orthographic rays start on the image plane, so below y = 0 they start inside the
    # ground's half-space: that must read as the ground's cut face (its albedo, lit flat),
    # not as a buried surface with AO 0 and every shadow blocked (pure black).
    fresh_client.scene.plane(normal=(0, 1, 0), offset=0, color=(0.6, 0.6, 0.6))
    cam = dfm.Camera.orthographic(eye=(0, 1, 30), target=(0, 1, 0), height=6)
    img = fresh_client.render(160, 120, camera=cam)[..., :3].astype(float)
    below = img[-20:]     # the bottom rows: world y below -1.5, inside the ground
    above = img[:10]      # the top rows: background
    assert below.mean() > 60, f"the cut face below the ground is dark: mean {below.mean():.1f}"
    # Flat: one colour across the cut, and not the background's.
    assert below.std(axis=(0, 1)).max() < 4.0, below.std(axis=(0, 1))
    assert np.abs(below.mean(axis=(0, 1)) - above.mean(axis=(0, 1))).max() > 5.0
