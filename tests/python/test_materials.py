"""Materials and textures (thesis §4.5, §5.9) through the Python API against a real server:
image uploads and their refusals, the parameterizations of §4.5.1 checked texel by texel
on rendered frames, solid textures, displacement maps (CPU and GPU agreeing), the
environment background and scene files that keep their images.

Every rendered image is written to build/test_output/textures/ to be looked at.
"""

import io
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import dfm

OUTPUT = Path(__file__).resolve().parents[2] / "build" / "test_output" / "textures"
W, H = 240, 180

# The lat-long grid test image: 512 x 256, 16 x 8 cells, each a colour of its own, with
# dark grid lines between them.
CELLS_S, CELLS_T = 16, 8
IMAGE_W, IMAGE_H = 512, 256


def cell_color(i, j):
    return (24 + 14 * i, 30 + 28 * j, 200 if (i + j) % 2 else 60)


def grid_image(fmt="PNG"):
    cw, ch = IMAGE_W // CELLS_S, IMAGE_H // CELLS_T
    a = np.zeros((IMAGE_H, IMAGE_W, 3), np.uint8)
    for j in range(CELLS_T):
        for i in range(CELLS_S):
            a[j * ch:(j + 1) * ch, i * cw:(i + 1) * cw] = cell_color(i, j)
    a[::ch, :] = 20
    a[:, ::cw] = 20
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, fmt, **({"quality": 95} if fmt == "JPEG" else {}))
    return buf.getvalue()


def save(name, image):
    OUTPUT.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(OUTPUT / f"{name}.png")


# -- an independent implementation of the parameterizations (shaders/sdf/texturing.glsl) --

def longitude(q):
    return 0.5 + math.atan2(q[0], q[2]) / (2 * math.pi)


def tex_box(q, ext):
    a = [abs(q[i]) / ext[i] for i in range(3)]
    n = [0.5 * q[i] / ext[i] for i in range(3)]
    if a[0] >= a[1] and a[0] >= a[2]:
        return (-n[2] if q[0] > 0 else n[2]) + 0.5, n[1] + 0.5
    if a[1] >= a[2]:
        return n[0] + 0.5, (-n[2] if q[1] > 0 else n[2]) + 0.5
    return (n[0] if q[2] > 0 else -n[0]) + 0.5, n[1] + 0.5


def tex_map(mode, q, ext):
    if mode == "sphere":
        r = math.sqrt(sum(c * c for c in q))
        return longitude(q), 1 - math.acos(max(-1, min(1, q[1] / r))) / math.pi
    if mode == "box":
        return tex_box(q, ext)
    if mode == "cylinder":
        return longitude(q), 0.5 + 0.5 * q[1] / ext[1]
    if mode == "torus":
        big_r = ext[0] - ext[1]
        t = math.atan2(q[1], math.hypot(q[0], q[2]) - big_r) / (2 * math.pi)
        return longitude(q), t % 1.0
    if mode == "bounding_box":
        m = max(abs(q[i]) / ext[i] for i in range(3))
        return tex_box([c / m for c in q], ext)
    if mode == "planar":  # along +y
        return q[0], -q[2]
    raise AssertionError(mode)


def box_ambiguous(q, ext, mode):
    """Points where two faces of the mapping box nearly tie (a pick's rounding could
    choose the other face)."""
    if mode not in ("box", "bounding_box"):
        return False
    a = sorted(abs(q[i]) / ext[i] for i in range(3))
    return a[2] - a[1] < 0.03 * a[2]


def expected_cell(s, t):
    """The grid cell (i, j) at texture coordinates (s, t), or None near a cell border."""
    x = (s % 1.0) * CELLS_S
    y = (1.0 - (t % 1.0)) * CELLS_T
    fx, fy = x - math.floor(x), y - math.floor(y)
    if not (0.22 < fx < 0.78 and 0.22 < fy < 0.78):
        return None
    return int(x) % CELLS_S, int(y) % CELLS_T


def flat_lighting(client):
    """Shading that shows the albedo as it is: no lights, white ambient, no AO."""
    for light in [n for n in client.scene.lighting.children if n.kind == "point_light"]:
        light.delete()
    client.scene.lighting.set(ambient=(1, 1, 1))
    client.scene.set_render_settings(ao_samples=0)


def check_texels(client, node, mode, ext, camera, name, to_local=lambda p: p, step=8):
    """Renders, then at picked surface points compares the rendered pixel with the grid
    cell the parameterization names. Returns how many points were checked."""
    image = client.render(W, H, camera=camera)
    save(name, image)
    checked, wrong = 0, []
    for y in range(step // 2, H, step):
        for x in range(step // 2, W, step):
            hit = client.pick_hit(x, y, W, H, camera=camera)
            if hit.node != node:
                continue
            q = to_local(np.asarray(hit.position))
            if box_ambiguous(q, ext, mode):
                continue
            cell = expected_cell(*tex_map(mode, q, ext))
            if cell is None:
                continue
            checked += 1
            want = np.array(cell_color(*cell))
            got = image[y, x].astype(int)
            if np.abs(got - want).max() > 14:
                wrong.append(((x, y), tuple(q.round(3)), cell, tuple(got)))
    assert not wrong, f"{name}: {len(wrong)} of {checked} texels wrong, e.g. {wrong[:4]}"
    return checked


@pytest.fixture
def grid_material(client):
    flat_lighting(client)
    return client.scene.image(grid_image(), name="Lat-long grid", color=(1, 1, 1))


CAM_FRONT = dfm.Camera(eye=(0.4, 1.3, 3.6), target=(0, 0, 0), fov_y=45)
CAM_CORNER = dfm.Camera(eye=(2.4, 1.9, 3.0), target=(0, 0, 0), fov_y=45)


def test_image_material_is_an_asset_and_a_material(client, grid_material):
    assert grid_material.kind == "material"
    assert grid_material["type"] == 1
    assets = client.scene.assets()
    images = [a for a in assets if a.kind == "image"]
    assert len(images) == 1 and images[0].id == grid_material["image"]
    assert (images[0].width, images[0].height, images[0].format) == (IMAGE_W, IMAGE_H, "png")
    assert grid_material in client.scene.materials()
    # The texture as the renderer samples it: the image stretched onto the layer square,
    # top row first, so the top-left cell is cell (0, 0).
    layer = client.image_texture(images[0].id, max_size=256)
    assert layer.shape == (256, 256, 4)
    assert np.abs(layer[10, 6, :3].astype(int) - cell_color(0, 0)).max() <= 3
    assert np.abs(layer[250, 250, :3].astype(int) - cell_color(15, 7)).max() <= 3
    # Once a program samples it, the image is one 1024 x 1024 RGBA8 layer on the GPU.
    client.scene.add("sphere", material=grid_material)
    client.render(32, 24)
    info = client.info()
    assert info["image_count"] == 1
    assert info["image_gpu_bytes"] == 1024 * 1024 * 4


@pytest.mark.parametrize("kind,params,mode,ext,camera", [
    ("sphere", {"radius": 1.0}, "sphere", (1, 1, 1), CAM_FRONT),
    ("box", {"size": (1.6, 1.2, 1.4)}, "box", (0.8, 0.6, 0.7), CAM_CORNER),
    ("cylinder", {"radius": 0.8, "height": 1.6}, "cylinder", (0.8, 0.8, 0.8), CAM_FRONT),
    ("torus", {"outer_radius": 1.0, "inner_radius": 0.4}, "torus", (1.4, 0.4, 1.4),
     dfm.Camera(eye=(0.3, 2.6, 2.6), target=(0, 0, 0), fov_y=45)),
])
def test_canonical_parameterizations(client, grid_material, kind, params, mode, ext, camera):
    node = client.scene.add(kind, material=grid_material, **params)
    assert check_texels(client, node, mode, ext, camera, f"mapping_{kind}") >= 25


def test_cone_uses_the_cylinder_map_about_its_centre(client, grid_material):
    # The cone's apex is at the origin and its cap at y = h: its mapping box is centred at
    # h / 2, so t runs 0 to 1 from apex to cap.
    cone = client.scene.add("cone", radius=0.9, height=1.6, material=grid_material)
    camera = dfm.Camera(eye=(0.3, 1.6, 3.4), target=(0, 0.7, 0), fov_y=45)
    n = check_texels(client, cone, "cylinder", (0.9, 0.8, 0.9), camera, "mapping_cone",
                     to_local=lambda p: p - np.array([0, 0.8, 0]))
    assert n >= 20


def test_two_part_mappings(client, grid_material):
    # §4.5.1's arbitrary surfaces: through a bounding sphere (the sphere map, which needs no
    # radius) and through a bounding box (points pushed onto the box along rays from its
    # centre, then mapped as a box).
    capsule = client.scene.add("capsule", radius=0.5, height=1.0, material=grid_material,
                               mapping="sphere")
    assert check_texels(client, capsule, "sphere", (1, 1, 1), CAM_FRONT, "mapping_two_part_sphere") >= 20
    capsule.delete()
    prism = client.scene.add("hex_prism", radius=0.9, height=1.2, material=grid_material,
                             mapping="bounding_box")
    assert check_texels(client, prism, "bounding_box", (0.9, 0.6, 0.9), CAM_CORNER,
                        "mapping_two_part_box") >= 20


def test_planar_mapping_on_a_plane(client, grid_material):
    plane = client.scene.add("plane", material=grid_material, texture_scale=(0.5, 0.5, 1))
    camera = dfm.Camera(eye=(0.2, 3.0, 1.0), target=(0.3, 0, -0.6), fov_y=50)

    def check(image_name):
        # planar along +y: (s, t) = (x, -z) per unit, then scaled by 1/2.
        image = client.render(W, H, camera=camera)
        save(image_name, image)
        checked = 0
        for y in range(6, H, 12):
            for x in range(6, W, 12):
                hit = client.pick_hit(x, y, W, H, camera=camera)
                if hit.node != plane:
                    continue
                s, t = tex_map("planar", hit.position, (0, 1, 0))
                cell = expected_cell(0.5 * s, 0.5 * t)
                if cell is None:
                    continue
                checked += 1
                assert np.abs(image[y, x].astype(int) - cell_color(*cell)).max() <= 14, (x, y, cell)
        return checked
    assert check("mapping_planar") >= 25


def test_texture_follows_its_object_and_offset_scale_apply(client, grid_material):
    box = client.scene.add("box", size=(1.6, 1.2, 1.4), material=grid_material)
    xf = box.translate(0.3, 0.1, -0.2)
    assert box.rotate((0, 1, 0), 25) == xf  # one rigid transform: world = R p + t
    angle = math.radians(25)
    c, s = math.cos(angle), math.sin(angle)

    def to_local(p):  # R_y(25)^-1 (p - t)
        d = p - np.array([0.3, 0.1, -0.2])
        return np.array([c * d[0] - s * d[2], d[1], s * d[0] + c * d[2]])

    assert check_texels(client, box, "box", (0.8, 0.6, 0.7), CAM_CORNER, "mapping_box_moved",
                        to_local=to_local) >= 25
    # Offset and scale (§5.9.2): (s, t) -> (s * 2 + 0.25, t * 1 + 0.5) on the same box.
    box.set(texture_scale=(2, 1, 1), texture_offset=(0.25, 0.5, 0))
    image = client.render(W, H, camera=CAM_CORNER)
    save("mapping_box_offset_scale", image)
    checked = 0
    for y in range(4, H, 8):
        for x in range(4, W, 8):
            hit = client.pick_hit(x, y, W, H, camera=CAM_CORNER)
            if hit.node != box:
                continue
            q = to_local(np.asarray(hit.position))
            if box_ambiguous(q, (0.8, 0.6, 0.7), "box"):
                continue
            s0, t0 = tex_map("box", q, (0.8, 0.6, 0.7))
            cell = expected_cell(2 * s0 + 0.25, t0 + 0.5)
            if cell is None:
                continue
            checked += 1
            assert np.abs(image[y, x].astype(int) - cell_color(*cell)).max() <= 14, (x, y, cell)
    assert checked >= 20


def test_jpeg_images_and_material_edits_do_not_recompile(client):
    flat_lighting(client)
    jpeg = client.scene.image(grid_image("JPEG"), name="JPEG grid", color=(1, 1, 1))
    assert [a.format for a in client.scene.assets() if a.id == jpeg["image"]] == ["jpeg"]
    sphere = client.scene.add("sphere", radius=1.0)
    topology = client.scene.get().topology_revision
    sphere.set(material=jpeg)  # assigning is a parameter edit
    jpeg.set(color=(1, 0.5, 0.5))  # so is editing the material
    assert client.scene.get().topology_revision == topology
    image = client.render(W, H, camera=CAM_FRONT)
    save("jpeg_tinted", image)
    # The centre of the view is (0, 0, 1) on the sphere: s = 1/2, t = 1/2, the cell
    # (8, 4) tinted by (1, 0.5, 0.5) in linear light.
    hit = client.pick_hit(W // 2, H // 2, W, H, camera=CAM_FRONT)
    q = np.asarray(hit.position)
    cell = expected_cell(*tex_map("sphere", q, (1, 1, 1)))
    if cell is not None:
        want = np.array(cell_color(*cell), float)
        want[1:] = 255 * ((want[1:] / 255) ** 2.2 * 0.5) ** (1 / 2.2)
        assert np.abs(image[H // 2, W // 2].astype(int) - want).max() <= 16


def test_refused_uploads_store_nothing(client):
    sphere = client.scene.add("sphere", radius=1.0)
    before = client.scene.get()
    before_assets = client.scene.assets()
    png = grid_image()
    huge = Image.new("RGB", (4097, 2))
    buf = io.BytesIO()
    huge.save(buf, "PNG")
    bad = {
        "text": b"hello, this is not an image",
        "empty": b"",
        "truncated png": png[: len(png) // 3],
        "png header then junk": png[:8] + b"\x00" * 200,
        "damaged jpeg": b"\xff\xd8\xff\xe0" + b"\x13" * 300,
        "4097 pixels wide": buf.getvalue(),
        "over 8 MiB": png[:8] + b"\x00" * (8 * 1024 * 1024 + 1),
    }
    for what, data in bad.items():
        with pytest.raises(dfm.InvalidArgument) as e:
            client.scene.image(data, name=what)
        message = str(e.value)
        assert "PNG" in message or "JPEG" in message or "image" in message, (what, message)
    assert client.scene.get().revision == before.revision
    assert client.scene.assets() == before_assets
    assert not client.scene.materials()
    # A material reference must name a material; displacement and environment an image one.
    checker = client.scene.material("checker")
    with pytest.raises(dfm.FailedPrecondition):
        sphere.set(material=sphere.id)
    with pytest.raises(dfm.FailedPrecondition):
        sphere.set(displacement=checker)
    with pytest.raises(dfm.FailedPrecondition):
        client.scene.lighting.set(background_mode="sphere", environment=checker)
    # A material in use cannot be deleted; the error names the user.
    sphere.set(material=checker)
    with pytest.raises(dfm.FailedPrecondition) as e:
        checker.delete()
    assert "Sphere" in str(e.value)
    assert checker.exists()


def test_solid_textures(client):
    flat_lighting(client)
    checker = client.scene.material("checker", color=(0.9, 0.9, 0.9), color2=(0.05, 0.05, 0.05),
                                    frequency=2.0)
    box = client.scene.add("box", size=(1.5, 1.5, 1.5), material=checker)
    camera = CAM_CORNER
    image = client.render(W, H, camera=camera)
    save("solid_checker", image)
    # 3D checks of side 1/2 in the object's space: the colour at a hit is set by the parity
    # of floor(2 x) + floor(2 y) + floor(2 z).
    checked = 0
    for y in range(6, H, 10):
        for x in range(6, W, 10):
            hit = client.pick_hit(x, y, W, H, camera=camera)
            if hit.node != box:
                continue
            q = 2.0 * np.asarray(hit.position)
            if np.any(np.abs(q - np.round(q)) < 0.08):  # near a check boundary
                continue
            light = int(np.floor(q).sum()) % 2 == 0
            v = image[y, x].astype(int)
            assert (v.min() > 200) if light else (v.max() < 90), (x, y, q, v)
            checked += 1
    assert checked >= 20
    # Wood and marble: both colours appear, and the pattern is not constant.
    for kind in ("wood", "marble"):
        m = client.scene.material(kind, color=(0.8, 0.6, 0.3), color2=(0.3, 0.15, 0.05))
        box.set(material=m)
        img = client.render(W, H, camera=camera)
        save(f"solid_{kind}", img)
        on = img[client_mask(client, box, camera)]
        assert on.std(axis=0).max() > 12, kind


def client_mask(client, node, camera, step=1):
    """Pixels of `node` in a W x H frame, from the id target through picks on a coarse grid
    scaled up (cheap enough for a test)."""
    mask = np.zeros((H, W), bool)
    for y in range(4, H, 8):
        for x in range(4, W, 8):
            if client.pick(x, y, W, H, camera=camera) == node:
                mask[y - 4:y + 4, x - 4:x + 4] = True
    return mask


def stripes_image():
    """A smooth height map: luminance 0.5 + 0.5 sin(2 pi * 4 s), constant along t."""
    s = (np.arange(256) + 0.5) / 256
    row = (127.5 + 127.5 * np.sin(2 * np.pi * 4 * s)).round().astype(np.uint8)
    a = np.repeat(np.repeat(row[None, :, None], 128, axis=0), 3, axis=2)
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, "PNG")
    return buf.getvalue()


def sample_linear(layer, s, t):
    """GL_LINEAR with GL_REPEAT on an (N, N, 4) layer given top row first."""
    n = layer.shape[0]
    img = layer[::-1].astype(float) / 255  # row 0 at the bottom, as GL
    u, v = s * n - 0.5, t * n - 0.5
    x0, y0 = math.floor(u), math.floor(v)
    fx, fy = u - x0, v - y0
    def tx(x, y):
        return img[y % n, x % n, :3]
    c = ((tx(x0, y0) * (1 - fx) + tx(x0 + 1, y0) * fx) * (1 - fy) +
         (tx(x0, y0 + 1) * (1 - fx) + tx(x0 + 1, y0 + 1) * fx) * fy)
    return float(np.dot(c, [0.2126, 0.7152, 0.0722]))


def test_displacement_map_cpu_matches_formula_and_gpu(client):
    flat_lighting(client)
    bumps = client.scene.image(stripes_image(), name="Stripes")
    sphere = client.scene.add("sphere", radius=1.0)
    topology = client.scene.get().topology_revision
    sphere.set(displacement=bumps, displacement_amount=0.08)
    assert client.scene.get().topology_revision > topology  # a displacement map is code
    layer = client.image_texture(bumps["image"])
    assert layer.shape == (1024, 1024, 4)
    rng = np.random.default_rng(7)
    dirs = rng.normal(size=(60, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    points = dirs * rng.uniform(0.9, 1.3, size=(60, 1))
    got = client.distance(points)
    want = []
    for p in points:
        s, t = tex_map("sphere", p, (1, 1, 1))
        want.append(np.linalg.norm(p) - 1.0 - 0.08 * sample_linear(layer, s, t))
    want = np.array(want)
    # Near the surface the field is the displaced distance times one constant factor in
    # (0, 1] (the object keeps its Lipschitz factor); outside the band of 0.08 + 0.05 the
    # undisplaced distance minus 0.08 stands in. Both have the formula's sign.
    plain = np.linalg.norm(points, axis=1) - 1.0
    far = np.abs(plain) > 0.08 + 0.05
    np.testing.assert_allclose(got[far], plain[far] - 0.08 * np.sign(plain[far]), atol=1e-6)
    near = ~far & (np.abs(want) > 1e-3)
    assert near.sum() >= 10
    ratio = got[near] / want[near]
    assert 0.05 < ratio.min() and ratio.max() <= 1.0 + 1e-4
    np.testing.assert_allclose(ratio, ratio.mean(), rtol=1e-3)
    assert np.all(np.sign(got) == np.sign(want))
    # The GPU displaces alike: every surface point it hits is on the CPU's surface.
    camera = CAM_FRONT
    image = client.render(W, H, camera=camera)
    save("displaced_sphere", image)
    hits = [client.pick_hit(x, y, W, H, camera=camera) for y in range(20, H, 20) for x in range(20, W, 20)]
    on = np.array([h.position for h in hits if h.node == sphere])
    assert len(on) >= 20
    assert np.abs(client.distance(on)).max() < 0.01
    # Displaced outward where the map is bright: points on the equator at s = 1/16
    # (luminance 1) lie further out than at s = 3/16 (luminance 0).
    def radius_at(s):
        ang = 2 * math.pi * (s - 0.5)  # s = 1/2 + atan2(x, z) / 2 pi
        d = np.array([math.sin(ang), 0.0, math.cos(ang)])
        rs = np.linspace(0.95, 1.15, 401)
        return rs[np.argmin(np.abs(client.distance(np.outer(rs, d))))]
    assert radius_at(1 / 16) > radius_at(3 / 16) + 0.06


def test_environment_background(client):
    flat_lighting(client)
    env = client.scene.image(grid_image(), name="Sky grid")
    camera = dfm.Camera(eye=(0, 0, 0), target=(0, 0, -1), fov_y=40)
    plain = client.render(W, H, camera=camera)
    client.scene.lighting.set(background_mode="sphere", environment=env)
    image = client.render(W, H, camera=camera)
    save("environment_sphere", image)
    assert not np.array_equal(plain, image)
    # Looking along -z from inside, the centre of the view is the direction (0, 0, -1):
    # mirrored longitude of the inside-out sphere, s = 1/2 + atan2(0, -1) / 2 pi = 1 (the
    # seam; cells 15 or 0), t = 1/2 (rows 3 or 4). Slightly right of the centre is s just
    # past 0: cell 0.
    right = image[H // 2 - 8, W // 2 + 12].astype(int)
    assert np.abs(right - cell_color(0, 3)).max() <= 16, right
    client.scene.lighting.set(background_mode="box")
    box = client.render(W, H, camera=camera)
    save("environment_box", box)
    assert not np.array_equal(box, image)


def test_scene_files_keep_images(client, tmp_path):
    flat_lighting(client)
    grid = client.scene.image(grid_image(), name="Saved grid", color=(1, 1, 1))
    client.scene.add("sphere", radius=1.0, material=grid)
    before = client.render(W, H, camera=CAM_FRONT)
    path = tmp_path / "textured.json"
    client.save(path)
    client.load(Path(__file__).parent / "data" / "empty_scene.json")
    assert not [a for a in client.scene.assets() if a.kind == "image"]
    client.load(path)
    after = client.render(W, H, camera=CAM_FRONT)
    assert np.array_equal(before, after)
    assert [a.name for a in client.scene.assets() if a.kind == "image"] == ["Saved grid"]
    # Deleting the last material naming an image drops the image; undo brings both back.
    sphere = client.scene.find_all(kind="sphere")[0]
    sphere.set(material=0)
    client.scene.materials()[0].delete()
    assert not [a for a in client.scene.assets() if a.kind == "image"]
    client.undo()
    assert [a.name for a in client.scene.assets() if a.kind == "image"] == ["Saved grid"]
