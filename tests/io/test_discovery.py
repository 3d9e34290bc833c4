"""Finding assets (envtool.io.discovery), their kinds, the configuration (envtool.io.check_config),
and checking one asset (envtool.pipelines.check_assets)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from _make import normal_map, smooth_cube, smooth_latlong

from envtool.core.check.kinds import detect_image_kind
from envtool.errors import ParameterError
from envtool.io import check_config, discovery, headers
from envtool.io.cubes import write_cube
from envtool.io.images import write_image
from envtool.pipelines.check_assets import check_asset


@pytest.fixture
def tree(tmp_path):
    root = tmp_path / "proj"
    (root / "sky").mkdir(parents=True)
    write_cube(root / "sky" / "{face}.exr", smooth_cube(8))
    (root / "tex").mkdir()
    write_image(root / "tex" / "rock_n.png", normal_map(), colorspace="data")
    write_image(root / "tex" / "pano.exr", smooth_latlong(8))
    write_image(root / "tex" / "albedo.png", np.full((8, 8, 3), 0.3, np.float32))
    (root / "tex" / "scene.usda").write_text("#usda 1.0\n")
    (root / "LICENSE.txt").write_text("CC0\n")
    (root / "model.bin").write_bytes(b"\0" * 16)
    (root / ".git").mkdir()
    (root / ".git" / "x.png").write_bytes(b"")
    return root


def test_find_assets_walks_skips_and_orders(tree):
    tasks = discovery.find_assets([str(tree)])
    shown = [
        (Path(t.display).relative_to(tree).as_posix(), t.kind, bool(t.skip_reason)) for t in tasks
    ]
    assert shown == [
        ("LICENSE.txt", None, True),
        ("model.bin", None, True),
        ("sky", "cube", False),  # six face files: one cube, not six images
        ("tex/albedo.png", None, False),
        ("tex/pano.exr", None, False),
        ("tex/rock_n.png", None, False),
        ("tex/scene.usda", None, True),
    ]
    reasons = {Path(t.display).name: t.skip_reason for t in tasks if t.skip_reason}
    assert "glTF" in reasons["model.bin"] and "licence" in reasons["LICENSE.txt"]
    assert "USD" in reasons["scene.usda"]
    assert all(os.path.isabs(t.path) for t in tasks)


def test_globs_files_and_duplicates(tree, monkeypatch):
    monkeypatch.chdir(tree)
    tasks = discovery.find_assets(["tex/*.png", "tex/rock_n.png", "**/*.exr"])
    assert [t.display for t in tasks] == [
        "sky/nx.exr",
        "sky/ny.exr",
        "sky/nz.exr",
        "sky/px.exr",
        "sky/py.exr",
        "sky/pz.exr",
        "tex/albedo.png",
        "tex/pano.exr",
        "tex/rock_n.png",
    ]
    with pytest.raises(ParameterError, match="matches no file"):
        discovery.find_assets(["*.tga"])
    with pytest.raises(ParameterError, match="no such file"):
        discovery.find_assets(["missing.png"])


def test_kinds_from_content(tree):
    reports = {Path(r.path).name: r for r in map(check_asset, discovery.find_assets([tree]))}
    assert reports["sky"].kind == "cube" and reports["sky"].status == "passed"
    assert reports["pano.exr"].kind == "latlong" and reports["pano.exr"].status == "passed"
    assert reports["rock_n.png"].kind == "normal" and reports["rock_n.png"].status == "passed"
    assert (
        reports["albedo.png"].status == "skipped"
        and "no cube layout" in reports["albedo.png"].message
    )
    assert reports["model.bin"].status == "skipped"


def test_detect_kind_extremes():
    one = np.zeros((1, 1, 3), np.float32)
    assert detect_image_kind(one, is_float=False)[0] is None
    cross = np.zeros((6, 8, 3), np.float32)
    assert detect_image_kind(cross, is_float=True) == ("cube", "hcross")
    nm = normal_map().astype(np.float32)
    assert detect_image_kind(nm, is_float=False)[0] == "normal"
    assert detect_image_kind(nm, is_float=True)[0] is None  # float: no normal map


def test_colour_tags(tmp_path):
    data = tmp_path / "data.png"
    write_image(data, normal_map(), colorspace="data")
    assert headers.colour_tags(data) == []
    colour = tmp_path / "colour.png"
    write_image(colour, normal_map(), colorspace="srgb")
    tags = headers.colour_tags(colour)
    assert tags and set(tags) <= {"sRGB", "gAMA", "iCCP", "cHRM"}
    # a PNG with an sRGB chunk inserted by hand before IDAT
    import struct
    import zlib

    raw = data.read_bytes()
    chunk = b"sRGB" + b"\x00"
    srgb = struct.pack(">I", 1) + chunk + struct.pack(">I", zlib.crc32(chunk))
    ihdr_end = 8 + 8 + 13 + 4
    tagged = tmp_path / "tagged.png"
    tagged.write_bytes(raw[:ihdr_end] + srgb + raw[ihdr_end:])
    assert headers.colour_tags(tagged) == ["sRGB"]
    report = check_asset(discovery.find_assets([tagged])[0])
    rule = {r.rule: r for r in report.results}["normal.colour_tag"]
    assert not rule.passed and report.status == "failed"


def write_config(folder: Path, text: str, name="pyproject.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def test_config_found_upward_and_applied(tree, monkeypatch):
    write_config(
        tree,
        """
[project]
name = "x"
[tool.envtool.check]
normal_convention = "directx"
skip_rules = ["latlong.poles"]
exclude = ["LICENSE.txt"]
[tool.envtool.check.thresholds]
"cube.seams" = 2.5
[[tool.envtool.check.assets]]
pattern = "tex/albedo.png"
kind = "latlong"
[[tool.envtool.check.assets]]
pattern = "*_n.png"
normal_convention = "opengl"
""",
    )
    monkeypatch.chdir(tree / "tex")
    found = check_config.find_config()
    assert found == tree / "pyproject.toml"
    config = check_config.load_config(found)
    tasks = {Path(t.path).name: t for t in discovery.find_assets([str(tree)], config)}
    assert "LICENSE.txt" not in tasks
    assert tasks["albedo.png"].kind == "latlong"
    assert tasks["rock_n.png"].settings["normal_convention"] == "opengl"
    assert tasks["pano.exr"].settings["normal_convention"] == "directx"
    assert tasks["sky"].settings["thresholds"] == {"cube.seams": 2.5}
    pano = check_asset(tasks["pano.exr"])
    assert "latlong.poles" not in {r.rule for r in pano.results}
    albedo = check_asset(tasks["albedo.png"])
    assert albedo.kind == "latlong" and albedo.status == "failed"  # 8x8 is not 2:1


def test_envtool_toml_wins_and_directx_expected(tree, monkeypatch):
    write_config(tree, "[tool.envtool.check]\nnormal_convention = 'opengl'\n")
    write_config(tree, "[check]\nnormal_convention = 'directx'\n", "envtool.toml")
    monkeypatch.chdir(tree)
    config = check_config.load_config(check_config.find_config())
    task = [t for t in discovery.find_assets(["tex/rock_n.png"], config)][0]
    report = check_asset(task)
    conv = {r.rule: r for r in report.results}["normal.convention"]
    assert not conv.passed and "looks opengl" in conv.message


def test_no_config_is_defaults(tmp_path):
    assert (
        check_config.find_config(tmp_path) is None or check_config.find_config(tmp_path).is_file()
    )
    config = check_config.load_config(None)
    assert config.settings_for(str(tmp_path / "a.png"))[1]["normal_convention"] == "opengl"


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[tool.envtool.check]\nspeed = 3\n", "unknown key 'speed'"),
        ("[tool.envtool.check]\nnormal_convention = 'vulkan'\n", "normal_convention"),
        ("[tool.envtool.check]\nskip_rules = ['cube.colour']\n", "cube.colour"),
        ("[tool.envtool.check.thresholds]\n'cube.seams' = -1\n", "cube.seams"),
        ("[[tool.envtool.check.assets]]\npattern = 'a'\nkind = 'sphere'\n", "sphere"),
        ("[tool.envtool.check]\npower_of_two = 'yes'\n", "bool"),
        ("[tool.envtool.check\n", "cannot read"),
    ],
)
def test_bad_config_is_a_usage_error(tmp_path, text, needle):
    path = write_config(tmp_path, text)
    with pytest.raises(ParameterError, match=needle.replace(".", r"\.")) as err:
        check_config.load_config(path)
    assert str(path) in str(err.value)


def test_glob_to_regex():
    rx = check_config.glob_to_regex("tex/**/*.png")
    assert rx.match("tex/a.png") and rx.match("tex/x/y/a.png") and not rx.match("tex/a.exr")
    assert not check_config.glob_to_regex("*.png").match("a/b.png")


def test_unreadable_file_is_an_error_report(tmp_path):
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    report = check_asset(discovery.find_assets([bad])[0])
    assert report.status == "error" and not report.ok and report.message


def test_meshes(tmp_path):
    from _make import grid, per_vertex_tangents

    from envtool.io.meshes import write_gltf

    p, n, uv, f = grid()
    t = per_vertex_tangents(p, n, uv, f)
    write_gltf(tmp_path / "good.gltf", p, n, uv, t, f)
    obj = tmp_path / "plain.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    noattr = tmp_path / "bare.obj"
    noattr.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    reports = {Path(r.path).name: r for r in map(check_asset, discovery.find_assets([tmp_path]))}
    assert reports["good.gltf"].status == "passed"
    assert len(reports["good.gltf"].results) == 6
    plain = reports["plain.obj"]
    assert plain.status == "failed" and plain.results[0].rule == "mesh.tangent_present"
    assert reports["bare.obj"].status == "skipped"


def test_symlink_loop_and_nested_cube_folder(tmp_path):

    (tmp_path / "a" / "sky" / "extra").mkdir(parents=True)
    write_cube(tmp_path / "a" / "sky" / "{face}.exr", smooth_cube(4))
    write_image(tmp_path / "a" / "sky" / "extra" / "pano.exr", np.ones((4, 8, 3), np.float32))
    os.symlink(tmp_path / "a", tmp_path / "a" / "sky" / "extra" / "loop")
    shown = [
        Path(t.display).relative_to(tmp_path).as_posix() for t in discovery.find_assets([tmp_path])
    ]
    assert shown == ["a/sky", "a/sky/extra/pano.exr"]


def test_literal_path_with_glob_characters(tmp_path):
    odd = tmp_path / "sky[1].exr"
    write_image(odd, np.ones((4, 8, 3), np.float32))
    assert [t.path for t in discovery.find_assets([str(odd)])] == [str(odd)]
