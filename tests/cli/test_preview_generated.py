"""`envtool preview` on generated assets: the sample sky, height map and mirrored panel.

Each test here checks on data envtool generates a behaviour that the tests marked
``shared_assets`` in test_preview.py check on third-party files.
"""

import json

import numpy as np
import pytest
from _make import mirror_sphere_flips, with_rotated_face
from _paths import ROOT
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.core.conventions import FACE_TOKENS, face_directions
from envtool.core.render import scene as render

SKY = ROOT / "samples" / "sky.hdr"


@pytest.fixture(scope="module")
def sky():
    from envtool.io.images import read_image

    return read_image(SKY).pixels


@pytest.fixture(scope="module")
def sky_cube(sky):
    """A correct 128 cube of the sample sky: the lat-long sampled at every texel centre."""
    from envtool.core.cube.sampling import sample_projection

    return sample_projection(sky, "latlong", face_directions(128))


def test_correct_cube_scores_high_and_a_rotated_face_clearly_worse(sky, sky_cube):
    views = render.PREVIEW_VIEWS
    good = np.array([f[0] for f in mirror_sphere_flips(sky, sky_cube, views)])
    bad = np.array([f[0] for f in mirror_sphere_flips(sky, with_rotated_face(sky_cube), views)])
    assert good.max() < 0.03  # measured 0.018
    assert bad.max() > 0.3  # measured 0.61: the view facing +Z sees the turned face head-on
    assert np.all(bad > good)  # every view sees it (the spheres show every face)
    assert bad.max() > 10 * good.max()


def test_a_face_shifted_by_three_texels_shows_in_the_seam_band(sky, sky_cube):
    shifted = sky_cube.copy()
    shifted[0] = np.roll(sky_cube[0], 3, axis=1)  # +X moved sideways by 3 texels
    view = [render.PREVIEW_VIEWS[1]]  # edge +X/+Z down the centre column
    good = mirror_sphere_flips(sky, sky_cube, view)[0][2]
    bad = mirror_sphere_flips(sky, shifted, view)[0][2]
    band = slice(44, 52)  # 8 columns around the +X/+Z edge
    assert bad[:, band].max() > 1.3 * good[:, band].max()  # measured 0.31 against 0.20
    assert bad[:, band].mean() > 4 * good[:, band].mean()  # measured 0.072 against 0.014


def write_cube(folder, faces, name):
    from envtool.io.images import write_image

    for token, face in zip(FACE_TOKENS, faces, strict=True):
        write_image(folder / f"{name}_{token}.exr", face, float_type="float")
    return str(folder / f"{name}_{{face}}.exr")


def test_cli_gate_passes_a_correct_cube_and_fails_a_rotated_face(tmp_path, sky_cube):
    good = write_cube(tmp_path, sky_cube, "good")
    bad = write_cube(tmp_path, with_rotated_face(sky_cube), "bad")
    runner = CliRunner()
    args = ["preview", "cube", "--against", str(SKY), "--size", "64", "--json"]
    ok = runner.invoke(cli, [*args, good, "--max-flip", "0.05"])
    assert ok.exit_code == 0, ok.output
    report = json.loads(ok.stdout)
    assert report["passed"] and len(report["views"]) == len(render.PREVIEW_VIEWS)
    assert all(v["flip_mean"] < 0.05 and v["psnr_db"] > 30 for v in report["views"])
    sheet = tmp_path / "bad.png"
    fail = runner.invoke(cli, [*args, bad, "--max-flip", "0.05", "-o", str(sheet)])
    assert fail.exit_code == 1
    errors = [line for line in fail.stderr.splitlines() if line.startswith("envtool: error")]
    assert len(errors) == 1 and "above --max-flip" in errors[0]
    report = json.loads(fail.stdout)
    assert not report["passed"] and report["worst_flip_mean"] > 0.1
    assert sheet.exists()  # the sheet is written so that the failure can be looked at


# ------------------------------------------------------------ preview normals


def preview_normals(height_pair, normal_map, *extra):
    args = ["preview", "normals", str(normal_map), "--height", str(height_pair["height"])]
    result = CliRunner().invoke(cli, [*args, "--json", *extra])
    return result


def test_cli_normals_green_flip_scores_clearly_worse(height_pair, tmp_path):
    sheet = tmp_path / "n.png"
    right = preview_normals(height_pair, height_pair["opengl"], "-o", str(sheet))
    assert right.exit_code == 0, right.output
    right = json.loads(right.stdout)
    wrong = preview_normals(height_pair, height_pair["directx"])  # DirectX read as OpenGL
    assert wrong.exit_code == 0
    assert "looks like a directx map" in wrong.stderr
    wrong = json.loads(wrong.stdout)
    assert not right["green_looks_flipped"] and wrong["green_looks_flipped"]
    assert wrong["strengths"][0]["mean_rmse"] > 1.4 * right["strengths"][0]["mean_rmse"]
    # the fitted strength is near the one the exact maps were made for (measured 8.98 for 8:
    # the fit compares with finite differences, which flatten the rivets' steepest slopes)
    assert right["strengths"][0]["strength"] == pytest.approx(height_pair["strength"], rel=0.2)
    fixed = preview_normals(height_pair, height_pair["directx"], "--normal-convention", "directx")
    fixed = json.loads(fixed.stdout)
    assert fixed["strengths"][0]["mean_rmse"] == pytest.approx(
        right["strengths"][0]["mean_rmse"], rel=0.05
    )
    assert sheet.exists()
    assert 0 <= right["torus_flip_mean_vs_height"] < 0.1


def test_cli_normals_several_strengths_pick_the_best(height_pair):
    result = preview_normals(
        height_pair, height_pair["opengl"], "--strength", "2", "--strength", "8"
    )
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert [s["strength"] for s in report["strengths"]] == [2.0, 8.0]
    assert report["best_strength"] == 8.0  # the maps are exact at HEIGHT_STRENGTH = 8


def test_cli_normals_bad_input(height_pair, tmp_path):
    from envtool.io.images import write_image

    small = tmp_path / "small.png"
    write_image(small, np.zeros((8, 8, 1), np.float32), colorspace="data")
    runner = CliRunner()
    result = runner.invoke(
        cli, ["preview", "normals", str(height_pair["opengl"]), "--height", str(small)]
    )
    assert result.exit_code == 1 and "same size" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    result = runner.invoke(cli, ["preview", "normals", str(small), "--height", str(small)])
    assert result.exit_code == 1 and "3 channels" in result.stderr
    result = runner.invoke(cli, ["preview", "normals", str(height_pair["opengl"])])
    assert result.exit_code == 2  # --height is required


# ----------------------------------------------------------- preview tangents


def test_cli_tangents_file_frames_agree_with_envtool_and_broken_ones_do_not(tmp_path, meshes):
    from envtool.io.meshes import read_gltf, write_gltf

    runner = CliRunner()
    with_tangents = tmp_path / "panel_t.gltf"
    result = runner.invoke(cli, ["tangents", str(meshes["gltf"]), "-o", str(with_tangents)])
    assert result.exit_code == 0, result.output
    sheet = tmp_path / "t.png"
    args = ["--normal-map", str(meshes["normal_map"]), "--size", "96", "--json"]
    result = runner.invoke(
        cli, ["preview", "tangents", str(with_tangents), *args, "-o", str(sheet)]
    )
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["tangents"] == "file" and report["mirrored_triangles"] == 192  # one half
    assert all(v["flip_mean_vs_mikktspace"] < 0.002 for v in report["views"])
    assert sheet.exists()
    # the sign w of every tangent flipped: the mirrored half is lit from the wrong side
    prim = read_gltf(with_tangents)[0]
    a = prim.attributes
    tangents = a["TANGENT"].copy()
    tangents[:, 3] *= -1
    broken = tmp_path / "broken.gltf"
    uv = np.stack([a["TEXCOORD_0"][:, 0], 1 - a["TEXCOORD_0"][:, 1]], axis=1)
    write_gltf(broken, a["POSITION"], a["NORMAL"], uv, tangents, prim.faces)
    result = runner.invoke(cli, ["preview", "tangents", str(broken), *args])
    assert result.exit_code == 0, result.output
    broken_report = json.loads(result.stdout)
    assert min(v["flip_mean_vs_mikktspace"] for v in broken_report["views"]) > 0.02
