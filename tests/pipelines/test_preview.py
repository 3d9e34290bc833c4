"""Tests of envtool.pipelines.preview on generated data: API = CLI, exposure, limits, sheets."""

import json
import math
import os

import numpy as np
import pytest
from click.testing import CliRunner

import envtool
from envtool.cli.main import cli
from envtool.core.conventions import FACE_TOKENS
from envtool.core.normals.height import encode_normals, height_to_normals
from envtool.core.render.scene import display_to_srgb8
from envtool.errors import ParameterError
from envtool.io.images import write_image
from envtool.pipelines.preview import common


def write_faces(folder, faces, name="cube"):
    for token, face in zip(FACE_TOKENS, faces, strict=True):
        write_image(folder / f"{name}_{token}.exr", face, float_type="float")
    return str(folder / f"{name}_{{face}}.exr")


@pytest.fixture()
def constant_cube(tmp_path):
    """A cube of radiance 2.0 everywhere: every view shows 2.0 on the sky and the sphere."""
    return write_faces(tmp_path, np.full((6, 8, 8, 3), 2.0, np.float32))


@pytest.fixture()
def bumpy_pair(tmp_path):
    """A tiling height map of two sinusoids and its normal map (OpenGL), 64 x 64."""
    y, x = np.mgrid[0:64, 0:64] / 64.0
    height = (np.sin(2 * np.pi * 2 * x) * np.cos(2 * np.pi * 3 * y)).astype(np.float32) * 4
    normals = encode_normals(height_to_normals(height, strength=1.0))
    paths = tmp_path / "n.png", tmp_path / "h.exr"
    write_image(paths[0], normals, bits=16, colorspace="data")
    write_image(paths[1], height[..., None], float_type="float")
    return tuple(str(p) for p in paths)


def test_the_api_functions_are_exported_and_return_what_json_prints(constant_cube, bumpy_pair):
    assert envtool.preview_cube is not None and "preview_tangents" in envtool.__all__
    report = envtool.preview_cube(constant_cube, size=32)
    printed = CliRunner().invoke(cli, ["preview", "cube", constant_cube, "--size", "32", "--json"])
    assert printed.exit_code == 0, printed.output
    assert json.loads(printed.stdout) == report.as_dict()
    normal_map, height = bumpy_pair
    report = envtool.preview_normals(normal_map, height=height, size=32)
    printed = CliRunner().invoke(
        cli, ["preview", "normals", normal_map, "--height", height, "--size", "32", "--json"]
    )
    assert json.loads(printed.stdout) == report.as_dict()


def test_auto_exposure_puts_the_median_on_middle_grey_and_exposure_overrides(constant_cube):
    report = envtool.preview_cube(constant_cube, size=32, make_sheet=True)
    assert report.exposure_rule == "auto"
    assert report.exposure_ev == round(math.log2(0.18 / 2.0), 2)
    top, left = (4 + report.sheet_pixels.shape[0] - 4 - 2 * 36, 4)  # first cell, first row
    centre = report.sheet_pixels[top + 30, left + 16]  # below the label
    expected = display_to_srgb8(np.float32(2.0 * 2**report.exposure_ev))
    assert np.abs(centre.astype(int) - expected).max() <= 1  # 2.0 shown as 0.18 (1/100 stop)
    given = envtool.preview_cube(constant_cube, size=32, exposure=1.0, make_sheet=True)
    assert given.exposure_rule == "given" and given.exposure_ev == 1.0
    assert given.sheet_pixels[top + 30, left + 16].tolist() == [255] * 3  # 4.0 clips
    assert common.auto_exposure_ev(np.zeros((4, 4, 3))) == 0.0  # black: nothing to meter


@pytest.mark.parametrize("exposure", ["nan", "inf", "1e308", "-65", "bright"])
def test_absurd_exposures_are_refused(constant_cube, exposure):
    with pytest.raises(ParameterError, match="--exposure"):
        envtool.preview_cube(constant_cube, exposure=exposure)


def test_progress_is_reported_after_every_view(constant_cube):
    calls = []
    envtool.preview_cube(constant_cube, size=16, progress=lambda done, total: calls.append(done))
    assert calls == [1, 2, 3, 4, 5, 6]


def test_every_requested_strength_is_shown(bumpy_pair):
    normal_map, height = bumpy_pair
    report = envtool.preview_normals(
        normal_map, height=height, strengths=(0.5, 1.0, 1.0), size=32, make_sheet=True
    )
    assert [s["strength"] for s in report.strengths] == [0.5, 1.0, 1.0]
    assert report.best_strength == 1.0  # the height's own strength
    # four rows of lights: the normal map, then geometry and FLIP for each of three strengths
    assert report.sheet_pixels.shape[1] == 4 + (1 + 2 * 3) * 36
    assert report.flip_resolution == [64, 64]


def test_sheet_onto_an_input_is_refused_and_the_input_is_unchanged(
    tmp_path, constant_cube, bumpy_pair
):
    normal_map, height = bumpy_pair
    before = open(normal_map, "rb").read()
    link = tmp_path / "link.png"
    os.symlink(normal_map, link)
    runner = CliRunner()
    for args in (
        ["preview", "normals", normal_map, "--height", height, "-o", normal_map],
        ["preview", "normals", normal_map, "--height", height, "-o", str(link)],
        ["preview", "tangents", "x.obj", "--normal-map", normal_map, "-o", normal_map],
    ):
        result = runner.invoke(cli, args)
        assert result.exit_code == 2, result.output
        assert "the output is the input" in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
    assert open(normal_map, "rb").read() == before
    faces = tmp_path / "faces"
    faces.mkdir()
    for token in FACE_TOKENS:
        write_image(faces / f"{token}.png", np.full((8, 8, 3), 0.5, np.float32))
    with pytest.raises(ParameterError, match="the output is the input"):
        envtool.preview_cube(str(faces), output=faces / "px.png")


def test_memory_estimates_above_the_limit_are_refused_before_any_work(
    tmp_path, monkeypatch, constant_cube
):
    monkeypatch.setattr(common, "MEMORY_LIMIT_BYTES", 2**20)
    sheet = tmp_path / "sheet.png"
    with pytest.raises(ParameterError, match=r"about \d+\.\d GiB") as caught:
        envtool.preview_cube(constant_cube, size=4096, output=sheet)
    assert "--size" in str(caught.value)
    assert not sheet.exists()
    monkeypatch.setattr(common, "MEMORY_LIMIT_BYTES", 6 * 2**30)
    assert common.MEMORY_LIMIT_BYTES > 4096 * 4096 * 160 + 18 * 4100 * 4100 * 3  # the CLI's max


@pytest.mark.parametrize(
    "text",
    [
        "[1, 2]",  # a top-level list
        '{"asset": {"version": "2.0"}, "scene": 5, "scenes": [{"nodes": []}]}',  # no scene 5
        '{"asset": {"version": "2.0"}, "buffers": [{"uri": "data:;base64,@@", "byteLength": 4}]}',
        "{not json",
    ],
)
def test_malformed_gltf_gives_one_line_and_no_sheet(tmp_path, text):
    mesh = tmp_path / "bad.gltf"
    mesh.write_text(text)
    sheet = tmp_path / "sheet.png"
    result = CliRunner().invoke(cli, ["preview", "tangents", str(mesh), "-o", str(sheet)])
    assert result.exit_code == 1, result.output
    assert len(result.stderr.strip().splitlines()) == 1 and "bad.gltf" in result.stderr
    assert "Traceback" not in result.output and not sheet.exists()


def test_the_progress_bar_waits_a_second_and_quiet_keeps_it_off(monkeypatch):
    import io

    from envtool.cli import preview as cli_preview

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    quiet = cli_preview._Progress(True, "preview cube")
    quiet.start -= 5
    quiet(1, 6)
    assert quiet.bar is None
    progress = cli_preview._Progress(False, "preview cube")
    progress(1, 6)  # within the first second: nothing drawn
    assert progress.bar is None and terminal.getvalue() == ""
    progress.start -= 2
    progress(3, 6)
    progress(6, 6)
    progress.close()
    assert "preview cube" in terminal.getvalue() and "6/6" in terminal.getvalue()


def test_the_clipped_share_is_reported_and_warned_about(constant_cube):
    assert envtool.preview_cube(constant_cube, size=16).clipped_fraction == 0.0  # 2.0 -> 0.18
    assert envtool.preview_cube(constant_cube, size=16, exposure=1).clipped_fraction == 1.0
    # Narkowicz's ACES fit reaches white only at 7.24: 4.0 still has a tone
    rolled = envtool.preview_cube(constant_cube, size=16, exposure=1, tonemap="aces")
    assert rolled.clipped_fraction == 0.0
    white = envtool.preview_cube(constant_cube, size=16, exposure=2, tonemap="aces")
    assert white.clipped_fraction == 1.0  # 8.0
    runner = CliRunner()
    loud = runner.invoke(cli, ["preview", "cube", constant_cube, "--size", "16", "--exposure", "1"])
    assert loud.exit_code == 0 and "100.0% of the views' pixels are white" in loud.stderr
    calm = runner.invoke(cli, ["preview", "cube", constant_cube, "--size", "16"])
    assert calm.exit_code == 0 and calm.stderr == ""


def test_read_normal_map_decodes_unit_vectors_zero_as_up_and_counts_bad_texels(tmp_path):
    from envtool.errors import InvalidInputError

    codes = np.float32(
        [[[0.5, 0.5, 0.5], [1.0, 0.5, 0.5]], [[0.5, 1.0, 0.5], [0.0, 0.5, 0.5]]]
    )  # zero, +X, +Y, -X
    path = tmp_path / "codes.exr"
    write_image(path, codes, float_type="float")
    opengl = common.read_normal_map(path, "opengl")
    assert opengl.dtype == np.float32
    assert opengl[0].tolist() == [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]
    assert opengl[1].tolist() == [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
    assert common.read_normal_map(path, "directx")[1, 0].tolist() == [0.0, -1.0, 0.0]
    rng = np.random.default_rng(4)
    random_codes = rng.random((16, 16, 3), dtype=np.float32)
    write_image(path, random_codes, float_type="float")
    decoded = common.read_normal_map(path, "opengl")
    expected = 2.0 * random_codes.astype(np.float64) - 1.0
    expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
    np.testing.assert_allclose(decoded, expected, atol=1e-6)
    random_codes[3, 4, :2] = np.nan  # one texel, two bad channels
    random_codes[5, 6, 2] = np.inf
    write_image(path, random_codes, float_type="float")
    with pytest.raises(InvalidInputError, match="2 texels of the normal map are NaN"):
        common.read_normal_map(path, "opengl")
