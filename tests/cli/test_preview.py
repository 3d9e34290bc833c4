"""Tests of `envtool preview`: verdicts on real HDRIs, gates, sheets, bad input."""

import json
from pathlib import Path

import numpy as np
import pytest
from _make import mirror_sphere_flips, with_rotated_face
from _paths import ASSETS as _ASSETS_ROOT
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.core.conventions import FACE_TOKENS, face_directions
from envtool.core.render import scene as render
from envtool.io.sheets import flip_error
from envtool.pipelines.preview import preview_cube

ASSETS = _ASSETS_ROOT
VENICE = ASSETS / "equirect_hdr" / "venice_sunset_1k.hdr"

needs_assets = pytest.mark.skipif(not VENICE.exists(), reason=f"test asset missing: {VENICE}")


@pytest.fixture(scope="module")
def venice():
    from envtool.io.images import read_image

    return read_image(VENICE).pixels


@pytest.fixture(scope="module")
def venice_cube(venice):
    """A correct cube of a real HDRI: the lat-long sampled at every texel centre."""
    from envtool.core.cube.sampling import sample_projection

    return sample_projection(venice, "latlong", face_directions(256))


def view_flips(source, faces, size=96):
    """Mean FLIP of the mirror sphere in every preview view."""
    return np.array([f[0] for f in mirror_sphere_flips(source, faces, render.PREVIEW_VIEWS, size)])


@pytest.mark.shared_assets
@needs_assets
def test_correct_cube_scores_high_and_a_rotated_face_clearly_worse(venice, venice_cube):
    good = view_flips(venice, venice_cube)
    bad = view_flips(venice, with_rotated_face(venice_cube))
    assert good.max() < 0.03  # measured ~0.015 at 96 px
    assert bad.max() > 0.2  # the view facing +Z sees the turned face head-on
    assert np.all(bad > good)  # every view sees it (the spheres show every face)
    assert bad.max() > 10 * good.max()


@pytest.mark.shared_assets
@needs_assets
def test_a_face_shifted_by_three_texels_shows_in_the_seam_band(venice, venice_cube):
    """A subtle seam error: small in the mean, plain in the band along the face edge."""
    from envtool.core.cube.sampling import sample_cube, sample_projection

    shifted = venice_cube.copy()
    shifted[0] = np.roll(venice_cube[0], 3, axis=1)  # +X moved sideways by 3 texels
    cam = render.view_camera(render.PREVIEW_VIEWS[1], size=96)  # edge +X/+Z at the centre column
    ref = render.tone_map(
        render.render_mirror_sphere(lambda d: sample_projection(venice, "latlong", d), cam).radiance
    )
    maps = {}
    for name, faces in (("good", venice_cube), ("shifted", shifted)):
        got = render.tone_map(
            render.render_mirror_sphere(lambda d, faces=faces: sample_cube(faces, d), cam).radiance
        )
        maps[name] = flip_error(ref, got)[2]
    band = slice(44, 52)  # 8 columns around the +X/+Z edge (it runs down the centre)
    assert maps["good"][:, band].max() < 0.15  # measured 0.07
    assert maps["shifted"][:, band].max() > 0.3  # measured 0.40
    assert maps["shifted"][:, band].mean() > 4 * maps["good"][:, band].mean()  # 0.084 vs 0.010


# ------------------------------------------------------------------- the CLI


def write_cube(folder: Path, faces: np.ndarray, name="cube") -> str:
    from envtool.io.images import write_image

    for token, face in zip(FACE_TOKENS, faces, strict=True):
        write_image(folder / f"{name}_{token}.exr", face, float_type="float")
    return str(folder / f"{name}_{{face}}.exr")


@pytest.fixture()
def venice_cli_cubes(tmp_path, venice_cube):
    good = write_cube(tmp_path, venice_cube, "good")
    bad = write_cube(tmp_path, with_rotated_face(venice_cube), "bad")
    return good, bad


@pytest.fixture()
def cli_cubes(tmp_path, sky_faces):
    """A correct cube of the generated sky (conftest) and the same with +Z rotated."""
    good = write_cube(tmp_path, sky_faces, "good")
    bad = write_cube(tmp_path, with_rotated_face(sky_faces), "bad")
    return good, bad


@pytest.mark.shared_assets
@needs_assets
def test_cli_gate_passes_a_correct_cube_and_fails_a_rotated_face(tmp_path, venice_cli_cubes):
    good, bad = venice_cli_cubes
    runner = CliRunner()
    args = ["preview", "cube", "--against", str(VENICE), "--size", "64", "--json"]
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
    assert not report["passed"] and report["worst_flip_mean"] > 0.2
    assert sheet.exists()  # the sheet is written so that the failure can be looked at


def test_cli_sheet_is_a_png_of_the_expected_size_and_byte_identical(tmp_path, cli_cubes):
    from envtool.io.images import read_image

    good, _ = cli_cubes
    runner = CliRunner()
    outputs = []
    for name in ("a.png", "b.png"):
        out = tmp_path / name
        result = runner.invoke(cli, ["preview", "cube", good, "--size", "32", "-o", str(out)])
        assert result.exit_code == 0, result.output
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1]
    sheet = read_image(tmp_path / "a.png", colorspace="data")
    # 6 views in a 3 x 2 grid of 32 px panels, 4 px gaps, the title wrapped above them
    assert sheet.width == 4 + 3 * 36 and sheet.height > 4 + 2 * 36 + 14
    # the file is the sheet the pipeline composed, byte for byte
    report = preview_cube(good, size=32, make_sheet=True)
    assert np.array_equal(np.rint(sheet.pixels * 255).astype(np.uint8), report.sheet_pixels)


@pytest.mark.parametrize(
    "extra, code, message",
    [
        (["--max-flip", "0.1"], 2, "--max-flip needs --against"),
        (["-o", "sheet.jpg"], 2, "PNG"),
        (["--exposure", "nan"], 2, "--exposure"),
    ],
)
def test_cli_usage_errors_are_one_line(tmp_path, cli_cubes, extra, code, message):
    good, _ = cli_cubes
    result = CliRunner().invoke(cli, ["preview", "cube", good, *extra])
    assert result.exit_code == code
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.output


def test_cli_bad_source_and_missing_files(tmp_path, cli_cubes):
    from envtool.io.images import write_image

    good, _ = cli_cubes
    square = tmp_path / "square.exr"
    write_image(square, np.ones((16, 16, 3), np.float32))
    odd = tmp_path / "odd.exr"
    write_image(odd, np.ones((10, 16, 3), np.float32))
    runner = CliRunner()
    sheet = tmp_path / "out.png"
    for source, code, message in (
        (square, 2, "--source-projection sphere"),
        (odd, 1, "cannot tell the projection"),
        (tmp_path / "missing.hdr", 1, "missing.hdr"),
    ):
        result = runner.invoke(
            cli, ["preview", "cube", good, "--against", str(source), "-o", str(sheet)]
        )
        assert result.exit_code == code, result.output
        assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1
        assert not sheet.exists()  # no partial output
    result = runner.invoke(cli, ["preview", "cube", str(tmp_path / "nothing_{face}.exr")])
    assert result.exit_code == 1 and "Traceback" not in result.output
    (tmp_path / "no").write_text("a file where a folder should be")
    result = runner.invoke(cli, ["preview", "cube", good, "-o", str(tmp_path / "no" / "s.png")])
    assert result.exit_code == 1 and "not a folder" in result.stderr


# ------------------------------------------------------------ preview normals

CHIP = ASSETS / "height_normal" / "ambientcg_Chip005" / "Chip005_1K"


@pytest.fixture(scope="module")
def chip_crops(tmp_path_factory):
    """384 x 384 crops of a real height map and its author's OpenGL and DirectX normal maps."""
    if not CHIP.with_name("Chip005_1K_NormalGL.jpg").exists():
        pytest.skip(f"test asset missing: {CHIP}")
    from envtool.io.images import read_image, write_image

    folder = tmp_path_factory.mktemp("chip")
    paths = {}
    for name in ("Displacement", "NormalGL", "NormalDX"):
        pixels = read_image(f"{CHIP}_{name}.jpg", colorspace="data").pixels[:384, :384]
        paths[name] = folder / f"{name}.png"
        write_image(paths[name], pixels, colorspace="data")  # 8-bit in, 8-bit out: exact
    return paths


@pytest.mark.shared_assets
def test_cli_normals_green_flip_scores_clearly_worse(chip_crops, tmp_path):
    runner = CliRunner()
    base = ["preview", "normals", "--height", str(chip_crops["Displacement"]), "--json"]
    right = runner.invoke(cli, [*base, str(chip_crops["NormalGL"]), "-o", str(tmp_path / "n.png")])
    assert right.exit_code == 0, right.output
    right = json.loads(right.stdout)
    wrong = runner.invoke(cli, [*base, str(chip_crops["NormalDX"])])  # DirectX read as OpenGL
    assert wrong.exit_code == 0
    assert "looks like a directx map" in wrong.stderr
    wrong = json.loads(wrong.stdout)
    assert not right["green_looks_flipped"] and wrong["green_looks_flipped"]
    assert wrong["strengths"][0]["mean_rmse"] > 1.4 * right["strengths"][0]["mean_rmse"]
    assert len(right["strengths"][0]["lights"]) == 4
    assert min(li["elevation_deg"] for li in right["strengths"][0]["lights"]) <= 5
    # told the right convention, the DirectX map scores like the OpenGL one
    fixed = runner.invoke(
        cli, [*base, str(chip_crops["NormalDX"]), "--normal-convention", "directx"]
    )
    fixed = json.loads(fixed.stdout)
    assert fixed["strengths"][0]["mean_rmse"] == pytest.approx(
        right["strengths"][0]["mean_rmse"], rel=0.05
    )
    assert (tmp_path / "n.png").exists()
    # the torus wearing the author's map looks like the torus wearing envtool's map of the height
    assert 0 < right["torus_flip_mean_vs_height"] < 0.1


@pytest.mark.shared_assets
def test_cli_normals_several_strengths_pick_the_best(chip_crops):
    result = CliRunner().invoke(
        cli,
        [
            "preview",
            "normals",
            str(chip_crops["NormalGL"]),
            "--height",
            str(chip_crops["Displacement"]),
            "--strength",
            "0.5",
            "--strength",
            "4",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert [s["strength"] for s in report["strengths"]] == [0.5, 4.0]
    assert report["best_strength"] == 4.0  # the fitted k of this map is about 4.3


@pytest.mark.shared_assets
def test_cli_normals_bad_input(chip_crops, tmp_path):
    from envtool.io.images import write_image

    small = tmp_path / "small.png"
    write_image(small, np.zeros((8, 8, 1), np.float32), colorspace="data")
    runner = CliRunner()
    result = runner.invoke(
        cli, ["preview", "normals", str(chip_crops["NormalGL"]), "--height", str(small)]
    )
    assert result.exit_code == 1 and "same size" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    result = runner.invoke(cli, ["preview", "normals", str(small), "--height", str(small)])
    assert result.exit_code == 1 and "3 channels" in result.stderr
    result = runner.invoke(cli, ["preview", "normals", str(chip_crops["NormalGL"])])
    assert result.exit_code == 2  # --height is required
    height = np.zeros((8, 8, 1), np.float32)
    height[2, 3] = np.nan
    nan_height = tmp_path / "nan_height.exr"
    write_image(nan_height, height, float_type="float")
    flat = np.broadcast_to(np.float32([0.5, 0.5, 1.0]), (8, 8, 3)).copy()
    flat_map = tmp_path / "flat.exr"
    write_image(flat_map, flat, float_type="float")
    result = runner.invoke(cli, ["preview", "normals", str(flat_map), "--height", str(nan_height)])
    assert result.exit_code == 1 and "1 NaN or infinite" in result.stderr
    flat[0, 0, 1] = np.inf
    inf_map = tmp_path / "inf.exr"
    write_image(inf_map, flat, float_type="float")
    zero_height = tmp_path / "zero.exr"
    write_image(zero_height, np.zeros((8, 8, 1), np.float32), float_type="float")
    result = runner.invoke(cli, ["preview", "normals", str(inf_map), "--height", str(zero_height)])
    assert result.exit_code == 1 and "NaN or infinite" in result.stderr
    # a flat map over a flat height: nothing to fit, no error at all
    result = runner.invoke(
        cli, ["preview", "normals", str(flat_map), "--height", str(zero_height), "--json"]
    )
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert all(li["rmse"] == 0 for li in report["strengths"][0]["lights"])


# ----------------------------------------------------------- preview tangents

MIRROR = ASSETS / "meshes" / "NormalTangentMirrorTest" / "NormalTangentMirrorTest.gltf"
needs_mirror = pytest.mark.skipif(not MIRROR.exists(), reason=f"test asset missing: {MIRROR}")


@pytest.mark.shared_assets
@needs_mirror
def test_cli_tangents_file_frames_agree_with_envtool_and_broken_ones_do_not(tmp_path):
    from envtool.io.meshes import read_gltf, write_gltf

    runner = CliRunner()
    normal_map = MIRROR.with_name("NormalTangentMirrorTest_Normal.png")
    sheet = tmp_path / "t.png"
    result = runner.invoke(
        cli,
        [
            "preview",
            "tangents",
            str(MIRROR),
            "--normal-map",
            str(normal_map),
            "--size",
            "96",
            "--json",
            "-o",
            str(sheet),
        ],
    )
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["tangents"] == "file" and report["mirrored_triangles"] > 0
    assert all(v["flip_mean_vs_mikktspace"] < 0.002 for v in report["views"])
    assert sheet.exists()
    # the same mesh with the sign w of its tangents flipped: the mirrored halves break
    prim = read_gltf(MIRROR)[0]
    a = prim.attributes
    tangents = a["TANGENT"].copy()
    tangents[:, 3] *= -1
    broken = tmp_path / "broken.gltf"
    uv = np.stack([a["TEXCOORD_0"][:, 0], 1 - a["TEXCOORD_0"][:, 1]], axis=1)
    write_gltf(broken, a["POSITION"], a["NORMAL"], uv, tangents, prim.faces)
    result = runner.invoke(
        cli,
        [
            "preview",
            "tangents",
            str(broken),
            "--normal-map",
            str(normal_map),
            "--size",
            "96",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    broken_report = json.loads(result.stdout)
    assert min(v["flip_mean_vs_mikktspace"] for v in broken_report["views"]) > 0.05


def test_cli_tangents_torus_obj_and_bad_input(tmp_path):
    from envtool.core.render.raster import torus_mesh

    mesh = torus_mesh(ring_segments=24, tube_segments=12)
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.positions]
    lines += [f"vt {u:.9g} {v:.9g}" for u, v in mesh.uvs]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.normals]
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}/{i + 1}" for i in f) for f in mesh.faces]
    obj = tmp_path / "torus.obj"
    obj.write_text("\n".join(lines) + "\n")
    runner = CliRunner()
    result = runner.invoke(cli, ["preview", "tangents", str(obj), "--size", "48", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["tangents"] == "mikktspace" and report["triangles"] == 2 * 24 * 12
    assert all(v["coverage"] > 0.1 for v in report["views"])
    no_uv = tmp_path / "no_uv.obj"
    no_uv.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    result = runner.invoke(cli, ["preview", "tangents", str(no_uv)])
    assert result.exit_code == 1 and "no UVs" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    result = runner.invoke(cli, ["preview", "tangents", str(obj), "--tangents", "file"])
    assert result.exit_code == 2 and "no TANGENT" in result.stderr
    result = runner.invoke(cli, ["preview", "tangents", str(tmp_path / "missing.obj")])
    assert result.exit_code == 1 and "Traceback" not in result.output


def test_cli_preview_help_lists_the_subcommands():
    result = CliRunner().invoke(cli, ["preview", "--help"])
    assert result.exit_code == 0
    for name in ("cube", "normals", "tangents"):
        assert name in result.output


def test_cli_tangents_sheet_is_byte_identical_between_runs(tmp_path):
    from envtool.core.render.raster import torus_mesh
    from envtool.core.tangents.mikktspace import vertex_tangents
    from envtool.io.meshes import write_gltf

    mesh = torus_mesh(ring_segments=16, tube_segments=8)
    frames = vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces)
    # per-corner frames written as a glTF with one vertex per corner
    corners = mesh.faces.reshape(-1)
    path = tmp_path / "torus.gltf"
    write_gltf(
        path,
        mesh.positions[corners],
        frames.normals,
        mesh.uvs[corners],
        frames.tangents,
        np.arange(corners.size).reshape(-1, 3),
    )
    outputs = []
    for name in ("a.png", "b.png"):
        result = CliRunner().invoke(
            cli,
            [
                "preview",
                "tangents",
                str(path),
                "--size",
                "40",
                "-o",
                str(tmp_path / name),
                "--json",
            ],
        )
        assert result.exit_code == 0, result.output
        outputs.append((tmp_path / name).read_bytes())
        report = json.loads(result.stdout)
        assert report["tangents"] == "file"
        # envtool's own frames written to the file and read back agree with envtool's
        assert all(v["flip_mean_vs_mikktspace"] < 1e-3 for v in report["views"])
    assert outputs[0] == outputs[1]
