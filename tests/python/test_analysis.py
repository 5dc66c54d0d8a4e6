"""client.slice: distance analysis (§5.10) against the CPU distance query."""

from pathlib import Path

import numpy as np
import pytest

import dfm


def test_slice_matches_the_distance_query(client, tmp_path):
    client.scene.clear(lights=False)
    client.scene.sphere(radius=1.0)
    s = client.slice(origin=(0, 0, 0), u=(2, 0, 0), v=(0, 2, 0), width=40, height=30)
    assert isinstance(s, dfm.Slice) and s.distances.shape == (30, 40) and s.image is None
    expected = client.distance(s.points.reshape(-1, 3)).reshape(30, 40)
    np.testing.assert_allclose(s.distances, expected, atol=1e-6)
    # A unit sphere at the origin: |p| - 1 on the plane z = 0.
    np.testing.assert_allclose(s.distances, np.linalg.norm(s.points, axis=2) - 1.0, atol=1e-5)
    path = tmp_path / "slice.txt"
    s.save_matrix(str(path))
    np.testing.assert_allclose(np.loadtxt(path), s.distances, atol=1e-5)
    with pytest.raises(ValueError):
        s.save_png(str(tmp_path / "none.png"))


@pytest.mark.parametrize("transfer", ["isocontours", "inside_outside", "stepped"])
def test_slice_transfer_functions(client, tmp_path, transfer):
    client.scene.clear(lights=False)
    client.scene.sphere(radius=1.0)
    s = client.slice(width=64, height=64, transfer=transfer)
    assert s.image.shape == (64, 64, 3) and s.image.dtype == np.uint8
    centre, corner = s.image[32, 32].astype(int), s.image[2, 2].astype(int)
    if transfer == "isocontours":
        # Grey everywhere, darker lines at multiples of the spacing, the surface black.
        assert (s.image.max(axis=2) - s.image.min(axis=2)).max() == 0
        ring = s.image[32, :, 0]
        assert ring.min() < 40  # the surface crossing, |x| = 1
    else:
        assert centre[2] > centre[0]  # inside: blue
        assert corner[0] > corner[2]  # outside: red
    if transfer == "stepped":
        assert len({tuple(p) for p in s.image.reshape(-1, 3)}) < 20  # bands
    s.save_png(str(tmp_path / "slice.png"))
    assert (tmp_path / "slice.png").read_bytes().startswith(b"\x89PNG")


def test_slice_errors(client):
    with pytest.raises(ValueError):
        client.slice(transfer="rainbow")
    with pytest.raises(dfm.InvalidArgument):
        client.slice(u=(1, 0, 0), v=(2, 0, 0))  # parallel
    with pytest.raises(dfm.InvalidArgument):
        client.slice(width=0)
    with pytest.raises(dfm.InvalidArgument):
        client.slice(width=4096, height=4096)  # more than 1,048,576 samples


def _figure_5_18(client):
    """The scene of Fig. 5.18: a box approximation (the non-exact box), a cone and a
    sphere side by side on the x axis, centred on the plane z = 0."""
    client.scene.clear(lights=False)
    client.scene.box(size=(1.6, 1.6, 1.6), exact=False).translate(-2.6, 0, 0)
    client.scene.cone(radius=0.9, height=1.8).translate(0, -0.9, 0)
    client.scene.sphere(radius=0.9).translate(2.6, 0, 0)


OUTPUT = Path(__file__).resolve().parents[2] / "build" / "test_output" / "slices"


@pytest.mark.parametrize("transfer", ["isocontours", "inside_outside", "stepped"])
def test_figure_5_18_slices(client, transfer):
    _figure_5_18(client)
    s = client.slice(origin=(0, 0, 0), u=(4, 0, 0), v=(0, 2, 0), width=400, height=200,
                     transfer=transfer, contour_spacing=0.2, range=1.5)
    OUTPUT.mkdir(parents=True, exist_ok=True)
    s.save_png(str(OUTPUT / f"figure_5_18_{transfer}.png"))
    # The image marks inside and outside where the analytic objects are: the box at
    # x = -2.6, the cone's axis at x = 0, the sphere at x = 2.6 (row 100 is y ~ 0).
    row = s.image[100].astype(int)
    col = lambda x: int((x / 4 + 1) / 2 * 400)  # noqa: E731
    if transfer == "isocontours":
        for x in (-2.6, 0.0, 2.6):  # the surfaces are black lines: one at each side
            edges = row[col(x - 1.3):col(x + 1.3), 0]
            assert edges.min() < 60, f"no surface line near x = {x}"
    else:
        for x in (-2.6, 0.0, 2.6):
            inside = row[col(x)]
            assert inside[2] > inside[0] + 40, f"x = {x} is not blue inside: {inside}"
        between = row[col(-1.3)]
        assert between[0] > between[2] + 40, f"the gap between objects is not red: {between}"


def test_figure_5_18_raw_export_matches_the_cpu_evaluator(client, tmp_path):
    _figure_5_18(client)
    s = client.slice(origin=(0, 0, 0), u=(4, 0, 0), v=(0, 2, 0), width=120, height=60)
    path = tmp_path / "figure_5_18.txt"
    s.save_matrix(str(path))
    matrix = np.loadtxt(path)
    assert matrix.shape == (60, 120)
    # Numerically the CPU evaluator's values (to the 6 digits the text keeps)...
    expected = client.distance(s.points.reshape(-1, 3)).reshape(60, 120)
    np.testing.assert_allclose(matrix, expected, rtol=1e-5, atol=1e-6)
    # ...and those are the analytic distances: the sphere's |p - c| - r near it, and the
    # box approximation's max(|p - c| - h) (a bound, below the true distance at corners).
    p = s.points.reshape(-1, 3)
    sphere = np.linalg.norm(p - [2.6, 0, 0], axis=1) - 0.9
    near_sphere = sphere < 0.3  # nearer the sphere than anything else
    assert near_sphere.sum() > 100
    np.testing.assert_allclose(matrix.reshape(-1)[near_sphere], sphere[near_sphere], atol=1e-4)
    box = np.max(np.abs(p - [-2.6, 0, 0]) - 0.8, axis=1)
    near_box = box < 0.3
    assert near_box.sum() > 100
    np.testing.assert_allclose(matrix.reshape(-1)[near_box], box[near_box], atol=1e-4)


def test_the_slice_plane_shows_in_the_3d_view(client):
    _figure_5_18(client)
    camera = dfm.Camera(eye=(0, 5, 9), target=(0, 0, 0))
    plane = dict(origin=(0, 0, 0), u=(4, 0, 0), v=(0, 2, 0), transfer="inside_outside")
    with client.open_viewer(160, 120, overlays={"grid": False, "axes": False}) as plain, \
            client.open_viewer(160, 120, overlays={"grid": False, "axes": False,
                                                   "slice_plane": plane}) as sliced:
        plain.update(camera=camera)
        sliced.update(camera=camera)
        state = sliced.state()
        assert state.message.overlays.show_slice_plane
        assert state.message.overlays.slice_plane.u.x == pytest.approx(4.0)
        a = _newest_frame(plain).image.astype(int)
        b = _newest_frame(sliced).image.astype(int)
        OUTPUT.mkdir(parents=True, exist_ok=True)
        from PIL import Image
        Image.fromarray(b.astype(np.uint8)).save(OUTPUT / "slice_plane_3d.png")
    changed = np.abs(a - b).max(axis=2) > 30
    assert changed.mean() > 0.1, "the plane hardly changed the picture"
    # Above the objects the plane is in front of the sky: reddish (outside, translucent).
    ys, xs = np.nonzero(changed)
    reddish = (b[ys, xs, 0] > b[ys, xs, 2] + 20).mean()
    assert reddish > 0.3
    with pytest.raises(dfm.InvalidArgument, match="parallel"):
        client.open_viewer(64, 48, overlays={"slice_plane": dict(u=(1, 0, 0), v=(2, 0, 0))})


def _newest_frame(viewer):
    revision = viewer.state().state_revision
    for frame in viewer.frames(timeout=30):
        if frame.state_revision >= revision and not frame.reduced:
            return frame
    raise AssertionError("no frame")
