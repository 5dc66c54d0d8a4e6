"""Meshes in and out from Python: export_mesh (job with progress, report) and import_mesh."""

import numpy as np
import pytest

import dfm

MESHES = __import__("pathlib").Path(__file__).resolve().parents[1] / "data" / "meshes"


def test_sphere_export_then_import_round_trip(client, tmp_path):
    client.scene.clear(lights=False)
    ball = client.scene.sphere(radius=1.0)
    stages = []
    report = client.export_mesh(tmp_path / "ball.off", ((-1.5,) * 3, (1.5,) * 3),
                                progress=lambda f, s: stages.append((f, s)))
    assert report.closed and report.manifold and not report.self_intersecting
    assert report.components == 1 and report.vertices > 100
    assert report.max_vertex_error < 0.005  # vertices lie on the surface
    assert any(s == "meshing" for _, s in stages) and stages[-1] == (1.0, "done")
    assert (tmp_path / "ball.off").read_bytes().startswith(b"OFF")
    ball.delete()
    result = client.import_mesh(tmp_path / "ball.off", resolution=48)
    assert result.node.kind == "distance_grid" and result.grid_size == (48, 48, 48)
    assert result.grid_bytes == 48 ** 3 * 4
    client.render(16, 12)  # the render thread has the grid on the GPU once it rendered
    info = client.info()
    assert info["asset_bytes"] == result.grid_bytes and info["grid_count"] == 1
    assert info["grid_gpu_bytes"] >= result.grid_bytes  # the atlas, with its borders
    spacing = 1.2 * 2 / 47  # the mesh's box, 10 % margin a side, over 47 intervals
    points = np.random.default_rng(3).uniform(-1.3, 1.3, (500, 3))
    error = np.abs(client.distance(points) - (np.linalg.norm(points, axis=1) - 1.0))
    assert error.max() < spacing, error.max()


def test_export_formats_and_errors(client, tmp_path):
    client.scene.clear(lights=False)
    client.scene.box(size=(1, 1, 1))
    box = ((-1, -1, -1), (1, 1, 1))
    for name in ("box.ply", "box.obj", "box.stl"):
        r = client.export_mesh(tmp_path / name, box, mode="preview", preview_resolution=32)
        assert r.closed and r.bytes > 0
    df = client.export_mesh(tmp_path / "box.df", box, samples_per_unit=16)
    header = np.frombuffer((tmp_path / "box.df").read_bytes()[:16], dtype="<i4")
    assert list(header) == [*df.grid_size, 16] and df.grid_size == (33, 33, 33)
    with pytest.raises(dfm.InvalidArgument, match="box_min"):
        client.export_mesh(tmp_path / "bad.off", ((1, 1, 1), (0, 0, 0)))
    with pytest.raises(ValueError, match="unknown format"):
        client.export_mesh(tmp_path / "bad.xyz", box)


def test_bad_uploads_are_refused_and_change_nothing(client, tmp_path):
    before = client.dumps()
    (tmp_path / "junk.obj").write_text("this is not a mesh\n")
    with pytest.raises(dfm.InvalidArgument):
        client.import_mesh(tmp_path / "junk.obj")
    (tmp_path / "junk.xyz").write_text("1 2 3\n")
    with pytest.raises(dfm.InvalidArgument):
        client.import_mesh(tmp_path / "junk.xyz")
    (tmp_path / "empty.stl").write_bytes(b"")
    with pytest.raises(dfm.InvalidArgument, match="empty"):
        client.import_mesh(tmp_path / "empty.stl")
    assert client.dumps() == before


def test_the_imported_teapot_combines_with_other_objects(client):
    client.scene.clear(lights=False)
    result = client.import_mesh(MESHES / "teapot.obj", resolution=32)
    pot = result.node
    cut = client.scene.sphere(radius=0.5)
    client.scene.add("difference", pot, cut)
    image = client.render(96, 72, dfm.Camera(eye=(0, 3, 8), target=(0, 1, 0)))
    assert image.std() > 5  # something is drawn
