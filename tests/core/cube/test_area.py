"""The exact area filter (core/cube/area*.py) against brute-force box integration.

The reference integrates the source's piecewise-constant pixels over every
texel with ``k x k`` sub-texels (each takes the pixel holding its centre,
weighted by its exact solid angle): an independent computation that shares no
code with the filter's column integrals, ray walks or task split.
"""

import numpy as np
import pytest

from envtool.core import conventions as C
from envtool.core._shared import parallel
from envtool.core.cube import area, area_polar
from envtool.core.cube import projections as P


def box_reference(image, n, convention, k):
    conv = C.get_latlong_convention(convention)
    height, width, channels = image.shape
    fine = n * k
    u, v = C.directions_to_latlong(C.face_directions(fine, dtype=np.float64), conv)
    if conv.edge_inclusive:  # pixel centres on the edges: the first and last are half pixels
        j = np.rint(u * (width - 1)).astype(int)
        i = np.rint(v * (height - 1)).astype(int)
    else:
        j = np.floor(u * width).astype(int) % width
        i = np.clip(np.floor(v * height).astype(int), 0, height - 1)
    omega = C.face_texel_solid_angles(fine)
    mass = (image[i, j] * omega[..., None]).reshape(6, n, k, n, k, channels).sum(axis=(2, 4))
    return mass / omega.reshape(n, k, n, k).sum(axis=(1, 3))[None, :, :, None]


CASES = [
    # height, width, face size, convention, channels
    (24, 48, 6, "cmft", 3),
    (24, 47, 5, "cmft", 1),  # odd width, odd size: the polar quadrants share a row and column
    (23, 50, 2, "gltf", 4),  # width not divisible by 4 or 8: the side faces see different columns
    (24, 49, 4, "openexr", 3),  # edge-inclusive: half pixels at the seam and the poles
    (12, 26, 1, "blender", 2),  # one texel per face
    (16, 36, 3, "blender", 1),
]


@pytest.mark.parametrize(("height", "width", "n", "convention", "channels"), CASES)
def test_area_filter_is_the_box_integral_of_the_pixels(height, width, n, convention, channels):
    rng = np.random.default_rng(height * width + n)
    image = rng.random((height, width, channels), dtype=np.float32)
    faces = P.latlong_to_cube(image, n, filter="area", convention=convention)
    reference = box_reference(image, n, convention, k=96)
    # the filter's own approximation (documented in core/cube/area.py): a side
    # face takes a column's latitudes at its mid-longitude, a polar face walks
    # each column (or sub-wedge) along its middle ray, so a wedge cut by a texel
    # edge goes whole to one side. With these few, wide columns that is up to
    # ~4e-2 on a texel and ~4e-3 on average (the reference's own error is 10x
    # smaller at k = 96); a texel mirrored, shifted or taken from the wrong face
    # is off by ~0.3 and moves the mean by more than 1e-2
    error = np.abs(faces - reference)
    assert error.max() < 6e-2, error.max()
    assert error.mean() < 6e-3, error.mean()


@pytest.mark.parametrize(("height", "width", "n", "convention", "channels"), CASES)
def test_area_filter_reproduces_a_constant_map_exactly(height, width, n, convention, channels):
    value = np.float32([0.25, 3.0, 1e4, 1.0][:channels])
    image = np.broadcast_to(value, (height, width, channels)).copy()
    faces = P.latlong_to_cube(image, n, filter="area", convention=convention)
    np.testing.assert_allclose(faces, np.broadcast_to(value, faces.shape), rtol=2e-6)


@pytest.mark.parametrize("n", [8, 9])
@pytest.mark.parametrize("flip", ["north-south", "east-west"])
def test_mirrored_map_gives_mirrored_faces(n, flip):
    """-Y is computed from +Y's walks, the rays with sc < 0 from those with sc > 0:
    each must match the direct computation of its mirror image."""
    rng = np.random.default_rng(5)
    image = rng.random((40, 81, 2), dtype=np.float32)  # odd width: a ray at phi = 0
    faces = P.latlong_to_cube(image, n, filter="area")
    if flip == "north-south":
        mirrored = P.latlong_to_cube(image[::-1].copy(), n, filter="area")
        axis = 1  # cmft: rows run from +Y to -Y, so y -> -y
    else:
        mirrored = P.latlong_to_cube(image[:, ::-1].copy(), n, filter="area")
        axis = 0  # u -> 1 - u, so x -> -x
    d = C.face_directions(n, dtype=np.float64).copy()
    d[..., axis] *= -1
    face, s, t = C.directions_to_cube(d)
    i, j = np.rint(t * n - 0.5).astype(int), np.rint(s * n - 0.5).astype(int)
    np.testing.assert_allclose(mirrored, faces[face, i, j], rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("n", [8, 7])
def test_task_split_changes_nothing_but_rounding(monkeypatch, n):
    rng = np.random.default_rng(n)
    image = rng.gamma(0.5, 2.0, (48, 96, 3)).astype(np.float32)
    whole = P.latlong_to_cube(image, n, filter="area")
    # blocks of one or two rays and one texel column: tables over a few rows only
    monkeypatch.setattr(area_polar, "_LOOKUPS", 1)
    monkeypatch.setattr(area, "_SIDE_LOOKUPS", 1)
    results = []
    for workers in (1, 3):
        monkeypatch.setattr(parallel, "worker_count", lambda w=workers: w)
        results.append(P.latlong_to_cube(image, n, filter="area"))
    assert results[0].tobytes() == results[1].tobytes()
    np.testing.assert_allclose(results[0], whole, rtol=1e-6, atol=1e-7 * image.max())
