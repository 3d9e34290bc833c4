"""The seam check on generated environments: the sample sky and a star field.

Each test here checks on data envtool generates a behaviour that the tests marked
``shared_assets`` in test_seams.py check on third-party files.
"""

import numpy as np
import pytest
from _make import broken_variants
from _paths import ROOT

from envtool.core import conventions as cv
from envtool.core import samples as S
from envtool.core.cube.projections import latlong_to_cube
from envtool.core.cube.seams import DEFAULT_SEAM_THRESHOLD, check_cube_seams


def failing_variants(cube):
    return {
        name
        for name, b in broken_variants(cube)
        if not check_cube_seams(b, threshold=DEFAULT_SEAM_THRESHOLD, min_size=1).passed
    }


ALL_VARIANTS = 6 * 5 + 8


@pytest.fixture(scope="module")
def sky():
    from envtool.io.images import read_image

    return read_image(ROOT / "samples" / "sky.hdr").pixels


def nearest_latlong(image, n):
    """The lat-long's nearest pixel at every texel centre (blocky near the cube edges)."""
    h, w = image.shape[:2]
    u, v = cv.directions_to_latlong(cv.face_directions(n, dtype=np.float64))
    j = np.floor(u * w).astype(int) % w
    i = np.clip(np.floor(v * h).astype(int), 0, h - 1)
    return image[i, j]


def edge_inclusive_directions(n):
    """Texel directions with the first and last row and column on the cube edges."""
    g = np.linspace(-1.0, 1.0, n)
    sc, tc = np.meshgrid(g, g)
    axes = cv.FACE_AXES
    d = axes[:, None, None, 0] + sc[None, ..., None] * axes[:, None, None, 1]
    d = d + tc[None, ..., None] * axes[:, None, None, 2]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@pytest.mark.parametrize("n", [64, 128])
def test_exact_sky_cube_passes_and_every_broken_variant_fails(n):
    cube = S.sky_radiance(cv.face_directions(n, dtype=np.float64)).astype(np.float32)
    r = check_cube_seams(cube)
    assert r.passed and r.conclusive, r.worst_edge.as_dict()
    assert failing_variants(cube) == {name for name, _ in broken_variants(cube)}


def test_edge_inclusive_sky_cube_passes_with_no_jump():
    cube = S.sky_radiance(edge_inclusive_directions(128)).astype(np.float32)
    r = check_cube_seams(cube)
    assert r.passed
    assert r.worst_edge.score < 0.2  # both faces store the edge: the jump across it is ~0


def test_envtool_converted_sample_passes_and_broken_fails(sky):
    cube = latlong_to_cube(sky, 128)
    assert check_cube_seams(cube).passed
    assert len(failing_variants(cube)) == ALL_VARIANTS


@pytest.mark.parametrize("n", [256, 384])
def test_blocky_nearest_lookup_of_the_sample_passes(sky, n):
    r = check_cube_seams(nearest_latlong(sky, n))
    assert r.passed, r.worst_edge.as_dict()


def test_star_field_broken_variants_fail():
    # stars are noise-like at the texel scale: the coarse band has to see the breaks
    n = 128
    d = cv.face_directions(n, dtype=np.float64)
    rng = np.random.default_rng(3)
    stars = rng.standard_normal((4000, 3))
    stars /= np.linalg.norm(stars, axis=1, keepdims=True)
    brightness = rng.pareto(1.5, 4000) + 0.2
    field = np.full(d.shape[:-1], 0.01)
    face, sc, tc = cv.directions_to_cube(stars)  # each star lights the texel it falls in
    rows, cols = np.minimum((tc * n).astype(int), n - 1), np.minimum((sc * n).astype(int), n - 1)
    np.add.at(field, (face.astype(int), rows, cols), brightness)
    waves = rng.standard_normal((24, 3)) * np.linspace(2, 12, 24)[:, None]  # nebulae
    phases = rng.uniform(0, 2 * np.pi, 24)
    sky = field + 0.5 * np.exp(0.35 * np.sin(d @ waves.T + phases).sum(-1))
    cube = np.stack([sky, 0.8 * sky, 0.6 * sky], -1)
    cube = cube.astype(np.float32)
    assert check_cube_seams(cube).passed
    wanted = {
        "ny rotated 90",
        "py mirrored up-down",
        "py mirrored left-right",
        "ny rotated 180",
        "ny swapped with nz",
        "py swapped with pz",
        "px rotated 270",
    }
    assert wanted <= failing_variants(cube)  # measured: all 38 variants fail


def test_small_cubes_are_measured_but_not_failed(sky):
    # at 16 texels a face the ground's checker and the -Y ring span whole texels on both
    # sides of the cube edges: the correct cube scores like a broken one; at 64 it passes
    small = latlong_to_cube(sky, 16)
    judged = check_cube_seams(small, min_size=1)
    assert not judged.passed  # measured 2.04 on -Y.bottom|-Z.bottom (threshold 1.9)
    default = check_cube_seams(small)
    assert default.passed and not default.conclusive
    assert default.worst_edge.score == judged.worst_edge.score  # still measured
    assert default.as_dict()["conclusive"] is False
    large = check_cube_seams(latlong_to_cube(sky, 64))
    assert large.passed and large.conclusive
