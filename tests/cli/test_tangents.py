"""Tests of ``envtool tangents`` through click's CliRunner."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from _paths import TESTS as _TESTS
from click.testing import CliRunner
from gltf_validator import validator_report

from envtool.cli.main import cli
from envtool.io.meshes import read_gltf

TESTS = _TESTS
MESHES = TESTS.parents[0] / ".." / "shared" / "assets" / "meshes"
MIRROR_TEST = MESHES / "NormalTangentMirrorTest" / "NormalTangentMirrorTest.gltf"


def need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"asset missing: {path}")
    return path


def run(*args):
    return CliRunner().invoke(cli, ["tangents", *map(str, args)], catch_exceptions=False)


def validator_errors(path: Path) -> int:
    return validator_report(path)["issues"]["numErrors"]


def test_mirror_test_asset_reproduces_blenders_tangents(tmp_path):
    src = need(MIRROR_TEST)
    out = tmp_path / "out.glb"
    result = run(src, "-o", out, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["triangles"] == 5240 and summary["corners"] == 15720
    assert summary["vertices_in"] == 2770
    assert summary["vertices_out"] == 2770  # Blender split exactly where MikkTSpace does
    assert summary["mirrored_triangles"] > 0 and summary["degenerate_triangles"] == 0
    assert summary["max_abs_tangent_dot_normal"] < 1e-6
    assert validator_errors(out) == 0
    # per corner: the written TANGENT against the one Blender's exporter wrote
    (theirs,) = read_gltf(src)
    (ours,) = read_gltf(out)
    t_theirs = theirs.attributes["TANGENT"][theirs.faces.reshape(-1)]
    t_ours = ours.attributes["TANGENT"][ours.faces.reshape(-1)]
    cos = np.einsum("ij,ij->i", t_theirs[:, :3], t_ours[:, :3])
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 0.05
    np.testing.assert_array_equal(t_ours[:, 3], t_theirs[:, 3])
    np.testing.assert_allclose(
        ours.attributes["TEXCOORD_0"][ours.faces],
        theirs.attributes["TEXCOORD_0"][theirs.faces],
        atol=1e-7,
    )


def test_output_is_byte_identical_and_input_unchanged(tmp_path):
    src = need(MESHES / "spot" / "spot_triangulated.obj")
    before = src.read_bytes()
    a, b = tmp_path / "a.gltf", tmp_path / "b.gltf"
    assert run(src, "-o", a).exit_code == 0
    assert run(src, "-o", b).exit_code == 0
    assert a.read_bytes() == b.read_bytes()
    assert src.read_bytes() == before
    assert validator_errors(a) == 0


def test_report_lines(tmp_path):
    src = need(MESHES / "icosphere" / "icosphere3_smart_uv.obj")
    result = run(src, "-o", tmp_path / "ico.glb", "--report", "--method", "lengyel")
    assert result.exit_code == 0
    text = result.output
    for figure in (
        "corners",
        "vertices in",
        "vertices out",
        "degenerate triangles",
        "zero uv area triangles",
        "mirrored triangles",
        "max abs tangent dot normal",
    ):
        assert figure in text
    assert "lengyel" in text


def test_no_uvs_needs_unwrap(tmp_path):
    import trimesh

    src = tmp_path / "ball.off"
    trimesh.creation.icosphere(2).export(src)
    out = tmp_path / "ball.glb"
    result = run(src, "-o", out)
    assert result.exit_code == 1
    assert "--unwrap" in result.output and "ball.off" in result.output
    assert "Traceback" not in result.output
    assert not out.exists()
    result = run(src, "-o", out, "--unwrap", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["uvs"] == "xatlas" and summary["normals"] == "computed"
    assert validator_errors(out) == 0


def test_degenerate_and_nan_mesh_is_written_without_nan(tmp_path):
    src = tmp_path / "bad.obj"
    src.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "vn 0 0 1\nvn nan nan nan\n"
        "f 1/1/1 2/2/1 3/3/2\nf 1/1/1 3/3/2 4/4/1\nf 1/1/1 1/1/1 2/2/1\n"
    )
    out = tmp_path / "bad.glb"
    result = run(src, "-o", out, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["degenerate_triangles"] == 1
    assert summary["repaired_normals"] >= 1
    assert summary["problems"]
    (prim,) = read_gltf(out)
    for values in prim.attributes.values():
        assert np.isfinite(values).all()
    assert validator_errors(out) == 0


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["-o", "{tmp}/x.obj"], 2, ".glb or .gltf"),
        (["-o", "{src}"], 2, "input"),
        (["--method", "fast", "-o", "{tmp}/x.glb"], 2, "fast"),
    ],
)
def test_usage_errors(tmp_path, args, code, message):
    src = tmp_path / "in.gltf"
    shutil.copy(need(MIRROR_TEST), src)
    shutil.copy(MIRROR_TEST.with_suffix(".bin"), tmp_path)
    before = src.read_bytes()
    args = [a.format(tmp=tmp_path, src=src) for a in args]
    result = run(src, *args)
    assert result.exit_code == code
    assert message in result.output
    assert src.read_bytes() == before


def test_missing_input(tmp_path):
    result = run(tmp_path / "nothing.obj", "-o", tmp_path / "x.glb")
    assert result.exit_code == 1
    assert "nothing.obj" in result.output and "no such file" in result.output


@pytest.mark.parametrize(
    ("name", "make", "message"),
    [
        ("empty.obj", lambda src: b"", "no vertices"),
        ("empty.glb", lambda src: b"", "not a valid glTF"),
        ("cut.glb", lambda src: src[: len(src) // 3], "past the end"),
        ("junk.ply", lambda src: b"ply\nformat nonsense\n", "valid PLY"),
    ],
)
def test_bad_files_give_one_line_and_no_output(tmp_path, name, make, message):
    good = tmp_path / "good.glb"
    assert run(need(MIRROR_TEST), "-o", good).exit_code == 0
    src = tmp_path / name
    src.write_bytes(make(good.read_bytes()))
    out = tmp_path / "out.glb"
    result = run(src, "-o", out)
    assert result.exit_code == 1
    assert message in result.output and name in result.output
    assert len(result.output.strip().splitlines()) == 1 and "Traceback" not in result.output
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["good.glb", name])


@pytest.mark.parametrize("method", ["mikktspace", "lengyel"])
def test_far_millimetre_mesh_end_to_end(tmp_path, method):
    # a 3 mm square strip 1e5 m from the origin, u along +x: T = +x, w = +1
    xs = np.arange(4) * 1e-3 + 1e5
    lines = [f"v {x:.4f} {y:.4f} -100000.0000" for y in (2e5, 2e5 + 1e-3) for x in xs]
    lines += [f"vt {u} {v}" for v in (0, 1) for u in range(4)]
    lines += ["vn 0 0 1"]
    for i in range(3):
        a, b, c, d = i + 1, i + 2, i + 6, i + 5
        lines.append(f"f {a}/{a}/1 {b}/{b}/1 {c}/{c}/1")
        lines.append(f"f {a}/{a}/1 {c}/{c}/1 {d}/{d}/1")
    src = tmp_path / "far.obj"
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "far.glb"
    result = run(src, "-o", out, "--method", method, "--json")
    assert result.exit_code == 0, result.output
    (prim,) = read_gltf(out)
    corners = prim.faces.reshape(-1)
    np.testing.assert_allclose(
        prim.attributes["TANGENT"][corners], np.tile([1, 0, 0, 1], (len(corners), 1)), atol=1e-6
    )
    # millimetres survive: the written positions (node translation applied) are exact
    np.testing.assert_allclose(
        np.unique(np.round(prim.attributes["POSITION"][:, 0] - 1e5, 6)),
        np.arange(4) * 1e-3,
        atol=1e-7,
    )
    assert validator_errors(out) == 0
