"""The test scene of thesis Fig. 4.16 against a real server: a box on the ground with a
sphere above it, whose shadow falls on the box and the ground, and a displaced torus,
rendered (a) with and without displacement mapping, (b) with and without ambient
occlusion, (c) with soft and with hard shadows; plus its work image (Fig. 4.14).

The images go to build/test_output/fig4_16/ (and the scene as scene.json) to be looked
at; the assertions check what each technique must change.
"""

import io
from pathlib import Path

import numpy as np
from PIL import Image

import dfm

OUTPUT = Path(__file__).resolve().parents[2] / "build" / "test_output" / "fig4_16"
W, H = 320, 240
CAMERA = dfm.Camera(eye=(0.6, 2.4, 5.2), target=(0.1, 0.45, 0), fov_y=42)


def save(name, image):
    OUTPUT.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(OUTPUT / f"{name}.png")


def bump_image():
    """A smooth height map: bumps in a 12 x 6 lattice of (s, t)."""
    s = (np.arange(512) + 0.5) / 512
    t = (np.arange(256) + 0.5) / 256
    h = 0.5 + 0.5 * np.outer(np.sin(2 * np.pi * 3 * t), np.sin(2 * np.pi * 12 * s))
    a = np.repeat((h * 255).round().astype(np.uint8)[:, :, None], 3, axis=2)
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, "PNG")
    return buf.getvalue()


def build(client):
    scene = client.scene
    for light in [n for n in scene.lighting.children if n.kind == "point_light"]:
        light.delete()
    key = scene.light(name="Key", position=(3.5, 6.0, 2.5), intensity=1.0, shadow=2, penumbra=6)
    scene.light(name="Fill", position=(-5, 3, 4), intensity=0.25, shadow=0)
    scene.add("plane", name="Ground", color=(0.75, 0.75, 0.72))
    box = scene.add("box", name="Box", size=(1.4, 0.8, 1.2), color=(0.35, 0.55, 0.85))
    box.translate(0.7, 0.4, 0.0)
    sphere = scene.add("sphere", name="Sphere", radius=0.42, color=(0.85, 0.25, 0.2))
    sphere.translate(0.1, 1.55, 0.25)
    bumps = scene.image(bump_image(), name="Bumps")
    torus = scene.add("torus", name="Torus", outer_radius=0.6, inner_radius=0.22,
                      color=(0.9, 0.7, 0.25), displacement=bumps, displacement_amount=0.06)
    torus.translate(-1.5, 0.3, 0.6)
    scene.set_render_settings(ao_samples=5, ao_step=0.1, ao_k1=3.0, ao_k2=1.0)
    return key, box, sphere, torus


def mask_of(client, node, reference):
    """The node's pixels: those that change when its colour does (shadows and occlusion
    do not depend on it). One render."""
    color = node["color"]
    node.set(color=(0.0, 1.0, 0.0) if color[1] < 0.5 else (1.0, 0.0, 1.0))
    changed = client.render(W, H, camera=CAMERA)
    node.set(color=color)
    return np.abs(changed.astype(int) - reference.astype(int)).max(axis=2) > 6


def luminance(image):
    return image.astype(float) @ np.array([0.2126, 0.7152, 0.0722])


def test_fig_4_16(client):
    key, box, sphere, torus = build(client)
    OUTPUT.mkdir(parents=True, exist_ok=True)
    client.save(OUTPUT / "scene.json")
    render = lambda: client.render(W, H, camera=CAMERA)

    # (a) displacement mapping: the torus's surface and silhouette change, nothing else.
    displaced = render()
    save("a_displacement", displaced)
    torus_mask = mask_of(client, torus, displaced)
    amount = torus["displacement_amount"]
    torus.set(displacement_amount=0.0)
    smooth = render()
    save("a_without_displacement", smooth)
    torus.set(displacement_amount=amount)
    diff = np.abs(displaced.astype(int) - smooth.astype(int)).max(axis=2)
    assert diff[torus_mask].mean() > 8
    far = ~np.roll(np.roll(torus_mask, 12, 0), 12, 1) & ~torus_mask & ~np.roll(torus_mask, -12, 1)
    far[:, : W // 2] = False  # the right half holds the box and sphere, far from the torus
    assert np.percentile(diff[far], 99) <= 2

    # (b) ambient occlusion darkens the creases (where the box meets the ground) and
    # leaves open ground alone (eq. 4.3 is zero for an open surface).
    with_ao = displaced
    client.scene.set_render_settings(ao_samples=0)
    without_ao = render()
    save("b_without_ao", without_ao)
    client.scene.set_render_settings(ao_samples=5)
    save("b_with_ao", with_ao)
    darker = luminance(without_ao) - luminance(with_ao)
    box_mask = mask_of(client, box, with_ao)
    # the ground just below the box's front face: the first non-box rows under its mask
    cols = np.where(box_mask.any(axis=0))[0]
    crease = []
    for x in cols[len(cols) // 4: 3 * len(cols) // 4]:
        bottom = np.where(box_mask[:, x])[0].max()
        crease.append(darker[bottom + 1: bottom + 4, x].mean())
    assert np.mean(crease) > 6, np.mean(crease)
    assert abs(darker[H - 6, W // 2]) < 2.5  # open ground near the camera

    # (c) soft versus hard shadows: with the sphere removed the shadow goes; the ratio of
    # shadowed to unshadowed brightness is two-valued for hard shadows and runs through
    # a penumbra for soft ones (§4.6.2).
    soft = with_ao
    key.set(shadow=1)
    hard = render()
    save("c_hard_shadows", hard)
    key.set(shadow=2)
    save("c_soft_shadows", soft)
    sphere_mask = mask_of(client, sphere, soft)
    sphere_xf = sphere.parent
    sphere_xf.set(translation=(0.1, 30.0, 0.25))  # out of the light's way
    unshadowed = render()
    save("c_no_sphere", unshadowed)
    sphere_xf.set(translation=(0.1, 1.55, 0.25))
    free = ~sphere_mask & ~torus_mask
    def penumbra_and_umbra(img):
        ratio = (luminance(img) + 1) / (luminance(unshadowed) + 1)
        r = ratio[free]
        return int(((r >= 0.6) & (r < 0.97)).sum()), int((r < 0.6).sum())
    soft_pen, soft_umbra = penumbra_and_umbra(soft)
    hard_pen, hard_umbra = penumbra_and_umbra(hard)
    assert hard_umbra > 150  # the sphere casts a real shadow
    # §4.6.2's penumbra only darkens, from the hard shadow's edge outward: many more
    # pixels between lit and dark, and at least the hard shadow's dark core.
    assert soft_pen > 2 * hard_pen and soft_pen > hard_pen + 600, (soft_pen, hard_pen)
    assert soft_umbra >= hard_umbra * 0.9

    # The work image of the same scene (Fig. 4.14): silhouettes cost the most steps.
    with client.open_viewer(W, H, camera=CAMERA, view_mode="work_image",
                            quality={"encoding": "png"}, overlays=False) as viewer:
        frames = viewer.frames(timeout=60)
        rev = viewer.state().state_revision
        while True:
            f = frames.get(60)
            if f.state_revision == rev and not f.reduced:
                break
        frames.cancel()
        save("work_image", f.image)

    # A montage of the panels for looking at.
    panels = [displaced, smooth, without_ao, hard, soft, f.image]
    montage = np.concatenate([np.concatenate(panels[:3], axis=1), np.concatenate(panels[3:], axis=1)])
    save("montage", montage)
