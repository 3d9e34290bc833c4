"""Rules of ``envtool check``: analytic cases, extremes, and the real assets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _make import grid, per_vertex_tangents, smooth_cube, smooth_latlong
from _paths import ASSETS as _ASSETS_ROOT

from envtool.core.check import cube, latlong, meshes, normals, registry
from envtool.core.colour import srgb_to_linear
from envtool.core.normals.height import encode_normals, gaussian_prefilter, height_to_normals

ASSETS = _ASSETS_ROOT
PAIRS = ASSETS / "height_normal"


def need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"test asset missing: {path}")
    return path


def bumpy_height(n=64, seed=0, sigma=2.0):
    rng = np.random.default_rng(seed)
    return gaussian_prefilter(rng.standard_normal((n, n)), sigma)


def encoded(height, convention, strength=8.0, bits=8):
    enc = encode_normals(height_to_normals(height, strength=strength, convention=convention))
    q = 2.0**bits - 1
    return (np.round(enc * q) / q).astype(np.float32)


# ------------------------------------------------------------------ normal maps


@pytest.mark.parametrize("convention", ["opengl", "directx"])
def test_convention_detected_on_envtool_maps(convention):
    enc = encoded(bumpy_height(), convention)
    est = normals.detect_normal_convention(enc)
    assert est.convention == convention
    assert est.ratio > 10  # exact central differences commute: the right sign has ~no curl
    good = normals.rule_normal_convention(enc, expected=convention)
    other = "directx" if convention == "opengl" else "opengl"
    bad = normals.rule_normal_convention(enc, expected=other)
    assert good.passed and good.figure < 0.1
    assert not bad.passed and bad.severity == "error" and bad.figure > 10
    assert "flip the green" in bad.message


def test_curl_is_independent_of_strength():
    h = bumpy_height(seed=3)
    a = normals.curl_energy(encoded(h, "opengl", strength=2.0, bits=16), y_sign=-1)
    b = normals.curl_energy(encoded(h, "opengl", strength=6.0, bits=16), y_sign=-1)
    assert a == pytest.approx(b, rel=0.15)


@pytest.mark.shared_assets
@pytest.mark.parametrize(
    "name, convention",
    [
        ("ambientcg_Chip005/Chip005_1K_NormalGL.jpg", "opengl"),
        ("ambientcg_Chip005/Chip005_1K_NormalDX.jpg", "directx"),
        ("ambientcg_Moss002/Moss002_1K_NormalGL.jpg", "opengl"),
        ("ambientcg_Moss002/Moss002_1K_NormalDX.jpg", "directx"),
        ("ambientcg_Ice002/Ice002_1K-JPG_NormalGL.jpg", "opengl"),
        ("cc0textures_Metal08_2K/Metal08_nrm.jpg", "directx"),  # DirectX per the MANIFEST
    ],
)
def test_convention_detected_on_real_maps(name, convention):
    from envtool.io.images import read_image

    enc = read_image(need(PAIRS / name), colorspace="data").pixels
    est = normals.detect_normal_convention(enc)
    assert est.convention == convention, est
    assert est.ratio > 1.6  # measured 1.72 (Metal08) to 2.6 (Moss002)


def test_flat_and_separable_maps_are_undetermined():
    flat = np.full((16, 16, 3), (0.5, 0.5, 1.0), np.float32)
    r = normals.rule_normal_convention(flat)
    assert r.passed and r.severity == "warning" and np.isnan(r.figure)
    # h = f(x) + g(y) has no mixed derivative: both signs are integrable
    x = np.arange(64)
    h = np.sin(x / 5.0)[None, :] + np.cos(x / 7.0)[:, None]
    enc = encoded(h, "directx", strength=3.0, bits=16)
    assert normals.detect_normal_convention(enc).convention is None
    r = normals.rule_normal_convention(enc)
    assert r.severity == "warning" and not r.passed


def test_length_rule_catches_srgb_decoded_map():
    enc = encoded(bumpy_height(), "opengl")
    ok = normals.rule_normal_length(enc, bits=8)
    assert ok.passed and ok.figure == 0.0
    decoded_as_colour = srgb_to_linear(enc).astype(np.float32)
    bad = normals.rule_normal_length(decoded_as_colour, bits=8)
    assert not bad.passed and bad.figure > 0.5  # (0.5, 0.5, 1) decodes to |n| = 1.32


def test_z_rule():
    enc = encoded(bumpy_height(), "opengl")
    assert normals.rule_normal_z(enc).passed
    flipped = enc.copy()
    flipped[:8, :, 2] = 1.0 - flipped[:8, :, 2]  # an eighth of the texels point inward
    r = normals.rule_normal_z(flipped)
    assert not r.passed and r.figure == pytest.approx(1 / 8, abs=1e-9)


def test_normal_rules_on_extremes():
    one = np.array([[[0.5, 0.5, 1.0]]], np.float32)
    results = normals.normal_map_rules(one)
    assert all(r.passed for r in results)
    nan = np.full((8, 8, 3), np.nan, np.float32)
    length = normals.rule_normal_length(nan)
    assert not length.passed and length.figure == 1.0


def test_colour_tag_rule():
    assert normals.rule_normal_colour_tag([]).passed
    r = normals.rule_normal_colour_tag(["sRGB", "gAMA"])
    assert not r.passed and r.figure == 2 and "sRGB" in r.message


# -------------------------------------------------------------------- lat-long


def test_latlong_rules_pass_on_a_function_of_direction():
    img = smooth_latlong()
    results = {r.rule: r for r in latlong.latlong_rules(img)}
    assert all(r.passed for r in results.values()), results
    assert results["latlong.seam"].figure < 1.5
    assert results["latlong.poles"].figure < 0.2


def test_latlong_seam_fails_on_a_cropped_panorama():
    img = smooth_latlong(64)[:, :96]  # 270 degrees
    r = latlong.rule_latlong_seam(img)
    assert not r.passed and r.figure > 5


def test_latlong_poles_warn_on_a_photograph():
    rng = np.random.default_rng(1)
    img = rng.random((16, 32, 3)).astype(np.float32)
    r = latlong.rule_latlong_poles(img)
    assert not r.passed and r.severity == "warning" and r.figure > 0.5


def test_latlong_aspect_and_nan():
    assert latlong.rule_latlong_aspect(512, 1024).passed
    r = latlong.rule_latlong_aspect(500, 1024)
    assert not r.passed and r.figure == pytest.approx(1024 / 500 - 2)
    img = smooth_latlong(8)
    img[2, 3, 1] = np.nan
    img[4, 4, 0] = np.inf
    results = {r.rule: r for r in latlong.latlong_rules(img)}
    assert results["latlong.finite"].figure == 2 and not results["latlong.finite"].passed
    assert np.isfinite(results["latlong.seam"].figure)
    tiny = latlong.latlong_rules(np.ones((1, 2, 3), np.float32))
    assert {r.rule for r in tiny} >= {"latlong.aspect", "latlong.seam"}


def test_negative_values_warn():
    img = smooth_latlong(8)
    img[0, 0, 0] = -0.01
    r = latlong.rule_latlong_non_negative(img)
    assert not r.passed and r.severity == "warning" and r.figure == 1


# ------------------------------------------------------------------------ cube


def test_cube_rules():
    good = {r.rule: r for r in cube.cube_rules(smooth_cube(), power_of_two=True)}
    assert all(r.passed for r in good.values())
    assert set(good) == {
        "cube.faces_square",
        "cube.power_of_two",
        "cube.finite",
        "cube.non_negative",
        "cube.seams",
    }
    bad = smooth_cube(64)
    bad[2] = np.rot90(bad[2])
    seams = cube.rule_cube_seams(bad)
    assert not seams.passed and "+Y" in seams.message and seams.figure > 1.9
    small = smooth_cube(16)
    small[2] = np.rot90(small[2])
    seams = cube.rule_cube_seams(small)  # measured, but too small to fail
    assert seams.passed and seams.severity == "warning" and "conclusive" in seams.message
    assert not cube.rule_cube_power_of_two(24).passed
    assert cube.rule_cube_power_of_two(1).passed


def test_faces_square():
    r = cube.rule_cube_faces_square([(16, 16)] * 5 + [(16, 8)])
    assert not r.passed and r.figure == 1 and "-Z" in r.message
    r = cube.rule_cube_faces_square([(16, 16)] * 5)
    assert not r.passed and "5 faces" in r.message


def test_cube_seams_with_nan_still_measured():
    c = smooth_cube(8)
    c[0, 0, 0, 0] = np.nan
    results = {r.rule: r for r in cube.cube_rules(c)}
    assert results["cube.finite"].figure == 1
    assert results["cube.seams"].passed


# ----------------------------------------------------------------------- meshes


def test_mesh_rules_pass_on_mikktspace_tangents():
    p, n, uv, f = grid()
    t = per_vertex_tangents(p, n, uv, f)
    results = meshes.mesh_rules(p, n, uv, f, t)
    assert [r.rule for r in results] == [
        "mesh.tangent_present",
        "mesh.tangent_unit",
        "mesh.tangent_orthogonal",
        "mesh.tangent_w",
        "mesh.tangent_w_per_triangle",
        "mesh.tangent_mikktspace",
    ]
    assert all(r.passed for r in results), results


def test_mesh_rules_fail_one_by_one():
    p, n, uv, f = grid()
    t = per_vertex_tangents(p, n, uv, f)
    by = lambda tt: {r.rule: r for r in meshes.mesh_rules(p, n, uv, f, tt)}  # noqa: E731
    long = t.copy()
    long[0, :3] *= 1.01
    assert not by(long)["mesh.tangent_unit"].passed
    assert by(long)["mesh.tangent_unit"].figure == pytest.approx(0.01, rel=1e-6)
    bent = t.copy()
    bent[:, :3] = n  # tangent along the normal
    assert by(bent)["mesh.tangent_orthogonal"].figure == pytest.approx(1.0)
    half = t.copy()
    half[3, 3] = 0.5
    assert not by(half)["mesh.tangent_w"].passed
    mixed = t.copy()
    mixed[0, 3] = -mixed[0, 3]
    r = by(mixed)["mesh.tangent_w_per_triangle"]
    assert not r.passed and r.figure == np.count_nonzero((f == 0).any(axis=1))
    turned = t.copy()  # rotated by 90 degrees in the tangent plane: unit and orthogonal
    turned[:, :3] = np.cross(n, t[:, :3])
    r = by(turned)
    assert r["mesh.tangent_unit"].passed and r["mesh.tangent_orthogonal"].passed
    assert not r["mesh.tangent_mikktspace"].passed and r["mesh.tangent_mikktspace"].figure == 1


def test_mesh_without_tangents():
    p, n, uv, f = grid()
    results = meshes.mesh_rules(p, n, uv, f, None)
    assert len(results) == 1 and not results[0].passed
    assert results[0].rule == "mesh.tangent_present"


def _gltf(name):
    from envtool.io.meshes import read_gltf

    prim = read_gltf(need(ASSETS / "meshes" / name))[0]
    a = prim.attributes
    uv = np.stack([a["TEXCOORD_0"][:, 0], 1 - a["TEXCOORD_0"][:, 1]], 1)
    return meshes.mesh_rules(a["POSITION"], a["NORMAL"], uv, prim.faces, a["TANGENT"])


@pytest.mark.shared_assets
def test_khronos_mirror_test_passes():
    results = _gltf("NormalTangentMirrorTest/NormalTangentMirrorTest.gltf")
    assert all(r.passed for r in results), [r for r in results if not r.passed]


@pytest.mark.shared_assets
def test_suzanne_fails_orthogonality():
    results = {r.rule: r for r in _gltf("Suzanne_gltf/Suzanne.gltf")}
    assert not results["mesh.tangent_orthogonal"].passed
    assert results["mesh.tangent_orthogonal"].figure > 0.5
    assert results["mesh.tangent_unit"].passed and results["mesh.tangent_w"].passed


def test_rule_table_is_complete_and_json_safe():
    for name, info in registry.RULES.items():
        assert name.split(".")[0] in ("cube", "latlong", "normal", "mesh")
        assert info.severity in ("error", "warning")
    r = normals.rule_normal_convention(np.full((4, 4, 3), 0.5, np.float32))
    assert r.as_dict()["figure"] is None


def test_core_imports_no_click_or_oiio():
    import subprocess
    import sys

    code = (
        "import sys, envtool.core.check; "
        "print('click' in sys.modules, 'OpenImageIO' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_normal_power_of_two_checks_both_edges():
    enc = np.full((16, 24, 3), (0.5, 0.5, 1.0), np.float32)
    r = {x.rule: x for x in normals.normal_map_rules(enc, power_of_two=True)}["normal.power_of_two"]
    assert not r.passed and r.figure == 24
    sq = normals.normal_map_rules(enc[:, :16], power_of_two=True, sizes=[16], max_size=16)
    assert all(x.passed for x in sq if x.rule in ("normal.power_of_two", "normal.size"))
    big = normals.rule_normal_size(32, sizes=[16, 64], max_size=16)
    assert not big.passed and "not one of [16, 64]" in big.message and "above" in big.message
