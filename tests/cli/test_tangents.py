"""``envtool tangents`` on whole glTF scenes: everything kept, TANGENT for normal maps."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from _gltf_scene import asset_scene, generated_scene
from _paths import ASSETS
from click.testing import CliRunner
from gltf_validator import validator_report

from envtool.cli.main import cli
from envtool.core.tangents.mikktspace import vertex_tangents
from envtool.io.gltf import accessor_raw, accessor_values, read_document

MESHES = ASSETS / "meshes"
MIRROR_TEST = MESHES / "NormalTangentMirrorTest" / "NormalTangentMirrorTest.gltf"
SUZANNE = MESHES / "Suzanne_gltf" / "Suzanne.gltf"
KEPT = ("scenes", "nodes", "materials", "textures", "samplers", "cameras", "skins", "animations")


def need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"asset missing: {path}")
    return path


def run(*args):
    return CliRunner().invoke(cli, ["tangents", *map(str, args)], catch_exceptions=False)


def validator_errors(path: Path) -> int:
    return validator_report(path)["issues"]["numErrors"]


def corner_values(document, prim: dict) -> dict:
    faces = (
        accessor_raw(document, prim["indices"]).reshape(-1)
        if "indices" in prim
        else np.arange(accessor_raw(document, prim["attributes"]["POSITION"]).shape[0])
    )
    return {name: accessor_raw(document, i)[faces] for name, i in prim["attributes"].items()}


def image_bytes(document, index: int) -> bytes:
    image = document.json["images"][index]
    if "bufferView" in image:
        from envtool.io.gltf.document import view_bytes

        return view_bytes(document, image["bufferView"])
    return document.image_files[index].read_bytes()


def assert_scene_kept(src: Path, out: Path) -> tuple:
    a, b = read_document(src), read_document(out)
    for name in KEPT:
        assert a.json.get(name) == b.json.get(name), name
    for key in ("asset", "extensionsUsed", "extensionsRequired", "extras"):
        assert a.json.get(key) == b.json.get(key), key
    assert len(a.json["images"]) == len(b.json["images"])
    for i, image in enumerate(a.json["images"]):
        assert image_bytes(a, i) == image_bytes(b, i)
        assert b.json["images"][i].get("name") == image.get("name")
    assert len(a.json["meshes"]) == len(b.json["meshes"])
    for mesh_a, mesh_b in zip(a.json["meshes"], b.json["meshes"], strict=True):
        assert mesh_a.get("name") == mesh_b.get("name")
        for pa, pb in zip(mesh_a["primitives"], mesh_b["primitives"], strict=True):
            assert pa.get("material") == pb.get("material") and pa.get("mode") == pb.get("mode")
            before, after = corner_values(a, pa), corner_values(b, pb)
            for name, values in before.items():
                if name != "TANGENT":  # every other attribute, at every corner, as stored
                    np.testing.assert_array_equal(after[name], values, err_msg=name)
                    assert after[name].dtype == values.dtype
    return a, b


@pytest.mark.parametrize("ext", [".glb", ".gltf"])
def test_generated_scene_comes_back_whole(tmp_path, ext):
    src = generated_scene(tmp_path)
    (tmp_path / "out").mkdir()
    out = tmp_path / "out" / f"scene{ext}"
    result = run(src, "-o", out, "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["primitives_with_tangents"] == 1
    assert [p["status"] for p in report["primitives"]] == ["recomputed", "untouched"]
    a, b = assert_scene_kept(src, out)
    # the plain mesh (no normal texture) gets no TANGENT and keeps its accessors' data
    assert "TANGENT" not in b.json["meshes"][1]["primitives"][0]["attributes"]
    # the mapped mesh: per corner, MikkTSpace of the input arrays
    prim_a = a.json["meshes"][0]["primitives"][0]
    faces = accessor_raw(a, prim_a["indices"]).reshape(-1, 3).astype(np.int64)
    p, n, uv = (
        accessor_values(a, prim_a["attributes"][k]) for k in ("POSITION", "NORMAL", "TEXCOORD_0")
    )
    expected = vertex_tangents(p, n, np.stack([uv[:, 0], 1 - uv[:, 1]], 1), faces).tangents
    got = corner_values(b, b.json["meshes"][0]["primitives"][0])["TANGENT"]
    np.testing.assert_allclose(got[:, :3], expected[:, :3], atol=1e-6)
    np.testing.assert_array_equal(got[:, 3], expected[:, 3])
    assert (expected[:, 3] < 0).any() and (expected[:, 3] > 0).any()  # the mirror is there
    # split only where the frame differs: one vertex per (vertex, tangent) pair
    pairs = {
        (int(v), tuple(t))
        for v, t in zip(faces.reshape(-1), got.astype(np.float32).tolist(), strict=True)
    }
    assert report["primitives"][0]["vertices_out"] == len(pairs)
    assert validator_errors(out) == 0


@pytest.mark.shared_assets
def test_asset_scene_matches_blenders_tangents(tmp_path):
    src = asset_scene(need(MIRROR_TEST), need(SUZANNE), tmp_path / "scene.gltf")
    for ext in (".glb", ".gltf"):
        (tmp_path / ext[1:]).mkdir()
        out = tmp_path / ext[1:] / f"out{ext}"
        result = run(src, "-o", out, "--json")
        assert result.exit_code == 0, result.output
        report = json.loads(result.output)
        a, b = assert_scene_kept(src, out)
        assert "TANGENT" not in b.json["meshes"][1]["primitives"][0]["attributes"]  # Suzanne
        theirs = corner_values(a, a.json["meshes"][0]["primitives"][0])["TANGENT"]
        ours = corner_values(b, b.json["meshes"][0]["primitives"][0])["TANGENT"]
        cos = np.einsum("ij,ij->i", theirs[:, :3], ours[:, :3])
        close = (np.degrees(np.arccos(np.clip(cos, -1, 1))) < 0.1) & (theirs[:, 3] == ours[:, 3])
        assert close.mean() >= 0.99
        assert report["primitives"][0]["changed_corners"] <= 0.01 * len(cos)
        assert validator_errors(out) == 0
    with_all = tmp_path / "all.glb"
    assert run(src, "-o", with_all, "--all").exit_code == 0
    assert "TANGENT" in read_document(with_all).json["meshes"][1]["primitives"][0]["attributes"]


def test_keep_existing_leaves_tangents_and_all_adds_them(tmp_path):
    src = generated_scene(tmp_path)
    out = tmp_path / "kept.glb"
    result = run(src, "-o", out, "--keep-existing", "--json")
    report = json.loads(result.output)
    assert [p["status"] for p in report["primitives"]] == ["kept", "untouched"]
    a, b = read_document(src), read_document(out)
    np.testing.assert_array_equal(
        corner_values(a, a.json["meshes"][0]["primitives"][0])["TANGENT"],
        corner_values(b, b.json["meshes"][0]["primitives"][0])["TANGENT"],
    )
    out = tmp_path / "all.glb"
    report = json.loads(run(src, "-o", out, "--all", "--json").output)
    assert [p["status"] for p in report["primitives"]] == ["recomputed", "added"]
    assert validator_errors(out) == 0


def test_output_is_byte_identical_and_input_unchanged(tmp_path):
    src = generated_scene(tmp_path)
    before = src.read_bytes()
    a, b = tmp_path / "a.glb", tmp_path / "b.glb"
    assert run(src, "-o", a).exit_code == 0
    assert run(src, "-o", b).exit_code == 0
    assert a.read_bytes() == b.read_bytes()
    assert src.read_bytes() == before


def test_obj_with_mtl_normal_map_becomes_normal_texture(tmp_path):
    from _gltf_scene import png_bytes

    (tmp_path / "n.png").write_bytes(png_bytes(np.tile([128, 128, 255], (2, 2, 1))))
    (tmp_path / "m.mtl").write_text(
        "newmtl mapped\nKd 0.5 0.5 0.5\nmap_Bump -bm 0.5 n.png\nnewmtl plain\nKd 1 0 0\n"
    )
    (tmp_path / "q.obj").write_text(
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
        "usemtl mapped\nf 1/1/1 2/2/1 3/3/1 4/4/1\n"  # a quad
        "usemtl plain\nf 2/1/1 5/2/1 6/3/1 3/4/1 -4/4/1\n"  # a pentagon, a relative index
    )
    out = tmp_path / "q.glb"
    result = run(tmp_path / "q.obj", "-o", out, "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert [p["status"] for p in report["primitives"]] == ["added", "untouched"]
    assert [p["triangles"] for p in report["primitives"]][0] == 2
    doc = read_document(out)
    assert doc.json["materials"][0]["normalTexture"] == {"index": 0, "scale": 0.5}
    assert "normalTexture" not in doc.json["materials"][1]
    tangent = corner_values(doc, doc.json["meshes"][0]["primitives"][0])["TANGENT"]
    np.testing.assert_allclose(tangent, np.tile([1, 0, 0, 1], (6, 1)), atol=1e-6)  # u along +x
    plain = doc.json["meshes"][0]["primitives"][1]
    assert accessor_raw(doc, plain["indices"]).size == 9  # a pentagon is 3 triangles
    assert validator_errors(out) == 0


@pytest.mark.parametrize(
    ("face", "message"),
    [("f 1/1 2/2 0/3", "index 0"), ("f 1/1 2/2 9/3", "does not exist"), ("f 1/1 2/2", "3 corners")],
)
def test_obj_bad_indices_are_refused(tmp_path, face, message):
    src = tmp_path / "bad.obj"
    src.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n" + face + "\n")
    out = tmp_path / "bad.glb"
    result = run(src, "-o", out)
    assert result.exit_code == 1 and message in result.output and "bad.obj" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not out.exists()


def test_obj_in_latin1_and_utf16(tmp_path):
    text = "# caf\u00e9\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n"
    for encoding in ("latin-1", "utf-16"):
        src = tmp_path / f"{encoding}.obj"
        src.write_bytes(text.encode(encoding))
        result = run(src, "-o", tmp_path / f"{encoding}.glb", "--json")
        assert result.exit_code == 0, result.output
        assert json.loads(result.output)["primitives_with_tangents"] == 1


def test_twenty_thousand_copies_of_one_triangle(tmp_path):
    n = 20000
    lines = ["v 0 0 0", "v 1 0 0", "v 0 1 0", "vt 0 0", "vt 1 0", "vt 0 1", "vn 0 0 1"]
    lines += ["f 1/1/1 2/2/1 3/3/1"] * n
    src = tmp_path / "copies.obj"
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "copies.glb"
    result = run(src, "-o", out, "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["triangles"] == n and report["vertices_out"] == 3
    doc = read_document(out)
    tangent = corner_values(doc, doc.json["meshes"][0]["primitives"][0])["TANGENT"]
    np.testing.assert_allclose(tangent, np.tile([1, 0, 0, 1], (3 * n, 1)), atol=1e-6)


def test_no_uvs_needs_unwrap(tmp_path):
    import trimesh

    src = tmp_path / "ball.off"
    trimesh.creation.icosphere(2).export(src)
    out = tmp_path / "ball.glb"
    result = run(src, "-o", out)
    assert result.exit_code == 1
    assert "--unwrap" in result.output and "ball.off" in result.output
    assert not out.exists()
    result = run(src, "-o", out, "--unwrap", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["primitives_with_tangents"] == 1
    assert validator_errors(out) == 0


def test_nonfinite_geometry_refused_or_fixed(tmp_path):
    src = tmp_path / "nan.obj"
    src.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv nan 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "vn 0 0 1\nvn nan nan nan\nf 1/1/1 2/2/1 3/3/2\nf 1/1/1 3/3/2 4/4/1\n"
    )
    out = tmp_path / "nan.glb"
    result = run(src, "-o", out)
    assert result.exit_code == 1 and "non-finite" in result.output and not out.exists()
    result = run(src, "-o", out, "--fix-nonfinite", "--json")
    assert result.exit_code == 0, result.output
    assert b"NaN" not in out.read_bytes()[:4000]
    doc = read_document(out)
    for values in corner_values(doc, doc.json["meshes"][0]["primitives"][0]).values():
        assert np.isfinite(values.astype(np.float64)).all()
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
    src = generated_scene(tmp_path)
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
        ("empty.obj", lambda src: b"", "no faces"),
        ("empty.glb", lambda src: b"", "not valid glTF JSON"),
        ("cut.glb", lambda src: src[: len(src) // 3], "truncated"),
        ("list.gltf", lambda src: b"[1, 2]", "not an object"),
        ("junk.ply", lambda src: b"ply\nformat nonsense\n", "valid PLY"),
    ],
)
def test_bad_files_give_one_line_and_no_output(tmp_path, name, make, message):
    good = tmp_path / "good.glb"
    assert run(generated_scene(tmp_path), "-o", good).exit_code == 0
    src = tmp_path / name
    src.write_bytes(make(good.read_bytes()))
    out = tmp_path / "out.glb"
    result = run(src, "-o", out)
    assert result.exit_code == 1, result.output
    assert message in result.output and name in result.output
    assert len(result.output.strip().splitlines()) == 1 and "Traceback" not in result.output
    assert not out.exists()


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
    from envtool.io.gltf import read_triangles

    (prim,) = read_triangles(out)
    corners = prim.faces.reshape(-1)
    np.testing.assert_allclose(
        prim.attributes["TANGENT"][corners], np.tile([1, 0, 0, 1], (len(corners), 1)), atol=1e-6
    )
    np.testing.assert_allclose(
        np.unique(np.round(prim.attributes["POSITION"][:, 0] - 1e5, 6)),
        np.arange(4) * 1e-3,
        atol=1e-7,
    )


def test_api_returns_the_json_report(tmp_path):
    import envtool
    from envtool.pipelines.report import to_json

    src = generated_scene(tmp_path)
    report = envtool.tangents(src, tmp_path / "api.glb")
    cli_out = json.loads(run(src, "-o", tmp_path / "api.glb", "--json").output)
    assert json.loads(to_json(report)) == cli_out
    shutil.rmtree(tmp_path / "out", ignore_errors=True)


def test_file_names_that_are_not_utf8(tmp_path):
    import os

    src = tmp_path / os.fsdecode(b"bad\xff.obj")
    try:
        src.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    except (OSError, UnicodeEncodeError):
        pytest.skip("the file system refuses non-UTF-8 names")
    out = tmp_path / os.fsdecode(b"out\xfe.glb")
    result = run(src, "-o", out)
    assert result.exit_code == 0, result.output
    assert "out\\xfe.glb" in result.output  # shown escaped, on one line
    plain = tmp_path / "plain.glb"  # node's validator takes UTF-8 names only
    shutil.copy(out, plain)
    assert validator_errors(plain) == 0
