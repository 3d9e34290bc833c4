"""The seam check: geometry of edges and corners, correct cubes pass, broken ones fail."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _make import broken_variants
from _paths import ASSETS as _ASSETS_ROOT

from envtool.core import conventions as cv
from envtool.core.cube.seams import DEFAULT_SEAM_THRESHOLD, check_cube_seams, perceptual
from envtool.core.cube.topology import SIDES, cube_corners, cube_edges, edge_texels
from envtool.errors import InvalidInputError

ASSETS = _ASSETS_ROOT
RNG = np.random.default_rng(7)


def need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"test asset {path} is missing (see ../shared/assets/MANIFEST.md)")
    return path


# ------------------------------------------------------------------ cube builders


def analytic(dirs: np.ndarray) -> np.ndarray:
    """A smooth, asymmetric, positive HDR environment of direction, ``(..., 3)``."""
    x, y, z = dirs[..., 0], dirs[..., 1], dirs[..., 2]
    chans = [
        np.exp(0.9 * np.sin(2.1 * x + 0.7 * y + 0.3) + 0.5 * np.cos(1.3 * y - 1.9 * z)),
        np.exp(0.8 * np.cos(1.7 * z - 0.9 * x) + 0.4 * x * y + 0.6 * y),
        0.2 + np.exp(1.5 * (x * 0.3 + y * 0.8 + z * 0.52) - 1.0) * 4.0,
    ]
    return np.stack(chans, axis=-1).astype(np.float32)


def analytic_cube(n: int) -> np.ndarray:
    return analytic(cv.face_directions(n, dtype=np.float64))


def read_float(path: Path) -> np.ndarray:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(path))
    return buf.get_pixels(oiio.FLOAT)[..., :3]


def latlong_lookup(image: np.ndarray, n: int, mode: str) -> np.ndarray:
    """Sample a lat-long at the texel centres of a cube: nearest or bilinear, u wraps."""
    h, w = image.shape[:2]
    u, v = cv.directions_to_latlong(cv.face_directions(n, dtype=np.float64))
    x, y = u * w - 0.5, v * h - 0.5
    if mode == "nearest":
        j = np.floor(x + 0.5).astype(int) % w
        i = np.clip(np.floor(y + 0.5).astype(int), 0, h - 1)
        return image[i, j]
    j0, i0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - j0)[..., None], (y - i0)[..., None]
    j1, j0 = (j0 + 1) % w, j0 % w
    i1, i0 = np.clip(i0 + 1, 0, h - 1), np.clip(i0, 0, h - 1)
    top = image[i0, j0] * (1 - fx) + image[i0, j1] * fx
    bottom = image[i1, j0] * (1 - fx) + image[i1, j1] * fx
    return (top * (1 - fy) + bottom * fy).astype(np.float32)


def assert_all_broken_fail(cube: np.ndarray, *, threshold=DEFAULT_SEAM_THRESHOLD):
    passed = [
        f"{name} ({r.worst_edge.score:.2f})"
        for name, b in broken_variants(cube)
        if (r := check_cube_seams(b, threshold=threshold, min_size=1)).passed
    ]
    assert not passed, f"broken cubes that passed: {passed}"


# ------------------------------------------------------------------ geometry


def test_twelve_edges_cover_every_side_once():
    edges = cube_edges()
    assert len(edges) == 12
    sides = [(e.face_a, e.side_a) for e in edges] + [(e.face_b, e.side_b) for e in edges]
    assert sorted(sides) == sorted((f, s) for f in range(6) for s in SIDES)
    # opposite faces never share an edge
    assert all(e.face_a // 2 != e.face_b // 2 for e in edges)


@pytest.mark.parametrize("n", [1, 2, 5, 16])
def test_edge_neighbour_is_the_nearest_texel_on_the_other_face(n):
    dirs = cv.face_directions(n, dtype=np.float64)
    for e in cube_edges():
        ra, ca = edge_texels(n, e.face_a, e.side_a)
        rb, cb = edge_texels(n, e.face_b, e.side_b)
        if e.reversed:
            rb, cb = rb[::-1], cb[::-1]
        for k in range(n):
            d = dirs[e.face_a, ra[k], ca[k]]
            other = dirs[e.face_b].reshape(-1, 3) @ d
            nearest = np.unravel_index(np.argmax(other), (n, n))
            assert nearest == (rb[k], cb[k]), (e, k)
            # and symmetric: from b back to a
            d = dirs[e.face_b, rb[k], cb[k]]
            back = np.unravel_index(np.argmax(dirs[e.face_a].reshape(-1, 3) @ d), (n, n))
            assert back == (ra[k], ca[k]), (e, k)


def test_edge_texels_lie_on_the_shared_cube_edge():
    # beyond side_a of face_a, a direction selects face_b (directions_to_cube)
    n = 8
    dirs = cv.face_directions(n, dtype=np.float64)
    for e in cube_edges():
        rows, cols = edge_texels(n, e.face_a, e.side_a)
        inner_rows, inner_cols = edge_texels(n, e.face_a, e.side_a, depth=1)
        step = dirs[e.face_a, rows, cols] - dirs[e.face_a, inner_rows, inner_cols]
        beyond = dirs[e.face_a, rows, cols] + 1.5 * step
        face, _, _ = cv.directions_to_cube(beyond)
        assert np.all(face == e.face_b), e


def test_eight_corners():
    corners = cube_corners()
    assert len(corners) == 8
    n = 6
    dirs = cv.face_directions(n, dtype=np.float64)
    for c in corners:
        faces = [f for f, _, _ in c.texels]
        assert sorted(f // 2 for f in faces) == [0, 1, 2]  # one face per axis
        corner_dir = np.array(c.position, float) / np.sqrt(3)
        for f, row_end, col_end in c.texels:
            r, col = (n - 1) * row_end, (n - 1) * col_end
            # the corner texel is the texel of that face nearest the corner
            best = np.unravel_index(np.argmax(dirs[f].reshape(-1, 3) @ corner_dir), (n, n))
            assert best == (r, col), c


# ------------------------------------------------------------------ correct cubes pass


@pytest.mark.parametrize("n", [2, 3, 8, 32, 128])
def test_analytic_cube_passes(n):
    r = check_cube_seams(analytic_cube(n))
    assert r.passed, [e.as_dict() for e in r.edges if not e.passed]
    if n >= 8:
        assert r.worst_edge.score < 1.5


def test_analytic_cube_broken_variants_fail():
    assert_all_broken_fail(analytic_cube(32))


def test_constant_and_black_cubes_pass_without_dividing_by_zero():
    for value in (0.0, 1.0, 1e6, 3e38):
        r = check_cube_seams(np.full((6, 8, 8, 3), value, np.float32))
        assert r.passed
        assert all(e.score == 0.0 and np.isfinite(e.score) for e in r.edges)


def test_huge_and_tiny_values_stay_finite():
    cube = analytic_cube(16)
    for scale in (1e-30, 1e30):
        r = check_cube_seams((cube * scale).astype(np.float32), min_size=1)
        assert r.passed and all(np.isfinite(e.score) for e in r.edges + r.corners)
    b = cube.copy()
    b[2] = np.rot90(cube[2])
    assert not check_cube_seams((b * np.float32(1e30)).astype(np.float32), min_size=1).passed


def test_one_texel_faces_pass_with_score_zero():
    r = check_cube_seams(RNG.random((6, 1, 1, 3)).astype(np.float32))
    assert r.passed and r.size == 1
    assert all(e.score == 0.0 for e in r.edges + r.corners)


def test_exposure_invariant_and_sun_does_not_dominate():
    cube = analytic_cube(32)
    a = check_cube_seams(cube)
    b = check_cube_seams(cube * 1000.0)
    np.testing.assert_allclose([e.score for e in a.edges], [e.score for e in b.edges], rtol=1e-5)
    # a sun of 50,000 straddling the +X/+Z edge does not change the verdict
    sun = cube.copy()
    d = cv.face_directions(32, dtype=np.float64)
    centre = np.array([1.0, 0.1, 1.0]) / np.linalg.norm([1.0, 0.1, 1.0])
    sun[(d @ centre) > np.cos(0.06)] = 5e4
    assert check_cube_seams(sun).passed
    # perceptual domain is bounded
    p = perceptual(sun)
    assert p.min() >= 0 and p.max() < 1


def test_negative_values_are_clamped_and_alpha_is_ignored():
    cube = analytic_cube(16)
    neg = cube.copy()
    neg[..., 0] -= 0.5  # DWAB-like small negatives
    assert check_cube_seams(neg).passed
    rgba = np.concatenate([cube, RNG.random((6, 16, 16, 1)).astype(np.float32)], axis=-1)
    r = check_cube_seams(rgba, alpha_channel=3)
    ref = check_cube_seams(cube)
    assert [e.score for e in r.edges] == pytest.approx([e.score for e in ref.edges])


@pytest.mark.shared_assets
@pytest.mark.parametrize("name", ["citrus_orchard_puresky_512", "eso_milkyway_1024"])
def test_real_edge_inclusive_cubes_pass(name):
    from envtool.io.cubes import read_cube

    cube = read_cube(need(ASSETS / "cubemaps" / name)).faces
    r = check_cube_seams(cube)
    assert r.passed
    # edge-inclusive sampling: both faces store the edge, the jump across it is ~0
    assert r.worst_edge.score < 0.2


@pytest.mark.shared_assets
def test_real_cube_broken_variants_fail():
    from envtool.io.cubes import read_cube

    cube = read_cube(need(ASSETS / "cubemaps" / "citrus_orchard_puresky_512")).faces
    assert_all_broken_fail(cube[:, ::2, ::2])  # 256 faces, to keep the test fast


@pytest.mark.shared_assets
def test_star_field_broken_variants_fail():
    # star fields are noise-like at the texel scale: the coarse band has to see it
    from envtool.io.cubes import read_cube

    cube = read_cube(need(ASSETS / "cubemaps" / "eso_milkyway_1024")).faces
    wanted = {
        "ny rotated 90",
        "py mirrored up-down",
        "py mirrored left-right",
        "ny rotated 180",
        "ny swapped with nz",
        "py swapped with pz",
        "px rotated 270",
    }
    seen = 0
    for name, broken in broken_variants(cube):
        if name in wanted:
            seen += 1
            r = check_cube_seams(broken)
            assert not r.passed, (name, r.worst_edge.as_dict())
    assert seen == len(wanted)


@pytest.fixture(scope="module")
def venice():
    return read_float(need(ASSETS / "equirect_hdr" / "venice_sunset_1k.hdr"))


@pytest.mark.shared_assets
@pytest.mark.parametrize("mode, n", [("bilinear", 256), ("nearest", 256), ("nearest", 384)])
def test_hdri_sampled_at_texel_centres_passes(venice, mode, n):
    r = check_cube_seams(latlong_lookup(venice, n, mode))
    assert r.passed, [e.as_dict() for e in r.edges if not e.passed]


@pytest.mark.shared_assets
def test_blocky_nearest_lookup_near_a_content_edge_passes():
    # nearest lookups repeat source pixels near cube edges (texels are smallest there);
    # a wall edge runs beside -X|+Z here: only the 2-texel scale sees the cube as continuous
    img = read_float(need(ASSETS / "equirect_hdr" / "blender_studiolight_interior.exr"))
    r = check_cube_seams(latlong_lookup(img, 256, "nearest"))
    assert r.passed, r.worst_edge.as_dict()


@pytest.mark.shared_assets
def test_hdri_broken_variants_fail(venice):
    assert_all_broken_fail(latlong_lookup(venice, 128, "bilinear"))


@pytest.mark.shared_assets
@pytest.mark.parametrize("asset", ["royal_esplanade_1k.hdr", "blender_studiolight_forest.exr"])
def test_envtool_converted_hdri_passes_and_broken_fails(asset):
    from envtool.core.cube.projections import latlong_to_cube

    cube = latlong_to_cube(read_float(need(ASSETS / "equirect_hdr" / asset)), 128)
    assert check_cube_seams(cube).passed
    assert_all_broken_fail(cube)


# ------------------------------------------------------------------ report and errors


def test_report_is_json_ready_and_names_faces():
    cube = analytic_cube(16)
    cube[4] = np.rot90(cube[4])
    r = check_cube_seams(cube, min_size=1)
    assert not r.passed
    assert "+Z" in r.failed_faces
    d = json.loads(json.dumps(r.as_dict()))
    assert d["passed"] is False and len(d["edges"]) == 12 and len(d["corners"]) == 8
    failing = [e for e in d["edges"] if not e["passed"]]
    assert failing and all("+Z" in e["faces"] for e in failing)
    assert d["threshold"] == DEFAULT_SEAM_THRESHOLD


def test_suspect_faces_name_the_broken_face():
    cube = analytic_cube(32)
    for f in range(6):
        for k in (1, 2, 3):
            b = cube.copy()
            b[f] = np.rot90(cube[f], k)
            assert check_cube_seams(b, min_size=1).suspect_faces == (cv.FACE_NAMES[f],)
    b = cube.copy()
    b[0], b[1] = cube[1], cube[0]  # opposite faces swapped: both fail on all four edges
    assert check_cube_seams(b, min_size=1).suspect_faces == ("+X", "-X")
    assert check_cube_seams(cube).suspect_faces == ()


def test_threshold_changes_the_verdict():
    cube = analytic_cube(16)
    worst = check_cube_seams(cube).worst_edge.score
    assert not check_cube_seams(cube, threshold=worst * 0.5, min_size=1).passed
    assert check_cube_seams(cube, threshold=worst * 1.01, min_size=1).passed


def test_errors():
    with pytest.raises(InvalidInputError, match=r"\(6, N, N, C\)"):
        check_cube_seams(np.zeros((6, 4, 5, 3)))
    with pytest.raises(InvalidInputError, match=r"\(6, N, N, C\)"):
        check_cube_seams(np.zeros((4, 4, 3)))
    cube = analytic_cube(8)
    cube[0, 0, 0, 0] = np.nan
    cube[1, 2, 2, :] = np.inf
    with pytest.raises(InvalidInputError, match="4 NaN or infinite"):
        check_cube_seams(cube)
    for bad in (0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InvalidInputError, match="threshold"):
            check_cube_seams(analytic_cube(4), threshold=bad)


def test_core_imports_no_click_or_openimageio():
    code = (
        "import sys, envtool.core.cube.seams, envtool.core.cube.layouts; "
        "print('click' in sys.modules, 'OpenImageIO' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


@pytest.mark.shared_assets
def test_small_cubes_are_measured_but_not_failed():
    # studio_small_03's floor meets its backdrop along the -Y|+Z cube edge: at 16
    # texels a face, that content edge spans whole texels on both sides and the
    # correct cube scores like a broken one; from 64 texels up it passes
    from envtool.core.cube.projections import latlong_to_cube

    image = read_float(need(ASSETS / "equirect_hdr" / "studio_small_03_1k.hdr"))
    small = latlong_to_cube(image, 16)
    judged = check_cube_seams(small, min_size=1)
    assert not judged.passed and judged.worst_edge.edge.name == "-Y.top|+Z.bottom"
    default = check_cube_seams(small)
    assert default.passed and not default.conclusive
    assert default.worst_edge.score == judged.worst_edge.score  # still measured
    assert default.as_dict()["conclusive"] is False
    large = check_cube_seams(latlong_to_cube(image, 64))
    assert large.passed and large.conclusive
