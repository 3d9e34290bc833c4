"""Samplers: pixel lookups, lat-long boundaries, seamless cube lookups."""

import warnings

import numpy as np
import pytest

from envtool.core import conventions as C
from envtool.core.cube import sampling as S
from envtool.core.cube.topology import cube_edges, edge_texels

RNG = np.random.default_rng(11)


def test_bilinear_is_exact_on_a_linear_ramp_and_at_pixel_centres():
    y, x = np.mgrid[0:6, 0:9].astype(np.float32)
    image = np.stack([x, y, 2 * x - y], -1)
    px, py = np.float32([0.0, 3.25, 7.5, 8.0]), np.float32([0.0, 2.5, 4.75, 5.0])
    out = S.sample_pixels(image, px, py, filter="bilinear")
    np.testing.assert_allclose(out, np.stack([px, py, 2 * px - py], -1), atol=1e-6)
    for f in S.FILTERS:  # every filter returns the pixel itself at its centre
        np.testing.assert_allclose(
            S.sample_pixels(image, [4.0], [3.0], filter=f)[0], image[3, 4], atol=1e-6
        )


def test_latlong_boundary_wraps_the_seam_and_crosses_the_pole():
    image = RNG.random((4, 8, 1)).astype(np.float32)
    # half way between the last and the first column
    out = S.sample_pixels(image, [7.5], [1.0], filter="bilinear", boundary="latlong")
    assert out[0, 0] == pytest.approx((image[1, 7, 0] + image[1, 0, 0]) / 2)
    # half a pixel above row 0 is half way to row 0 turned half a revolution
    out = S.sample_pixels(image, [2.0], [-0.5], filter="bilinear", boundary="latlong")
    assert out[0, 0] == pytest.approx((image[0, 2, 0] + image[0, 6, 0]) / 2)
    # clamp repeats the edge instead
    out = S.sample_pixels(image, [2.0], [-0.5], filter="bilinear", boundary="clamp")
    assert out[0, 0] == pytest.approx(image[0, 2, 0])


@pytest.mark.parametrize("boundary", ["latlong", "clamp"])
@pytest.mark.parametrize("rows", ["inside", "past a pole"])
def test_rows_at_the_same_columns_give_the_general_lookups_to_the_bit(boundary, rows):
    # x broadcast along the rows (a side face in a lat-long map) takes the
    # column path; the same x written out row by row takes the general one
    height, width = 16, 20
    image = RNG.standard_normal((height, width, 3)).astype(np.float32)
    x = np.float32([-3.2, -0.5, -0.01, 0.0, 0.3, 9.5, 18.7, 18.999, 19.0, 19.5, 21.25, 40.1])
    y = RNG.uniform(0.0, height - 1.001, (5, x.size)).astype(np.float32)
    if rows == "past a pole":
        y[2, 3] = -0.7  # latlong: the general path turns this tap by half a revolution
        y[4, 0] = height - 0.6
    columns = np.broadcast_to(x, y.shape)
    assert columns.strides[0] == 0
    written_out = np.ascontiguousarray(columns)
    fast = S.sample_pixels(image, columns, y, filter="bilinear", boundary=boundary)
    general = S.sample_pixels(image, written_out, y, filter="bilinear", boundary=boundary)
    np.testing.assert_array_equal(fast.view(np.uint32), general.view(np.uint32))
    # and both are the lerps of the four taps, the seam wrapped (latlong) or clamped
    i, j = 1, 7  # x = 18.7: columns 18 and 19
    x0, y0 = int(np.floor(x[j])), int(np.floor(y[i, j]))
    fx, fy = x[j] - x0, y[i, j] - y0
    taps = image[y0 : y0 + 2, x0 : x0 + 2]
    top = taps[0, 0] + (taps[0, 1] - taps[0, 0]) * fx
    bottom = taps[1, 0] + (taps[1, 1] - taps[1, 0]) * fx
    np.testing.assert_allclose(fast[i, j], top + (bottom - top) * fy, rtol=1e-6)


@pytest.mark.parametrize("columns", [False, True])
def test_one_thread_chunks_give_the_same_bits(monkeypatch, columns):
    # one thread works in shorter chunks than several (CHUNK_ONE_THREAD): the
    # lookups are per point, so the chunking must not show in the values
    image = RNG.standard_normal((64, 128, 3)).astype(np.float32)
    # (rows past a pole send the column path back to the general one)
    y = RNG.uniform(0.0, 62.9, (120, 900)) if columns else RNG.uniform(-2.0, 66.0, (120, 900))
    y = y.astype(np.float32)
    x = RNG.uniform(-5.0, 140.0, 900 if columns else (120, 900)).astype(np.float32)
    assert y.size > S.CHUNK > S.CHUNK_ONE_THREAD
    results = []
    for threads in ("1", "2"):
        monkeypatch.setenv("ENVTOOL_THREADS", threads)
        monkeypatch.setattr("os.sched_getaffinity", lambda pid: {0, 1}, raising=False)
        results.append(S.sample_pixels(image, x, y, filter="bilinear", boundary="latlong"))
    np.testing.assert_array_equal(results[0].view(np.uint32), results[1].view(np.uint32))


@pytest.mark.parametrize("columns", [False, True])
def test_blends_of_texels_near_the_float32_range_stay_finite(columns):
    # 3e38 beside -3e38: b - a overflows float32; those chunks are blended
    # again in float64, silently, and come out as the exact lerp
    big = np.float32(3e38)
    image = np.ones((6, 8, 1), np.float32)
    image[2:4, 3] = big
    image[2:4, 4] = -big
    y = np.full((3, 5), 2.5, np.float32)
    x = np.float32([3.0, 3.25, 3.5, 3.9, 6.0])
    xs = x if columns else np.ascontiguousarray(np.broadcast_to(x, y.shape))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "overflow encountered" on stderr
        out = S.sample_pixels(image, xs, y, filter="bilinear", boundary="latlong")[..., 0]
    expected = 3e38 + (-6e38) * (x.astype(np.float64) - 3.0)
    expected[-1] = 1.0
    np.testing.assert_allclose(out, np.broadcast_to(expected, y.shape), rtol=1e-6)


def test_a_bicubic_overshoot_beyond_float32_saturates_and_non_finite_texels_stay():
    big = np.float32(3.3e38)
    image = np.zeros((8, 8, 1), np.float32)
    image[:, 4:] = big  # Catmull-Rom rings above the step: beyond float32
    image[0, 0] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = S.sample_pixels(image, [4.25, 0.0], [4.0, 0.0], filter="bicubic")[:, 0]
    assert out[0] == np.finfo(np.float32).max  # 1.07 x 3.3e38 in float64, saturated
    assert np.isnan(out[1])  # a NaN texel is still NaN


def test_gpu_padding_reads_adjacent_edge_texels_and_averages_corners():
    n = 5
    faces = RNG.random((6, n, n, 2)).astype(np.float32)
    padded = S.pad_cube(faces, 1, mode="gpu")
    for e in cube_edges():
        ra, ca = edge_texels(n, e.face_a, e.side_a)
        rb, cb = edge_texels(n, e.face_b, e.side_b)
        if e.reversed:
            rb, cb = rb[::-1], cb[::-1]
        # the border beyond side_a of face_a holds face_b's edge texels, in order
        step = {"top": (-1, 0), "bottom": (1, 0), "left": (0, -1), "right": (0, 1)}[e.side_a]
        border = padded[e.face_a, ra + 1 + step[0], ca + 1 + step[1]]
        np.testing.assert_array_equal(border, faces[e.face_b, rb, cb])
    # a corner of the border is the mean of the three texels at that cube corner
    corner = padded[4, 0, 0]
    d = C.face_directions(n, dtype=np.float64)
    three = [faces[4, 0, 0]]
    corner_dir = d[4, 0, 0] / np.linalg.norm(d[4, 0, 0])
    for f in (1, 2):  # -X and +Y meet +Z's top-left texel
        k = np.argmax(d[f].reshape(-1, 3) @ corner_dir)
        three.append(faces[f].reshape(-1, 2)[k])
    np.testing.assert_allclose(corner, np.mean(three, axis=0), rtol=1e-6)


def _edge_pairs(eps=1e-7):
    """Directions just inside and just outside every cube edge, along the edge."""
    t = np.linspace(-0.9, 0.9, 7)
    for e in cube_edges():
        major, s_axis, t_axis = C.FACE_AXES[e.face_a]
        side = {"top": (0, -1), "bottom": (0, 1), "left": (-1, 0), "right": (1, 0)}[e.side_a]
        normal = side[0] * s_axis + side[1] * t_axis
        base = [
            major + (side[0] if side[0] else tt) * s_axis + (tt if side[0] else side[1]) * t_axis
            for tt in t
        ]
        yield e, np.array(base) - eps * normal, np.array(base) + eps * normal


def test_gpu_lookups_are_continuous_across_every_edge():
    # adjacent texels on both sides of an edge, whatever the content
    faces = RNG.random((6, 8, 8, 3)).astype(np.float32)
    padded = S.pad_cube(faces, 2, mode="gpu")
    for e, inside, outside in _edge_pairs():
        a = S.sample_cube(faces, inside, padded=padded)
        b = S.sample_cube(faces, outside, padded=padded)
        np.testing.assert_allclose(a, b, atol=1e-5, err_msg=str(e))


def test_geometric_lookups_are_continuous_on_smooth_content_and_closer_to_it():
    # the geometric border samples the neighbour where the extended face plane
    # really points: on smooth content both sides agree to second order, and the
    # lookup is closer to the true field than the GPU rule near edges
    n = 16
    d = C.face_directions(n, dtype=np.float64)

    def field(v):
        v = v / np.linalg.norm(v, axis=-1, keepdims=True)
        return np.stack(
            [np.sin(2 * v[..., 0]) + v[..., 1], np.cos(3 * v[..., 2]), v[..., 0] * v[..., 1]], -1
        )

    faces = field(d).astype(np.float32)
    geometric = S.pad_cube(faces, 2)
    gpu = S.pad_cube(faces, 2, mode="gpu")
    err_geo, err_gpu = [], []
    for e, inside, outside in _edge_pairs():
        a = S.sample_cube(faces, inside, padded=geometric)
        b = S.sample_cube(faces, outside, padded=geometric)
        np.testing.assert_allclose(a, b, atol=2e-3, err_msg=str(e))
        truth = field(inside)
        err_geo.append(np.abs(a - truth).max())
        err_gpu.append(np.abs(S.sample_cube(faces, inside, padded=gpu) - truth).max())
    assert max(err_geo) < max(err_gpu)
