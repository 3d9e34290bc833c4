"""Hostile option values and outputs: refused before any work, inputs never overwritten."""

from __future__ import annotations

import pytest
from _contract import assert_refused
from _corpus import sky

from envtool.io.images import write_image


@pytest.fixture
def pano(tmp_path):
    write_image(tmp_path / "pano.exr", sky(32))
    return tmp_path / "pano.exr"


@pytest.fixture
def height(tmp_path):
    import numpy as np

    h = np.add.outer(np.sin(np.arange(64) / 5.0), np.cos(np.arange(64) / 7.0)) / 4 + 0.5
    write_image(tmp_path / "height.png", h.astype(np.float32)[..., None], bits=16)
    return tmp_path / "height.png"


@pytest.mark.parametrize("size", ["65536", "1e20", "nan", "inf", "-1", "0"])
def test_convert_refuses_impossible_sizes_before_work(tmp_path, pano, size):
    assert_refused(["convert", pano, "-o", tmp_path / "o_{face}.exr", "--size", size], tmp_path)


@pytest.mark.parametrize("value", ["1e12", "nan", "inf", "-3"])
def test_bake_normals_refuses_impossible_prefilters(tmp_path, height, value):
    assert_refused(
        ["bake-normals", height, "-o", tmp_path / "n.png", "--prefilter", value], tmp_path
    )


def test_a_huge_but_finite_prefilter_answers_at_once(tmp_path, height):
    from _contract import assert_ok_or_refused

    assert_ok_or_refused(
        ["bake-normals", height, "-o", tmp_path / "n.png", "--prefilter", "1e6"], tmp_path
    )


@pytest.mark.parametrize("value", ["nan", "0", "abc"])
def test_bake_normals_refuses_nan_or_zero_strength(tmp_path, height, value):
    assert_refused(
        ["bake-normals", height, "-o", tmp_path / "n.png", "--strength", value], tmp_path
    )


@pytest.mark.parametrize("value", ["1e308", "nan", "inf"])
def test_preview_refuses_absurd_exposures(tmp_path, pano, value):
    assert_refused(
        ["preview", "cube", pano, "--exposure", value, "-o", tmp_path / "s.png"], tmp_path
    )


def test_preview_refuses_a_view_size_beyond_memory(tmp_path, pano):
    assert_refused(
        ["preview", "cube", pano, "--size", "100000", "-o", tmp_path / "s.png"], tmp_path
    )


def test_convert_onto_its_input_is_refused(tmp_path, pano):
    assert_refused(["convert", pano, "--to", "latlong", "-o", pano], tmp_path, needle="input")


def test_bake_normals_onto_its_input_is_refused(tmp_path, height):
    assert_refused(["bake-normals", height, "-o", height], tmp_path, needle="input")


def test_preview_sheet_onto_an_input_is_refused(tmp_path, height):
    import numpy as np

    n = np.zeros((64, 64, 3), np.float32)
    n[..., 2] = 1
    write_image(tmp_path / "n.png", (n + 1) / 2, colorspace="data")
    assert_refused(
        ["preview", "normals", tmp_path / "n.png", "--height", height, "-o", height],
        tmp_path,
        needle="input",
    )


def test_check_junit_onto_a_checked_asset_is_refused(tmp_path, pano):
    assert_refused(["check", tmp_path, "--no-config", "--junit", pano], tmp_path, needle="input")


def test_latlong_output_with_a_face_template_is_refused(tmp_path, pano):
    assert_refused(["convert", pano, "--to", "latlong", "-o", tmp_path / "x_{face}.exr"], tmp_path)


def test_jobs_far_beyond_the_cores_start_no_more_workers(tmp_path, pano):
    from _contract import run

    result = run(["check", pano, "--no-config", "--jobs", "1000"], tmp_path)
    assert result.exit_code == 0, result.output
