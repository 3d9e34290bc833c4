"""Tests of envtool.core.render.blend: worked "over" examples, Porter-Duff, ordering."""

import numpy as np
import pytest

from envtool.core.colour import premultiply
from envtool.core.render.blend import (
    back_to_front_order,
    composite_fragments,
    composite_layers,
    over,
    over_premultiplied,
)

RED = (1.0, 0.0, 0.0, 0.75)
GREEN = (0.0, 1.0, 0.0, 0.75)
WHITE = (1.0, 1.0, 1.0, 1.0)


def test_over_red_over_white():
    assert over(RED, WHITE).tolist() == [1.0, 0.25, 0.25, 1.0]


def test_over_green_over_red_over_white():
    assert over(GREEN, over(RED, WHITE)).tolist() == [0.25, 0.8125, 0.0625, 1.0]


def test_over_reverse_order():
    assert over(RED, over(GREEN, WHITE)).tolist() == [0.8125, 0.25, 0.0625, 1.0]


def test_over_alpha_rule_keeps_destination_alpha():
    # a' = a_s a_d + (1 - a_s) a_d = a_d, OpenGL's straight-alpha rule
    out = over((0.2, 0.4, 0.6, 0.3), (0.5, 0.5, 0.5, 0.4))
    assert out[3] == pytest.approx(0.4)
    assert out[:3] == pytest.approx([0.3 * 0.2 + 0.7 * 0.5, 0.3 * 0.4 + 0.35, 0.3 * 0.6 + 0.35])


def test_straight_and_premultiplied_agree_over_opaque_destination():
    rng = np.random.default_rng(1)
    top = rng.random((50, 4)).astype(np.float32)
    bottom = rng.random((50, 4)).astype(np.float32)
    bottom[:, 3] = 1
    np.testing.assert_allclose(
        over(top, bottom), over_premultiplied(premultiply(top, 3), bottom), atol=1e-6
    )


def test_straight_and_premultiplied_differ_over_translucent_destination():
    # Porter-Duff alpha: 0.75 + 0.25 * 0.5 = 0.875; the straight-alpha rule keeps 0.5
    assert over_premultiplied(premultiply(RED, 3), (0, 0, 0.5, 0.5))[3] == pytest.approx(0.875)
    assert over(RED, (0, 0, 1, 0.5))[3] == pytest.approx(0.5)


def test_premultiplied_over_is_associative():
    rng = np.random.default_rng(2)
    a, b, c = (premultiply(rng.random((20, 4)), 3) for _ in range(3))
    np.testing.assert_allclose(
        over_premultiplied(a, over_premultiplied(b, c)),
        over_premultiplied(over_premultiplied(a, b), c),
        atol=1e-6,
    )


def test_over_extremes_broadcast_and_nan():
    assert over((0.3, 0.3, 0.3, 0.0), WHITE).tolist() == [1, 1, 1, 1]  # invisible top
    assert over((0.3, 0.3, 0.3, 1.0), WHITE).tolist() == pytest.approx([0.3, 0.3, 0.3, 1])
    image = np.ones((2, 3, 4), np.float32)
    assert over(RED, image).shape == (2, 3, 4)
    assert np.isnan(over((np.nan, 0, 0, 0.5), WHITE)[0])  # NaN is not hidden
    assert over((1e30, 0, 0, 0.5), WHITE)[0] == pytest.approx(5e29, rel=1e-6)
    with pytest.raises(ValueError, match="4 channels"):
        over((1, 0, 0), WHITE)


def test_back_to_front_order_is_farthest_first_and_stable():
    assert back_to_front_order([1.0, 5.0, 3.0, 5.0, np.nan]).tolist() == [4, 1, 3, 2, 0]
    assert back_to_front_order([]).tolist() == []


def test_composite_layers_sorts_before_blending():
    layers = np.zeros((2, 1, 1, 4), np.float32)
    layers[0, 0, 0] = RED  # nearer
    layers[1, 0, 0] = GREEN  # farther: drawn first
    out = composite_layers(layers, [1.0, 2.0], np.array(WHITE))
    assert out[0, 0].tolist() == [0.8125, 0.25, 0.0625, 1.0]
    out = composite_layers(layers, [2.0, 1.0], np.array(WHITE))
    assert out[0, 0].tolist() == [0.25, 0.8125, 0.0625, 1.0]


def test_composite_fragments_equals_sequential_loop():
    rng = np.random.default_rng(3)
    image = np.ones((4, 5, 4), np.float32)
    image[..., :3] = rng.random((4, 5, 3))
    n = 60
    rows = rng.integers(-1, 5, n)  # some outside the image
    cols = rng.integers(0, 6, n)
    colours = rng.random((n, 4)).astype(np.float32)
    depths = rng.integers(0, 4, n).astype(float)  # many ties
    got = composite_fragments(image, rows, cols, colours, depths)
    expected = image.copy()
    for i in back_to_front_order(depths):
        if 0 <= rows[i] < 4 and 0 <= cols[i] < 5:
            expected[rows[i], cols[i]] = over(colours[i], expected[rows[i], cols[i]])
    np.testing.assert_array_equal(got, expected)
    assert composite_fragments(image, [], [], np.zeros((0, 4)), []).tolist() == image.tolist()


def test_the_public_api_exposes_over():
    import envtool

    assert envtool.over is over
    assert envtool.over(GREEN, envtool.over(RED, WHITE)).tolist() == [0.25, 0.8125, 0.0625, 1.0]
