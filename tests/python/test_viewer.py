"""Viewers: open_viewer, update, frames, pick, close."""

import io
import time

import numpy as np
import pytest
from PIL import Image

import dfm
from conftest import CAMERA, eventually

W, H = 64, 48
SIDE = dfm.Camera(eye=(6, 0, 0), target=(0, 0, 0))


def frame_where(frames, predicate, timeout=30):
    """The first frame satisfying predicate (newer frames may follow older ones)."""
    deadline = time.monotonic() + timeout
    while True:
        f = frames.get(max(deadline - time.monotonic(), 0.01))
        if predicate(f):
            return f


def test_open_viewer_state(client):
    with client.open_viewer(W, H, name="pytest", camera=CAMERA) as viewer:
        assert isinstance(viewer, dfm.Viewer) and viewer.id > 0
        state = viewer.state()
        assert state.viewer_id == viewer.id
        assert state.size == (W, H) and state.layout == "single" and state.mode == "camera"
        assert state.client_name == "pytest"
        assert state.selected is None
        assert state.cameras[0].eye == pytest.approx(CAMERA.eye)
        assert client.info()["viewer_count"] >= 1
    with pytest.raises(dfm.NotFound):
        viewer.state()


def test_default_viewer_has_four_cameras(client):
    with client.open_viewer(layout="quad") as viewer:
        state = viewer.state()
        assert state.size == (640, 480) and state.layout == "quad"
        assert len(state.cameras) == 4
        assert state.cameras[1].projection == "orthographic"


def test_frames_follow_edits(client):
    # Without overlays: from this camera the grid's lines run through the image centre.
    with client.open_viewer(W, H, camera=CAMERA, overlays=False) as viewer:
        frames = viewer.frames(timeout=30)
        first = frames.get(30)
        assert isinstance(first, dfm.Frame)
        assert (first.width, first.height) == (W, H)
        assert first.scene_revision == client.scene.revision
        assert first.sequence >= 1 and not first.reduced
        assert first.encoding == "JPEG"
        assert first.image.shape == (H, W, 3) and first.image.dtype == np.uint8
        background = first.image[H // 2, W // 2].astype(int)

        sphere = client.scene.sphere(radius=1.0)
        revision = client.scene.revision
        f = frame_where(frames, lambda f: f.scene_revision >= revision)
        assert f.scene_revision == revision and f.sequence > first.sequence
        assert np.abs(f.image[H // 2, W // 2].astype(int) - background).sum() > 60
        assert f.render_ms >= 0

        sphere.set(radius=0.2)
        f2 = frame_where(frames, lambda f: f.scene_revision == revision + 1)
        assert f2.sequence > f.sequence
        frames.cancel()
        assert list(frames) == []


def test_idle_scene_sends_one_frame(client):
    """An unchanged viewer gets no frame after its first, however busy the server is with
    another viewer. Frame.sequence counts every frame rendered for a viewer, delivered or
    not, so the frame of its next change numbering 2 proves that none came between."""
    with client.open_viewer(W, H, camera=CAMERA) as viewer, \
            client.open_viewer(W, H, camera=CAMERA) as other:
        stream = viewer.frames()
        first = stream.get(30)
        others = other.frames()
        others.get(30)
        for i in range(3):  # work for the server that changes nothing the first sees
            revision = other.update(camera=dfm.Camera(eye=(i + 1, 0, 6), target=(0, 0, 0),
                                                      fov_y=45)).state_revision
            frame_where(others, lambda f: f.state_revision == revision)
            other.pick(W // 2, H // 2)
        client.render(32, 24, CAMERA)
        revision = viewer.update(camera=SIDE).state_revision
        changed = frame_where(stream, lambda f: f.state_revision == revision)
        assert changed.sequence == first.sequence + 1, "frames were rendered for an idle viewer"


def test_frame_png_repr_and_save(client, tmp_path):
    client.scene.sphere()
    with client.open_viewer(W, H, camera=CAMERA) as viewer:
        frame = viewer.frames().get(30)
        png = frame._repr_png_()
        with Image.open(io.BytesIO(png)) as im:
            assert im.format == "PNG" and im.size == (W, H)
            assert np.abs(np.asarray(im.convert("RGB")).astype(int)
                          - frame.image.astype(int)).max() == 0
        frame.save(tmp_path / "f.jpg")
        frame.save(str(tmp_path / "f.png"))
        assert (tmp_path / "f.jpg").read_bytes() == frame.data
        with Image.open(tmp_path / "f.png") as im:
            assert im.format == "PNG" and im.size == (W, H)
        assert "JPEG" in repr(frame)


@pytest.mark.parametrize("encoding,magic", [("png", b"\x89PNG"), ("raw", None)])
def test_frame_encodings(client, encoding, magic):
    client.scene.sphere()
    with client.open_viewer(W, H, camera=CAMERA, quality={"encoding": encoding},
                            overlays=False) as viewer:
        frame = viewer.frames().get(30)
        assert frame.encoding == {"png": "PNG", "raw": "RAW_RGB"}[encoding]
        if magic:
            assert frame.data.startswith(magic)
        else:
            assert len(frame.data) == W * H * 3
        reference = client.render(W, H, CAMERA)
        assert np.abs(frame.image.astype(int) - reference.astype(int)).max() <= 1
    with pytest.raises(ValueError):
        client.open_viewer(W, H, quality={"encodingg": "png"})


def test_update_size_layout_cameras_mode_selection(client):
    sphere = client.scene.sphere()
    with client.open_viewer(W, H, camera=CAMERA) as viewer:
        frames = viewer.frames(timeout=30)
        frames.get(30)
        rev0 = viewer.state().state_revision
        state = viewer.update(size=(80, 60))
        assert state.size == (80, 60) and state.state_revision > rev0
        f = frame_where(frames, lambda f: f.width == 80)
        assert (f.width, f.height, f.full_width, f.full_height) == (80, 60, 80, 60)
        assert f.state_revision >= state.state_revision

        with pytest.raises(dfm.InvalidArgument):
            viewer.update(layout="dual")  # one camera for two cells: all or nothing
        assert viewer.state().layout == "single"
        state = viewer.update(layout="dual", cameras=[CAMERA, SIDE])
        assert state.layout == "dual" and len(state.cameras) == 2
        state = viewer.update(camera=dfm.Camera((0, 0, 8), (0, 0, 0)))
        assert state.cameras[0].eye == pytest.approx((0, 0, 8))
        assert state.cameras[1].eye == pytest.approx(SIDE.eye)  # the others stay

        assert viewer.update(mode="translate").mode == "translate"
        assert viewer.update(selected=sphere).selected == sphere
        assert viewer.state().selected == sphere
        assert viewer.update(selected=None).selected is None
        with pytest.raises(ValueError):
            viewer.update(mode="fly")
        with pytest.raises(ValueError):
            viewer.update(layout="triple")
        with pytest.raises(dfm.NotFound):
            viewer.update(selected=999999)
        with pytest.raises(dfm.InvalidArgument):
            viewer.update(size=(0, 10))
        assert viewer.state().size == (80, 60)


def test_interacting_gives_reduced_frames(client):
    client.scene.sphere()
    quality = {"subsample_while_interacting": True, "interactive_scale": 0.5,
               "refine_delay_ms": 200}
    with client.open_viewer(W, H, camera=CAMERA, quality=quality) as viewer:
        frames = viewer.frames(timeout=30)
        frames.get(30)
        viewer.update(camera=dfm.Camera((0, 0.5, 6), (0, 0, 0)), interacting=True)
        reduced = frame_where(frames, lambda f: f.reduced)
        assert (reduced.width, reduced.height) == (W // 2, H // 2)
        assert (reduced.full_width, reduced.full_height) == (W, H)
        full = frame_where(frames, lambda f: not f.reduced)
        assert (full.width, full.height) == (W, H)


def test_viewer_pick_and_select(client):
    sphere = client.scene.sphere(radius=1.0)
    with client.open_viewer(W, H, camera=CAMERA) as viewer:
        assert viewer.pick(W // 2, H // 2) == sphere
        assert viewer.pick(0, 0) is None
        assert viewer.state().selected is None
        assert viewer.pick(W // 2, H // 2, select=True) == sphere
        assert viewer.state().selected == sphere
        hit = viewer.pick_hit(W // 2, H // 2)
        assert hit.camera_index == 0 and np.linalg.norm(hit.position) == pytest.approx(1, abs=0.02)
        viewer.update(layout="dual", cameras=[SIDE, CAMERA])
        # right half, its centre: the second camera
        right = viewer.pick_hit(3 * W // 4, H // 2)
        assert right.node == sphere and right.camera_index == 1


def test_close_ends_streams_and_unknown_viewer_is_not_found(client):
    viewer = client.open_viewer(W, H)
    frames = viewer.frames(timeout=30)
    frames.get(30)
    viewer.close()
    viewer.close()  # idempotent
    assert list(frames) == []
    with pytest.raises(dfm.NotFound):
        viewer.update(mode="select")
    with pytest.raises(dfm.NotFound):
        viewer.pick(0, 0)
    ghost = dfm.Viewer(client, dfm._stubs.pb.ViewerState(viewer_id=987654))
    with pytest.raises(dfm.NotFound):
        ghost.frames(timeout=10).get(10)


def test_frame_sequence_is_per_viewer_across_streams(client):
    """dfm.proto Frame.sequence: per viewer, from 1, grows with every frame rendered."""
    with client.open_viewer(W, H, camera=CAMERA) as viewer:
        first_stream = viewer.frames()
        a = first_stream.get(30)
        assert a.sequence == 1
        client.scene.sphere()
        b = frame_where(first_stream, lambda f: f.scene_revision == client.scene.revision)
        first_stream.cancel()
        second = viewer.frames().get(30)
        assert second.sequence > b.sequence > a.sequence


def test_breaking_out_of_frames_ends_the_stream(client):
    import gc
    with client.open_viewer(W, H, camera=CAMERA) as viewer:
        for frame in viewer.frames():
            break
        gc.collect()
        assert eventually(lambda: client.info()["frame_stream_count"] == 0)
        assert viewer.state().viewer_id == viewer.id  # the viewer stays open


def test_overlays_are_drawn_and_can_be_hidden(client):
    """The server draws the grid, the axes inset and the manipulator into frames."""
    sphere = client.scene.sphere(radius=0.8)
    camera = dfm.Camera(eye=(0, 3, 6), target=(0, 0, 0), fov_y=45)
    with client.open_viewer(W, H, camera=camera, quality={"encoding": "png"}) as viewer:
        plain = client.render(W, H, camera).astype(int)
        frames = viewer.frames(timeout=30)
        with_overlays = frames.get(30).image.astype(int)
        assert np.abs(with_overlays - plain).max() > 40  # grid and axes are there
        viewer.update(overlays=False)
        hidden = frame_where(frames, lambda f: f.state_revision == viewer.state().state_revision)
        assert np.abs(hidden.image.astype(int) - plain).max() <= 1
        viewer.update(overlays={"grid": False, "axes": False}, mode="translate", selected=sphere)
        handle = frame_where(frames, lambda f: f.state_revision == viewer.state().state_revision)
        # The x arrow is red, drawn on top of the sphere and the ground.
        red = (handle.image[..., 0] > 180) & (handle.image[..., 1] < 90) & (handle.image[..., 2] < 90)
        assert red.sum() > 20
        frames.cancel()
    with pytest.raises(ValueError):
        client.open_viewer(W, H, overlays={"grids": False})


def test_manipulator_drag_from_a_script(client):
    """The same manipulators as dfm-gui, driven by pixels: grab the x arrow of a sphere
    at the origin and drag it right; the inserted transform moves along +x only, and the
    whole drag is one undo step."""
    sphere = client.scene.sphere(radius=0.5)
    camera = dfm.Camera(eye=(0, 1.5, 8), target=(0, 0, 0), fov_y=45)
    with client.open_viewer(W, H, camera=camera, overlays={"grid": False}) as viewer:
        viewer.update(mode="translate", selected=sphere)
        # The x arrow starts at the centre of the image and points right: find it.
        row = [viewer.manipulate("hover", x, H / 2 + 1)["handle"] for x in range(W // 2, W)]
        assert "translate_x" in row
        grab_x = W // 2 + row.index("translate_x") + 3
        assert viewer.manipulate("begin", 2, 2)["handle"] is None  # the sky: no handle
        result = viewer.drag((grab_x, H / 2 + 1), (grab_x + 20, H / 2 + 1), steps=4)
        assert result is not None and result["handle"] == "translate_x"
        tx, ty, tz = result["translation"]
        assert tx > 0.2 and abs(ty) < 1e-4 and abs(tz) < 1e-4
        assert result["node"].kind == "rigid_transform"
        assert sphere.parent == result["node"]
        assert client.undo().startswith("Translate")
        assert sphere.parent == client.scene.distance_field  # insertion undone with the drag
        with pytest.raises(ValueError):
            viewer.manipulate("twist", 0, 0)
        viewer.update(selected=None)
        with pytest.raises(dfm.FailedPrecondition):
            viewer.frame_selection()
        viewer.update(selected=sphere)
        state = viewer.frame_selection()
        target = state.message.cameras[0].target
        assert abs(target.x) < 1e-4 and abs(target.y) < 1e-4 and abs(target.z) < 1e-4
        # A group whose origin is not where its content is (an imported grid's frame
        # starts at a corner): framed around the content's box, not the origin.
        a = client.scene.add("sphere", radius=0.5)
        b = client.scene.add("sphere", radius=0.5)
        client.scene.add("rigid_transform", a, translation=(5, 0, 0))
        client.scene.add("rigid_transform", b, translation=(7, 0, 0))
        group = client.scene.add("rigid_transform", client.scene.add("union", a, b), translation=(0, 0, -2))
        viewer.update(selected=group)
        state = viewer.frame_selection()
        camera = state.message.cameras[0]
        assert abs(camera.target.x - 6) < 1e-3 and abs(camera.target.y) < 1e-3 and abs(camera.target.z + 2) < 1e-3
        eye = (camera.eye.x, camera.eye.y, camera.eye.z)
        distance = sum((e - t) ** 2 for e, t in zip(eye, (6, 0, -2))) ** 0.5
        assert 2.5 < distance < 12, distance  # the 3 x 1 x 1 box fills the view, no more
