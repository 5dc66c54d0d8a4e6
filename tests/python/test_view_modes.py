"""View modes and anti-aliasing through the Python API: open_viewer(view_mode=...),
viewer.update(view_mode=..., quality={"supersample": 2}) and their state."""

import time

import numpy as np
import pytest

import dfm

W, H = 96, 72
CAMERA = dfm.Camera(eye=(0, 0, 6), target=(0, 0, 0), fov_y=45)


def frame_where(frames, predicate, timeout=30):
    deadline = time.monotonic() + timeout
    while True:
        f = frames.get(max(deadline - time.monotonic(), 0.01))
        if predicate(f):
            return f


def current(viewer, frames):
    rev = viewer.state().state_revision
    return frame_where(frames, lambda f: f.state_revision == rev and not f.reduced)


def test_view_modes_round_trip_and_are_validated(client):
    with client.open_viewer(W, H, camera=CAMERA, view_mode="work_image") as viewer:
        state = viewer.state()
        assert state.view_modes == ["work_image"]
        assert state.quality["supersample"] == 1  # anti-aliasing is off by default
        state = viewer.update(view_mode=["shaded", "shadows_ao"], quality={"supersample": 2})
        assert state.view_modes == ["shaded", "shadows_ao"]
        assert state.quality["supersample"] == 2
        assert viewer.update(view_mode=[]).view_modes == []
        with pytest.raises(ValueError):
            viewer.update(view_mode="thermal")
        with pytest.raises(dfm.InvalidArgument):
            viewer.update(quality={"supersample": 3})
        assert viewer.state().quality["supersample"] == 2  # the refused change changed nothing


def test_supersampling_smooths_the_edge_and_keeps_ids_exact(client):
    sphere = client.scene.sphere(radius=1.2)
    quality = {"encoding": "png"}
    with client.open_viewer(W, H, camera=CAMERA, quality=quality, overlays=False) as viewer:
        frames = viewer.frames(timeout=30)
        plain = current(viewer, frames).image.astype(int)
        viewer.update(quality={"encoding": "png", "supersample": 2})
        smooth = current(viewer, frames).image.astype(int)
        frames.cancel()
        # Along the middle row the sphere's edge: the plain frame jumps from background to
        # sphere; the supersampled one has pixels between the two.
        row = H // 2
        inside = plain[row, W // 2]
        outside = plain[row, 2]
        def between(p):
            t = np.dot(p - outside, inside - outside) / np.dot(inside - outside, inside - outside)
            return 0.15 < t < 0.85 and np.abs(p - (outside + t * (inside - outside))).max() < 40
        assert sum(between(smooth[row, x]) for x in range(W)) >= 1
        assert not np.array_equal(plain, smooth)
        # Ids stay exact: a pick anywhere on that row is the sphere or nothing.
        picked = {viewer.pick(x, row) for x in range(0, W, 2)}
        assert picked <= {sphere, None} and sphere in picked


def test_work_image_and_shadows_ao_frames(client):
    client.scene.sphere(radius=1.0)
    with client.open_viewer(W, H, camera=CAMERA, quality={"encoding": "png"},
                            overlays=False) as viewer:
        frames = viewer.frames(timeout=30)
        shaded = current(viewer, frames).image.astype(int)
        viewer.update(view_mode="work_image")
        work = current(viewer, frames).image.astype(int)
        viewer.update(view_mode="shadows_ao")
        grey = current(viewer, frames).image.astype(int)
        frames.cancel()
        # Work image colours lie on the map: one channel 0 everywhere (work_image.h).
        assert (work.min(axis=2) <= 1).all()
        assert not np.array_equal(work, shaded)
        assert (grey[..., 0] == grey[..., 1]).all() and (grey[..., 0] == grey[..., 2]).all()
