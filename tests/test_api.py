"""The public API exports what the CLI can do, under the names the README gives."""

import envtool


def test_porter_duff_over_is_exported():
    import numpy as np

    top = np.array([0.5, 0.0, 0.0, 0.5])  # premultiplied red at half coverage
    out = envtool.over_premultiplied(top, np.array([0.0, 0.0, 1.0, 1.0]))
    assert np.allclose(out, [0.5, 0.0, 0.5, 1.0])
