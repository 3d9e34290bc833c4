"""Cube layouts: exact round trips, and adjacency derived from the face table."""

from __future__ import annotations

import numpy as np
import pytest

from envtool.core import conventions as cv
from envtool.core.cube.layouts import (
    LAYOUTS,
    get_layout,
    layout_from_shape,
    pack_layout,
    unpack_layout,
)
from envtool.errors import InvalidInputError, ParameterError

RNG = np.random.default_rng(20261213)


def texel_angle(n: int) -> float:
    """Largest angle between neighbouring texel centres inside a face (at its centre)."""
    return 2 * np.arctan(1 / n)


def angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    dot = np.clip(np.sum(a * b, axis=-1), -1, 1)
    return np.arccos(dot)


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("n, c", [(1, 3), (4, 1), (7, 4), (16, 3)])
def test_round_trip_is_exact(layout, n, c):
    faces = RNG.standard_normal((6, n, n, c)).astype(np.float32)
    image = pack_layout(faces, layout)
    lay = get_layout(layout)
    assert image.shape == (lay.rows * n, lay.columns * n, c)
    assert image.dtype == np.float32
    back = unpack_layout(image, layout)
    assert back.dtype == np.float32
    np.testing.assert_array_equal(back, faces)
    # a new array, not a view of the image
    back[0, 0, 0, 0] = 1e9
    assert not np.any(image == 1e9)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_empty_cells_are_zero_including_alpha(layout):
    n = 5
    faces = np.ones((6, n, n, 4), dtype=np.float32)
    image = pack_layout(faces, layout)
    lay = get_layout(layout)
    covered = np.zeros(image.shape[:2], bool)
    for cell in lay.cells:
        covered[cell.row * n : (cell.row + 1) * n, cell.column * n : (cell.column + 1) * n] = True
    assert covered.sum() == 6 * n * n
    assert np.all(image[covered] == 1)
    assert np.all(image[~covered] == 0)


def test_layout_from_shape():
    assert layout_from_shape(384, 512) == "hcross"
    assert layout_from_shape(512, 384) == "vcross"
    assert layout_from_shape(64, 384) == "hstrip"
    assert layout_from_shape(384, 64) == "vstrip"
    assert layout_from_shape(3, 4) == "hcross" and layout_from_shape(1, 6) == "hstrip"
    for h, w in [(512, 1024), (256, 256), (383, 512), (0, 0), (0, 6), (100, 601)]:
        assert layout_from_shape(h, w) is None


def test_cells_match_the_documented_pictures():
    # hcross row 0 [., +Y, ., .], row 1 [-X, +Z, +X, -Z], row 2 [., -Y, ., .]
    px, nx, py, ny, pz, nz = range(6)
    cells = {f: (c.row, c.column) for f, c in enumerate(get_layout("hcross").cells)}
    assert cells == {py: (0, 1), nx: (1, 0), pz: (1, 1), px: (1, 2), nz: (1, 3), ny: (2, 1)}
    v = get_layout("vcross").cells
    assert {f: (c.row, c.column) for f, c in enumerate(v)} == {
        py: (0, 1),
        nx: (1, 0),
        pz: (1, 1),
        px: (1, 2),
        ny: (2, 1),
        nz: (3, 1),
    }
    assert [c.quarter_turns for c in v] == [0, 0, 0, 0, 0, 2]
    for strip in ("hstrip", "vstrip"):
        cells = get_layout(strip).cells
        assert [c.column if strip == "hstrip" else c.row for c in cells] == list(range(6))


def test_vcross_nz_is_flipped_in_x_and_y_as_cmft_stores_it():
    # cmft imageCrossFromCubemap: IMAGE_FACE_NEGATIVEZ | IMAGE_OP_FLIP_X | IMAGE_OP_FLIP_Y
    n = 6
    faces = RNG.random((6, n, n, 3)).astype(np.float32)
    image = pack_layout(faces, "vcross")
    np.testing.assert_array_equal(image[3 * n :, n : 2 * n], faces[5][::-1, ::-1])
    np.testing.assert_array_equal(pack_layout(faces, "hcross")[n : 2 * n, 3 * n :], faces[5])


def _direction_image(layout: str, n: int) -> np.ndarray:
    return pack_layout(cv.face_directions(n, dtype=np.float64), layout)


def _boundary_angles(img, n, row, col, direction):
    """Angles between texel directions on both sides of the boundary of cell (row, col).

    ``direction``: "below" (boundary between cell and the cell under it) or "right".
    """
    if direction == "below":
        a = img[(row + 1) * n - 1, col * n : (col + 1) * n]
        b = img[(row + 1) * n, col * n : (col + 1) * n]
    else:
        a = img[row * n : (row + 1) * n, (col + 1) * n - 1]
        b = img[row * n : (row + 1) * n, (col + 1) * n]
    return angles(a, b)


@pytest.mark.parametrize("layout", ["hcross", "vcross"])
@pytest.mark.parametrize("n", [4, 17, 64])
def test_cross_boundaries_touch_on_the_sphere(layout, n):
    img = _direction_image(layout, n)
    # texel centres on both sides of a true cube edge are about one texel apart
    # (half a texel each side, and the edge is where texels are smallest)
    limit = 1.01 * texel_angle(n)
    # +Y above +Z: +Y's bottom row touches +Z's top row
    assert _boundary_angles(img, n, 0, 1, "below").max() < limit
    # +Z above -Y
    assert _boundary_angles(img, n, 1, 1, "below").max() < limit
    # the row -X | +Z | +X (| -Z in hcross)
    for col in range(2 if layout == "vcross" else 3):
        assert _boundary_angles(img, n, 1, col, "right").max() < limit
    if layout == "vcross":
        # -Z (rotated 180 degrees) below -Y: -Y's bottom row touches -Z's top row
        assert _boundary_angles(img, n, 2, 1, "below").max() < limit


def test_vcross_needs_the_rotation():
    # the same boundary with -Z stored unrotated is far from continuous
    n = 16
    faces = cv.face_directions(n, dtype=np.float64)
    img = pack_layout(faces, "vcross")
    img[3 * n :, n : 2 * n] = faces[5]
    assert _boundary_angles(img, n, 2, 1, "below").max() > 1.0  # radians


def test_non_neighbours_are_far_apart():
    # control for the adjacency test: the direction image is not trivially smooth
    n = 16
    img = _direction_image("hcross", n)
    a = img[n - 1, n : 2 * n]  # +Y bottom row
    b = img[2 * n, n : 2 * n]  # -Y top row
    assert angles(a, b).min() > 1.0


def test_errors():
    faces = np.zeros((6, 4, 4, 3), np.float32)
    with pytest.raises(ParameterError, match="unknown cube layout 'dice'"):
        pack_layout(faces, "dice")
    with pytest.raises(ParameterError):
        unpack_layout(np.zeros((12, 16, 3)), "cross")
    with pytest.raises(InvalidInputError, match=r"\(6, N, N, C\)"):
        pack_layout(np.zeros((5, 4, 4, 3)), "hcross")
    with pytest.raises(InvalidInputError, match=r"\(6, N, N, C\)"):
        pack_layout(np.zeros((6, 4, 5, 3)), "hcross")
    with pytest.raises(InvalidInputError, match="4:3.*got 16x16"):
        unpack_layout(np.zeros((16, 16, 3)), "hcross")
    with pytest.raises(InvalidInputError, match="looks like vcross"):
        unpack_layout(np.zeros((16, 12, 3)), "hcross")
    with pytest.raises(InvalidInputError):
        unpack_layout(np.zeros((0, 0, 3)), "hstrip")


def test_grey_image_gets_a_channel_axis():
    image = RNG.random((12, 16)).astype(np.float32)
    faces = unpack_layout(image, "hcross")
    assert faces.shape == (6, 4, 4, 1)
    np.testing.assert_array_equal(pack_layout(faces, "hcross")[..., 0][4:8], image[4:8])


def test_nan_and_huge_values_pass_through_untouched():
    faces = np.zeros((6, 2, 2, 3), np.float32)
    faces[0, 0, 0, 0] = np.nan
    faces[3, 1, 1, 2] = np.float32(3e38)
    faces[5, 0, 1, 1] = -np.inf
    for layout in LAYOUTS:
        back = unpack_layout(pack_layout(faces, layout), layout)
        np.testing.assert_array_equal(back, faces)  # NaN == NaN in assert_array_equal


try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover - hypothesis is in the test extra
    given = None

if given is not None:

    @settings(max_examples=60, deadline=None)
    @given(
        layout=st.sampled_from(LAYOUTS),
        n=st.integers(1, 9),
        c=st.integers(1, 5),
        seed=st.integers(0, 2**32 - 1),
    )
    def test_property_round_trip_and_detection(layout, n, c, seed):
        faces = np.random.default_rng(seed).standard_normal((6, n, n, c)).astype(np.float32)
        image = pack_layout(faces, layout)
        assert layout_from_shape(*image.shape[:2]) == layout
        np.testing.assert_array_equal(unpack_layout(image, layout), faces)
