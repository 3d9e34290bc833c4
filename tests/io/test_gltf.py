"""envtool.io.gltf: real-world encodings in, every refusal one line, and the tangents edits."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest
from _gltf_scene import png_bytes
from gltf_validator import validator_report

import envtool
from envtool.errors import MeshIOError
from envtool.io.gltf import (
    GltfDocument,
    accessor_raw,
    accessor_values,
    add_accessor,
    read_document,
    read_triangles,
    write_document,
)

# a unit quad in the z = 0 plane, glTF UVs (u = x, v = 1 - y: v down), normals +z
QUAD_P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
QUAD_UV = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
QUAD_N = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
QUAD_F = np.array([0, 1, 2, 0, 2, 3], np.uint16)
PNG = png_bytes(np.tile([128, 128, 255], (2, 2, 1)))


def quad_document(folder: Path, *, material: dict | None = None, **prim_extra) -> GltfDocument:
    document = GltfDocument(json={"asset": {"version": "2.0"}}, buffers=[], path=folder / "made")
    attributes = {
        "POSITION": add_accessor(document, QUAD_P, target=34962, bounds=True),
        "NORMAL": add_accessor(document, QUAD_N, target=34962),
        "TEXCOORD_0": add_accessor(document, QUAD_UV, target=34962),
    }
    prim = {"attributes": attributes, "indices": add_accessor(document, QUAD_F, target=34963)}
    prim.update(prim_extra)
    document.json.update(
        {
            "meshes": [{"primitives": [prim]}],
            "nodes": [{"mesh": 0}],
            "scenes": [{"nodes": [0]}],
            "materials": [material or {"normalTexture": {"index": 0}}],
            "textures": [{"source": 0}],
            "images": [{"uri": "data:image/png;base64," + base64.b64encode(PNG).decode()}],
        }
    )
    prim["material"] = 0
    return document


def corner_tangents(path: Path, mesh: int = 0) -> np.ndarray:
    document = read_document(path)
    prim = document.json["meshes"][mesh]["primitives"][0]
    idx = accessor_raw(document, prim["indices"]).reshape(-1)
    return accessor_values(document, prim["attributes"]["TANGENT"])[idx]


def write(document: GltfDocument, path: Path) -> Path:
    write_document(document, path)
    return path


def test_interleaved_sparse_and_quantized_attributes(tmp_path):
    # POSITION and NORMAL interleaved in one view (byteStride 24); UVs as normalised
    # uint16 (KHR_mesh_quantization) with a sparse override of vertex 3
    interleaved = np.concatenate([QUAD_P, QUAD_N], axis=1).astype("<f4").tobytes()
    uv16 = np.round(QUAD_UV * 65535).astype("<u2")
    uv16_dense = uv16.copy()
    uv16_dense[3] = (7, 7)  # replaced by the sparse value below
    sparse_index = np.array([3], "<u1").tobytes() + b"\0\0\0"
    sparse_value = uv16[3].tobytes()
    blob = interleaved + uv16_dense.tobytes() + QUAD_F.astype("<u2").tobytes()
    o = len(interleaved)
    blob += sparse_index + sparse_value
    doc = {
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_mesh_quantization"],
        "extensionsRequired": ["KHR_mesh_quantization"],
        "buffers": [{"byteLength": len(blob), "uri": "quad.bin"}],
        "bufferViews": [
            {"buffer": 0, "byteLength": o, "byteStride": 24, "target": 34962},
            {"buffer": 0, "byteOffset": o, "byteLength": 16, "target": 34962},
            {"buffer": 0, "byteOffset": o + 16, "byteLength": 12, "target": 34963},
            {"buffer": 0, "byteOffset": o + 28, "byteLength": 4},
            {"buffer": 0, "byteOffset": o + 32, "byteLength": 4},
        ],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 4,
                "type": "VEC3",
                "min": [0, 0, 0],
                "max": [1, 1, 0],
            },
            {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 4, "type": "VEC3"},
            {
                "bufferView": 1,
                "componentType": 5123,
                "normalized": True,
                "count": 4,
                "type": "VEC2",
                "sparse": {
                    "count": 1,
                    "indices": {"bufferView": 3, "componentType": 5121},
                    "values": {"bufferView": 4},
                },
            },
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
        "meshes": [
            {
                "primitives": [
                    {
                        "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                        "indices": 3,
                        "material": 0,
                    }
                ]
            }
        ],
        "materials": [{"normalTexture": {"index": 0}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "n.png"}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
    }
    (tmp_path / "n.png").write_bytes(png_bytes(np.full((2, 2, 3), 128)))
    (tmp_path / "quad.bin").write_bytes(blob)
    (tmp_path / "quad.gltf").write_text(json.dumps(doc))
    document = read_document(tmp_path / "quad.gltf")
    np.testing.assert_allclose(accessor_values(document, 2), QUAD_UV, atol=1e-9)
    np.testing.assert_array_equal(accessor_values(document, 1), QUAD_N)
    out = tmp_path / "out.glb"
    report = envtool.tangents(tmp_path / "quad.gltf", out)
    assert report.as_dict()["primitives_with_tangents"] == 1
    np.testing.assert_allclose(corner_tangents(out), np.tile([1, 0, 0, 1], (6, 1)), atol=1e-6)
    result = read_document(out)
    uv = result.json["accessors"][
        result.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"]
    ]
    assert uv["componentType"] == 5123 and uv["normalized"] is True  # still quantised
    assert validator_report(out)["issues"]["numErrors"] == 0


@pytest.mark.parametrize(
    ("transform", "expected"),
    [
        ({"rotation": np.pi / 2}, [0, -1, 0]),  # u' = v_gltf = 1 - y: T = -y
        ({"scale": [-1, 1]}, [-1, 0, 0]),
        ({"offset": [0.3, 0.1]}, [1, 0, 0]),
    ],
)
def test_texture_transform_turns_the_tangent(tmp_path, transform, expected):
    material = {"normalTexture": {"index": 0, "extensions": {"KHR_texture_transform": transform}}}
    document = quad_document(tmp_path, material=material)
    document.json["extensionsUsed"] = ["KHR_texture_transform"]
    document.json.update(
        {"textures": [{"source": 0}], "images": [{"uri": "data:image/png;base64,AAAA"}]}
    )
    src = write(document, tmp_path / "q.gltf")
    out = tmp_path / "q_out.gltf"
    envtool.tangents(src, out)
    np.testing.assert_allclose(corner_tangents(out)[:, :3], np.tile(expected, (6, 1)), atol=1e-6)


def test_tangents_follow_the_uv_set_the_normal_texture_reads(tmp_path):
    document = quad_document(tmp_path, material={"normalTexture": {"index": 0, "texCoord": 1}})
    prim = document.json["meshes"][0]["primitives"][0]
    swapped = QUAD_UV[:, ::-1].copy()  # u along y (v down): T = -y, mirrored
    prim["attributes"]["TEXCOORD_1"] = add_accessor(document, swapped, target=34962)
    src = write(document, tmp_path / "q.glb")
    out = tmp_path / "q_out.glb"
    report = envtool.tangents(src, out).as_dict()
    assert report["primitives"][0]["texcoord"] == 1
    t = corner_tangents(out)
    np.testing.assert_allclose(t[:, :3], np.tile([0, -1, 0], (6, 1)), atol=1e-6)


def test_morph_targets_keep_deltas_and_get_tangent_deltas(tmp_path):
    document = quad_document(tmp_path)
    shift = np.tile(np.array([0, 0, 0.5], np.float32), (4, 1))
    shear = np.array(
        [[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 0]], np.float32
    )  # x edge tilts to 45 deg
    prim = document.json["meshes"][0]["primitives"][0]
    prim["targets"] = [
        {"POSITION": add_accessor(document, shift, target=34962, bounds=True)},
        {"POSITION": add_accessor(document, shear, target=34962, bounds=True)},
    ]
    document.json["meshes"][0]["weights"] = [0.0, 0.0]
    src = write(document, tmp_path / "m.glb")
    out = tmp_path / "m_out.glb"
    report = envtool.tangents(src, out).as_dict()
    assert report["primitives"][0]["morph_targets"] == 2
    result = read_document(out)
    prim = result.json["meshes"][0]["primitives"][0]
    np.testing.assert_allclose(accessor_values(result, prim["targets"][0]["POSITION"]), shift)
    np.testing.assert_allclose(accessor_values(result, prim["targets"][0]["TANGENT"]), 0, atol=1e-6)
    # sheared: the u edge (1, 1, 0)/sqrt 2 projected on the unchanged +z normal plane
    delta = accessor_values(result, prim["targets"][1]["TANGENT"])
    np.testing.assert_allclose(delta + [1, 0, 0], np.tile([2**-0.5, 2**-0.5, 0], (4, 1)), atol=1e-6)
    assert validator_report(out)["issues"]["numErrors"] == 0


def test_non_triangle_primitives_pass_through(tmp_path):
    document = quad_document(tmp_path, mode=1)  # lines
    src = write(document, tmp_path / "l.glb")
    out = tmp_path / "l_out.glb"
    report = envtool.tangents(src, out, all_primitives=True).as_dict()
    assert report["primitives"][0]["status"] == "untouched"
    a, b = read_document(src), read_document(out)
    assert a.json["meshes"] == b.json["meshes"]
    assert [accessor_raw(a, i).tobytes() for i in range(4)] == [
        accessor_raw(b, i).tobytes() for i in range(4)
    ]


def _gltf(tmp_path, doc, name="bad.gltf") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


BASE = {"asset": {"version": "2.0"}}


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ([1, 2], "not an object"),
        ({}, "asset.version"),
        ({**BASE, "scene": 3, "scenes": [{}]}, "out of range"),
        ({**BASE, "nodes": [{"mesh": 0}]}, "out of range"),
        ({**BASE, "meshes": [{"primitives": [{"attributes": {"POSITION": 7}}]}]}, "out of range"),
        ({**BASE, "meshes": "x"}, "must be a list"),
        ({**BASE, "materials": [{"normalTexture": {"index": 2}}]}, "out of range"),
        (
            {**BASE, "buffers": [{"byteLength": 4, "uri": "../outside.bin"}]},
            "leaves the model's folder",
        ),
        ({**BASE, "buffers": [{"byteLength": 4, "uri": "/etc/hostname"}]}, "absolute"),
        (
            {**BASE, "buffers": [{"byteLength": 4, "uri": "file:///etc/hostname"}]},
            "absolute or has a scheme",
        ),
        (
            {
                **BASE,
                "buffers": [{"byteLength": 4, "uri": "data:application/octet-stream;base64,@@"}],
            },
            "malformed base64",
        ),
        ({**BASE, "buffers": [{"byteLength": 40, "uri": "data:;base64,AAAA"}]}, "truncated"),
        ({**BASE, "images": [{"uri": "../../x.png"}]}, "leaves the model's folder"),
        ({**BASE, "extensionsRequired": ["KHR_draco_mesh_compression"]}, "decompress it first"),
        ({**BASE, "extensionsUsed": ["EXT_meshopt_compression"]}, "EXT_meshopt_compression"),
    ],
)
def test_malformed_documents_give_one_line(tmp_path, doc, message):
    (tmp_path / "sub").mkdir()
    (tmp_path / "outside.bin").write_bytes(b"\0" * 4)
    path = _gltf(tmp_path / "sub", doc)
    with pytest.raises(MeshIOError) as info:
        read_document(path)
    text = str(info.value)
    assert message in text and "bad.gltf" in text and "\n" not in text
    out = tmp_path / "out.glb"
    with pytest.raises(MeshIOError):
        envtool.tangents(path, out)
    assert not out.exists()


def test_out_of_range_indices_and_short_accessors(tmp_path):
    document = quad_document(tmp_path)
    prim = document.json["meshes"][0]["primitives"][0]
    prim["indices"] = add_accessor(document, np.array([0, 1, 9], np.uint16), target=34963)
    src = write(document, tmp_path / "i.gltf")
    with pytest.raises(MeshIOError, match="does not exist"):
        envtool.tangents(src, tmp_path / "o.glb")
    with pytest.raises(MeshIOError, match="does not exist"):
        read_triangles(src)
    doc = json.loads(src.read_text())
    for i in range(3):  # POSITION, NORMAL and TEXCOORD_0 longer than their views
        doc["accessors"][i]["count"] = 400
    src.write_text(json.dumps(doc))
    with pytest.raises(MeshIOError, match="runs past the end"):
        envtool.tangents(src, tmp_path / "o.glb")


def test_vec3_tangent_is_replaced_and_reported(tmp_path):
    document = quad_document(tmp_path)
    prim = document.json["meshes"][0]["primitives"][0]
    prim["attributes"]["TANGENT"] = add_accessor(document, QUAD_N.copy(), target=34962)
    src = write(document, tmp_path / "t.glb")
    out = tmp_path / "t_out.glb"
    report = envtool.tangents(src, out).as_dict()
    assert report["primitives"][0]["status"] == "recomputed"
    assert any("not VEC4" in note for note in report["problems"])
    np.testing.assert_allclose(corner_tangents(out), np.tile([1, 0, 0, 1], (6, 1)), atol=1e-6)
    with pytest.raises(MeshIOError, match="TANGENT is VEC3; glTF requires VEC4"):
        read_triangles(src)  # what check and preview read


def test_short_attribute_is_refused(tmp_path):
    document = quad_document(tmp_path)
    prim = document.json["meshes"][0]["primitives"][0]
    prim["attributes"]["TEXCOORD_1"] = add_accessor(document, QUAD_UV[:2].copy(), target=34962)
    src = write(document, tmp_path / "s.glb")
    for call in (read_triangles, lambda path: envtool.tangents(path, tmp_path / "o.glb")):
        with pytest.raises(MeshIOError, match="TEXCOORD_1 has 2 elements but POSITION has 4"):
            call(src)


def test_glb_embeds_images_and_gltf_keeps_them_resolvable(tmp_path):
    from _gltf_scene import generated_scene

    src = generated_scene(tmp_path)
    glb = tmp_path / "o.glb"
    envtool.tangents(src, glb)
    doc = read_document(glb)
    assert all("bufferView" in image and "uri" not in image for image in doc.json["images"])
    (tmp_path / "elsewhere").mkdir()
    gltf = tmp_path / "elsewhere" / "o.gltf"
    report = envtool.tangents(src, gltf)
    assert sorted(Path(f).name for f in report.files_written) == ["o.gltf", "tex0.png", "tex1.png"]
    doc = read_document(gltf)
    assert doc.image_files[0].read_bytes() == (tmp_path / "tex0.png").read_bytes()
    data = json.loads(gltf.read_text())["buffers"][0]["uri"]
    assert data.startswith("data:application/octet-stream;base64,")
    base64.b64decode(data.split(",", 1)[1], validate=True)


def test_zero_scale_node_and_nonfinite_json(tmp_path):
    document = quad_document(tmp_path)
    document.json["nodes"] = [{"children": [1], "scale": [1, 0, 1]}, {"mesh": 0}]
    document.json["scenes"] = [{"nodes": [0]}]
    src = write(document, tmp_path / "flat.gltf")
    (prim,) = read_triangles(src)  # no LinAlgError: the normal matrix is the cofactor
    assert np.isfinite(prim.attributes["NORMAL"]).all()
    np.testing.assert_array_equal(prim.attributes["POSITION"][:, 1], 0)
    text = src.read_text().replace(
        '"scale": [\n        1,\n        0,', '"scale": [\n        NaN,\n        0,'
    )
    assert "NaN" in text
    src.write_text(text)
    with pytest.raises(MeshIOError, match="NaN"):
        read_document(src)


def test_indices_not_a_multiple_of_three(tmp_path):
    document = quad_document(tmp_path)
    prim = document.json["meshes"][0]["primitives"][0]
    prim["indices"] = add_accessor(document, np.array([0, 1, 2, 3], np.uint16), target=34963)
    src = write(document, tmp_path / "four.glb")
    with pytest.raises(MeshIOError, match="not a multiple of 3"):
        envtool.tangents(src, tmp_path / "o.glb")


@pytest.mark.parametrize(
    ("extensions", "needs"),
    [
        ({"KHR_materials_clearcoat": {"clearcoatNormalTexture": {"index": 0}}}, True),
        ({"KHR_materials_anisotropy": {"anisotropyStrength": 0.5}}, True),
        ({"KHR_materials_clearcoat": {"clearcoatFactor": 1.0}}, False),
    ],
)
def test_other_maps_that_need_tangents(tmp_path, extensions, needs):
    document = quad_document(tmp_path, material={"extensions": extensions})
    document.json["extensionsUsed"] = sorted(extensions)
    src = write(document, tmp_path / "c.glb")
    out = tmp_path / "c_out.glb"
    report = envtool.tangents(src, out).as_dict()
    assert report["primitives_with_tangents"] == int(needs)
    assert validator_report(out)["issues"]["numErrors"] == 0


def test_read_triangles_says_which_primitives_need_tangents(tmp_path):
    from _gltf_scene import generated_scene

    prims = read_triangles(generated_scene(tmp_path))
    assert [p.needs_tangents for p in prims] == [True, False]
    assert [p.mesh for p in prims] == [0, 1]


def test_a_built_scene_with_image_files_packs_into_a_glb(tmp_path):
    import json
    import struct

    from _gltf_scene import generated_scene

    glb = generated_scene(tmp_path, "scene.glb").read_bytes()
    length = struct.unpack("<I", glb[12:16])[0]
    doc = json.loads(glb[20 : 20 + length])
    assert doc["images"] and all("bufferView" in i and "uri" not in i for i in doc["images"])
