"""client.slice: distance analysis (§5.10) against the CPU distance query."""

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
