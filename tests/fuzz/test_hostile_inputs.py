"""Hostile files for every command: one line, the documented exit code, nothing changed or left.

Seeded corpora (tests/fuzz/_corpus.py) of broken images, glTF, OBJ and configuration
files, and hypothesis-driven mutations of valid files envtool wrote itself.
"""

from __future__ import annotations

import shutil

import pytest
from _contract import assert_ok_or_refused, assert_refused
from _corpus import (
    broken_configs,
    broken_gltfs,
    broken_images,
    broken_objs,
    mutate,
    nonfinite_gltf,
    sky,
    valid_images,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from envtool.io.images import write_image

IMAGES = [
    "empty.png",
    "empty.exr",
    "empty.hdr",
    "text.exr",
    "garbage.png",
    "garbage.jpg",
    "garbage.hdr",
    "huge_header.png",
    "huge_header.hdr",
    "zero_size.hdr",
    "truncated.exr",
    "truncated.hdr",
    "truncated.png",
    "truncated.jpg",
    "truncated.tif",
    "folder.png",
]


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("corpus")
    broken_images(root / "img")
    broken_gltfs(root / "gltf")
    broken_objs(root / "obj")
    broken_configs(root / "cfg")
    nonfinite_gltf(root / "gltf")
    return root


@pytest.fixture
def work(tmp_path, corpus):
    """A private copy of the corpus (so a run that changed a file is caught, not shared)."""
    shutil.copytree(corpus, tmp_path / "c", symlinks=True)
    return tmp_path / "c"


@pytest.mark.parametrize("name", IMAGES)
def test_convert_refuses_a_broken_image(work, name):
    src = work / "img" / name
    assert_refused(["convert", src, "-o", work / "out_{face}.exr"], work)


@pytest.mark.parametrize("name", IMAGES)
def test_bake_normals_refuses_a_broken_height_map(work, name):
    src = work / "img" / name
    assert_refused(["bake-normals", src, "-o", work / "n.png"], work)


@pytest.mark.parametrize("name", IMAGES)
def test_preview_cube_refuses_a_broken_cube(work, name):
    src = work / "img" / name
    assert_refused(["preview", "cube", src, "-o", work / "sheet.png"], work)


@pytest.mark.parametrize(
    "name",
    [
        "not_json.gltf",
        "list.gltf",
        "empty_object.gltf",
        "scene_out_of_range.gltf",
        "node_mesh_out_of_range.gltf",
        "accessor_out_of_range.gltf",
        "count_beyond_buffer.gltf",
        "indices_out_of_range.gltf",
        "model/bad_data_uri.gltf",
        "model/escaping_uri.gltf",
        "model/absolute_uri.gltf",
        "tangent_vec3.gltf",
        "string_count.gltf",
        "negative_offset.gltf",
        "bad_magic.glb",
        "short.glb",
        "chunk_too_long.glb",
        "nan_position.gltf",
    ],
)
@pytest.mark.parametrize("command", ["tangents", "preview-tangents", "check"])
def test_mesh_commands_refuse_a_broken_gltf(work, name, command):
    src = work / "gltf" / name
    args = {
        "tangents": ["tangents", src, "-o", work / "out.glb"],
        "preview-tangents": ["preview", "tangents", src, "-o", work / "sheet.png"],
        "check": ["check", src, "--no-config"],
    }[command]
    if command == "tangents" and name == "tangent_vec3.gltf":
        # tangents recomputes TANGENT: a malformed one is replaced, never read
        assert_ok_or_refused(args, work)
        return
    assert_refused(args, work)


def test_no_uri_is_read_from_outside_the_model_folder(work):
    for name in ("escaping_uri.gltf", "absolute_uri.gltf"):
        assert_refused(
            ["tangents", work / "gltf" / "model" / name, "-o", work / "out.glb"],
            work,
            needle="folder",
        )


@pytest.mark.parametrize(
    "name",
    [
        "index_zero.obj",
        "index_out_of_range.obj",
        "nan_vertex.obj",
        "inf_vertex.obj",
        "no_faces.obj",
        "empty.obj",
        "binary.obj",
    ],
)
def test_tangents_refuses_a_broken_obj(work, name):
    assert_refused(["tangents", work / "obj" / name, "-o", work / "out.glb"], work)


@pytest.mark.parametrize(
    "name",
    [
        "not_toml.toml",
        "assets_number.toml",
        "assets_not_tables.toml",
        "threshold_string.toml",
        "threshold_nan.toml",
        "unknown_rule.toml",
        "sizes_negative.toml",
    ],
)
def test_check_refuses_a_broken_configuration(work, name):
    write_image(work / "pano.exr", sky())
    assert_refused(["check", work / "pano.exr", "--config", work / "cfg" / name], work, codes=(2,))


SEEDS = {}


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    return {k: p.read_bytes() for k, p in valid_images(tmp_path_factory.mktemp("seeds")).items()}


@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(ext=st.sampled_from(["exr", "hdr", "png", "jpg", "tif"]), seed=st.integers(0, 10_000))
def test_mutated_images_convert_or_fail_cleanly(tmp_path, seeds, ext, seed):
    folder = tmp_path / f"m{ext}{seed}"
    folder.mkdir()
    src = folder / f"in.{ext}"
    src.write_bytes(mutate(seeds[ext], seed))
    assert_ok_or_refused(["convert", src, "-o", folder / "out_{face}.exr", "--size", "8"], folder)


@settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(seed=st.integers(0, 10_000))
def test_mutated_gltf_json_gives_tangents_or_fails_cleanly(tmp_path, seed):
    import json

    from _corpus import triangle_gltf

    folder = tmp_path / f"g{seed}"
    folder.mkdir()
    text = json.dumps(triangle_gltf()).encode()
    src = folder / "in.gltf"
    src.write_bytes(mutate(text, seed))
    assert_ok_or_refused(["tangents", src, "-o", folder / "out.glb"], folder)
