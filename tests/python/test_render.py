"""client.render, client.render_frame, client.pick and Camera."""

import io

import numpy as np
import pytest
from PIL import Image

import dfm
from conftest import CAMERA

W, H = 64, 48


def test_camera_to_proto_and_back():
    cam = dfm.Camera(eye=(1, 2, 3), target=(0, 0.5, 0), up=(0, 1, 0), fov_y=30)
    p = cam.to_proto()
    assert (p.eye.x, p.eye.y, p.eye.z) == (1, 2, 3)
    assert p.target.y == 0.5 and p.fov_y == 30 and p.projection == p.PERSPECTIVE
    assert dfm.Camera.from_proto(p) == cam
    ortho = dfm.Camera.orthographic((0, 10, 0), (0, 0, 0), (0, 0, -1), 8)
    q = ortho.to_proto()
    assert q.projection == q.ORTHOGRAPHIC and q.ortho_height == 8 and q.up.z == -1
    assert dfm.Camera.from_proto(q).projection == "orthographic"
    assert "orthographic" in repr(ortho) and "fov_y=30" in repr(cam)
    with pytest.raises(ValueError):
        dfm.Camera((0, 0), (0, 0, 0))


def test_render_shape_and_content(client):
    client.scene.sphere(radius=1.0)  # red by default
    img = client.render(W, H, CAMERA)
    assert isinstance(img, np.ndarray)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    centre = img[H // 2, W // 2].astype(int)
    # the background: left and right corners alike (it may shade from top to bottom)
    for row in (0, -1):
        assert np.abs(img[row, 0].astype(int) - img[row, -1].astype(int)).max() <= 2
    assert np.abs(centre - img[0, 0].astype(int)).sum() > 60
    assert centre[0] > centre[1] + 30 and centre[0] > centre[2] + 30       # a red sphere
    client.scene.find_all(kind="sphere")[0].set(color=(0.1, 0.2, 0.9))
    centre = client.render(W, H, CAMERA)[H // 2, W // 2].astype(int)
    assert centre[2] > centre[0] + 30                                        # now blue


def test_render_background_follows_lighting(client):
    client.scene.lighting.set(background=(0, 0, 0))
    dark = client.render(W, H, CAMERA)
    client.scene.lighting.set(background=(1, 1, 1))
    bright = client.render(W, H, CAMERA)
    for y in (0, H // 2, H - 1):
        assert dark[y, 0].max() <= 5, y
        assert bright[y, 0].min() >= 220, y


def test_render_with_default_camera_and_orthographic(client):
    client.scene.sphere(radius=1.0)
    assert client.render(40, 30).shape == (30, 40, 3)  # the demo camera
    ortho = dfm.Camera.orthographic((0, 0, 10), (0, 0, 0), (0, 1, 0), height=2.5)
    img = client.render(W, H, ortho)
    # the unit sphere fills 2 / 2.5 of the height: 80 % of the rows at the centre column
    column = img[:, W // 2].astype(int)
    background = img[0, 0].astype(int)
    covered = np.sum(np.abs(column - background).sum(axis=1) > 30)
    assert abs(covered - 0.8 * H) <= 3


def test_render_size_is_validated_by_the_server(client):
    with pytest.raises(dfm.InvalidArgument):
        client.render(0, 10)
    with pytest.raises(dfm.InvalidArgument):
        client.render(4097, 10)
    with pytest.raises(TypeError):
        client.render(10.5, 10)


def test_render_frame_png_and_jpeg(client):
    client.scene.sphere(radius=1.0)
    raw = client.render(W, H, CAMERA)
    png = client.render_frame(W, H, CAMERA, encoding="png")
    assert png.encoding == "PNG" and png.data[:8] == b"\x89PNG\r\n\x1a\n"
    assert (png.width, png.height) == (W, H)
    assert np.abs(png.image.astype(int) - raw.astype(int)).max() <= 1
    jpg = client.render_frame(W, H, CAMERA, encoding="jpeg", jpeg_quality=95)
    assert jpg.encoding == "JPEG" and jpg.data[:2] == b"\xff\xd8"
    assert np.abs(jpg.image.astype(int) - raw.astype(int)).mean() < 6
    with Image.open(io.BytesIO(jpg._repr_png_())) as im:
        assert im.format == "PNG" and im.size == (W, H)
    with pytest.raises(ValueError):
        client.render_frame(W, H, encoding="gif")


def test_pick_centre_and_corner(client):
    sphere = client.scene.sphere(radius=1.0)
    assert client.pick(W // 2, H // 2, W, H, CAMERA) == sphere
    assert client.pick(0, 0, W, H, CAMERA) is None
    assert client.pick(W - 1, H - 1, W, H, CAMERA) is None
    hit = client.pick_hit(W // 2, H // 2, W, H, CAMERA)
    assert hit.node == sphere
    assert np.linalg.norm(hit.position) == pytest.approx(1.0, abs=0.02)  # on the surface
    assert hit.position[2] > 0.9                                         # the near side
    assert 0 <= hit.depth < 1
    miss = client.pick_hit(0, 0, W, H, CAMERA)
    assert miss.node is None and miss.depth == pytest.approx(1.0)


def test_pick_selects_the_outermost_boolean(client):
    scene = client.scene
    a = scene.sphere(radius=1.0)
    t = a.translate(0.1, 0, 0)
    b = scene.box(size=(0.5, 0.5, 3))
    diff = scene.difference(t, b)
    assert client.pick(W // 2 - 8, H // 2, W, H, CAMERA) == diff   # not the sphere
    assert client.pick(W // 2, H // 2, W, H, CAMERA) is None        # through the hole
    u = scene.union(diff)
    assert client.pick(W // 2 - 8, H // 2, W, H, CAMERA) == u       # a group selects as one
    with pytest.raises(ValueError):
        client.pick(-1, 0, W, H, CAMERA)
    with pytest.raises(dfm.InvalidArgument, match="outside"):
        client.pick(W, 0, W, H, CAMERA)


def test_render_supersample_softens_the_silhouette_only(client):
    """client.render(supersample=2): 2x2 supersampling (RenderImage.supersample). The
    silhouette gets intermediate colours, the inside of the sphere and the background stay
    as they are, and a supersample the proto does not define is refused."""
    client.scene.sphere(radius=1.0)
    plain = client.render(W, H, CAMERA).astype(int)
    smooth = client.render(W, H, CAMERA, supersample=2).astype(int)
    assert plain.shape == smooth.shape
    diff = np.abs(plain - smooth).sum(axis=2)
    changed = diff > 12
    # the changed pixels are on the silhouette: where the plain image jumps from one pixel
    # to the next (the sphere's shading and the background's gradient never do)
    jump = np.zeros(plain.shape[:2], dtype=int)
    jump[1:-1, 1:-1] = np.max([np.abs(plain[1:-1, 1:-1] - plain[r0:r1, c0:c1]).sum(axis=2)
                               for r0, r1, c0, c1 in ((0, -2, 1, -1), (2, None, 1, -1),
                                                      (1, -1, 0, -2), (1, -1, 2, None))],
                              axis=0)
    edge = jump > 40
    assert changed.sum() >= 20, "a supersampled sphere has a softened outline"
    assert (changed & ~edge).sum() <= changed.sum() // 4, "changes away from the outline"
    assert diff[H // 2, W // 2] <= 12 and diff[0, 0] <= 3
    with pytest.raises(ValueError, match="supersample"):
        client.render(W, H, CAMERA, supersample=4)
    request = dfm._stubs.pb.RenderImageRequest(width=W, height=H, supersample=3)
    with pytest.raises(dfm.InvalidArgument, match="supersample"):
        client._call("RenderImage", request)
