"""The face coordinate tables, derived by symmetry, against direct trigonometry."""

import numpy as np
import pytest

from envtool.core import conventions
from envtool.core.cube.latlong_tables import is_signed_permutation, latlong_face_xy

PRESETS = [
    name
    for name in conventions.LATLONG_CONVENTIONS
    if is_signed_permutation(conventions.get_latlong_convention(name).to_canonical)
]


def _direct_xy(n: int, shape: tuple[int, int], conv) -> list[tuple[np.ndarray, np.ndarray]]:
    """(x, y) from each texel centre's direction, in float64."""
    height, width = shape
    dirs = conventions.face_directions(n, dtype=np.float64)
    out = []
    for f in range(6):
        u, v = conventions.directions_to_latlong(dirs[f], conv)
        if conv.edge_inclusive:
            out.append((np.mod(u, 1.0) * (width - 1), v * (height - 1)))
        else:
            out.append((u * width - 0.5, v * height - 0.5))
    return out


@pytest.mark.parametrize("name", PRESETS)
def test_block_rows_match_direct_trigonometry(name):
    n, shape = 48, (96, 192)
    conv = conventions.get_latlong_convention(name)
    tables = latlong_face_xy(n, shape, conv)
    for f, (x_ref, y_ref) in enumerate(_direct_xy(n, shape, conv)):
        # rows in uneven blocks, as the resampler asks for them
        parts = [tables[f].rows(slice(r0, r0 + 7)) for r0 in range(0, n, 7)]
        x = np.concatenate([np.broadcast_to(px, py.shape) for px, py in parts])
        y = np.concatenate([py for _, py in parts])
        assert x.dtype == y.dtype == np.float32 and x.shape == y.shape == (n, n)
        # the seam: u = 0 and u = 1 are the same column of the map
        dx = np.abs(x - x_ref)
        dx = np.minimum(dx, np.abs(dx - (shape[1] - conv.edge_inclusive)))
        assert dx.max() < 1e-3, (name, f)
        assert np.abs(y - y_ref).max() < 1e-3, (name, f)
        assert np.array_equal(tables[f].y(slice(0, n)), y)


def test_a_side_face_gives_one_row_of_columns_broadcast():
    conv = conventions.get_latlong_convention(conventions.DEFAULT_LATLONG_CONVENTION)
    tables = latlong_face_xy(32, (64, 128), conv)
    broadcast = [f for f in range(6) if tables[f].rows(slice(3, 9))[0].strides[0] == 0]
    assert len(broadcast) == 4  # the four side faces: the sampler's column path
