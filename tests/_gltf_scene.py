"""Two-mesh glTF scenes for the tangents tests: from generated meshes, or from the shared assets.

Mesh 0 is normal-mapped (its material has a normalTexture and an extension), mesh 1
is not; mesh 0 also has TEXCOORD_1 and COLOR_0; the nodes form a hierarchy with
names, TRS, a matrix and extras, and one node holds a camera.
"""

from __future__ import annotations

import copy
import struct
import zlib
from pathlib import Path

import numpy as np

from envtool.core.tangents.mikktspace import angle_weighted_normals, vertex_tangents
from envtool.io.gltf import GltfDocument, add_accessor, read_document, write_document


def png_bytes(rgb: np.ndarray) -> bytes:
    """A PNG of an 8-bit RGB array (written by hand: the test owns every byte)."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\0" + rgb[y].astype(np.uint8).tobytes() for y in range(h))

    def chunk(kind, data):
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


def mirrored_sphere(n: int = 12):
    """A UV sphere, its left half with mirrored UVs: p, normals, uv (v down), faces, tangents."""
    theta = np.linspace(0.15, np.pi - 0.15, n + 1)
    phi = np.linspace(0, 2 * np.pi, 2 * n + 1)
    t, f = np.meshgrid(theta, phi, indexing="ij")
    p = np.stack([np.sin(t) * np.cos(f), np.cos(t), np.sin(t) * np.sin(f)], -1).reshape(-1, 3)
    u = np.abs(f / np.pi - 1.0)  # mirrored about phi = pi
    uv = np.stack([u, t / np.pi], -1).reshape(-1, 2)
    idx = np.arange(p.shape[0]).reshape(n + 1, 2 * n + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    faces = np.concatenate([np.stack([a, c, b], 1), np.stack([a, d, c], 1)])
    normals = angle_weighted_normals(p, faces)
    result = vertex_tangents(p, normals, np.stack([uv[:, 0], 1 - uv[:, 1]], 1), faces)
    return p, normals, uv, faces, result.tangents


def _primitive(document, p, n, uv, faces, extra: dict) -> dict:
    attributes = {
        "POSITION": add_accessor(document, p.astype(np.float32), target=34962, bounds=True),
        "NORMAL": add_accessor(document, n.astype(np.float32), target=34962),
        "TEXCOORD_0": add_accessor(document, uv.astype(np.float32), target=34962),
    }
    for name, values in extra.items():
        attributes[name] = add_accessor(
            document,
            values,
            target=34962,
            template={"normalized": True} if values.dtype.kind == "u" else None,
        )
    indices = add_accessor(document, faces.reshape(-1).astype(np.uint16), target=34963)
    return {"attributes": attributes, "indices": indices, "mode": 4}


def _dress(document: GltfDocument, images: list[bytes] | None, folder: Path) -> None:
    """The parts around the meshes: nodes, camera, materials, textures, extras."""
    doc = document.json
    doc["asset"].update({"generator": "envtool tests", "copyright": "test", "extras": {"k": 1}})
    doc["extras"] = {"scene_note": "kept"}
    doc.setdefault("extensionsUsed", []).append("KHR_materials_emissive_strength")
    doc["cameras"] = [
        {"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.1}, "name": "cam"}
    ]
    doc["nodes"] = [
        {"name": "root", "children": [1, 2, 3], "extras": {"tag": "root"}},
        {
            "name": "mirror",
            "mesh": 0,
            "translation": [1.5, 0, 0],
            "rotation": [0, 0.3826834, 0, 0.9238795],
            "scale": [1, 2, 1],
        },
        {"name": "plain", "mesh": 1, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -1.5, 0, 0, 1]},
        {"name": "camera", "camera": 0, "translation": [0, 0, 5]},
    ]
    doc["scenes"] = [{"name": "scene", "nodes": [0], "extras": {"s": 2}}]
    doc["scene"] = 0
    if images is not None:
        doc["images"] = []
        for i, data in enumerate(images):
            (folder / f"tex{i}.png").write_bytes(data)
            doc["images"].append({"uri": f"tex{i}.png", "name": f"image {i}"})
        doc["samplers"] = [{"magFilter": 9729, "minFilter": 9987, "wrapS": 33648}]
        doc["textures"] = [{"source": i, "sampler": 0} for i in range(len(images))]
        doc["materials"] = [
            {
                "name": "mapped",
                "normalTexture": {"index": 1, "scale": 0.8},
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}},
                "emissiveFactor": [1, 1, 1],
                "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}},
                "extras": {"m": 3},
            },
            {"name": "plain", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
        ]
    else:
        doc["materials"][0].setdefault("extensions", {})["KHR_materials_emissive_strength"] = {
            "emissiveStrength": 2.0
        }
        doc["materials"][0]["extras"] = {"m": 3}
        doc["materials"][0]["emissiveFactor"] = [1, 1, 1]
    doc["meshes"][0]["primitives"][0]["material"] = 0
    doc["meshes"][1]["primitives"][0]["material"] = 1


def generated_scene(folder: Path, name: str = "scene.gltf") -> Path:
    """The two-mesh scene of generated meshes, in ``folder/name``; mesh 0 has TANGENT."""
    document = GltfDocument(json={"asset": {"version": "2.0"}}, buffers=[], path=folder / "made")
    p, n, uv, faces, tangents = mirrored_sphere()
    rng = np.random.default_rng(3)
    extra = {
        "TEXCOORD_1": (uv * 0.5 + 0.25).astype(np.float32),
        "COLOR_0": rng.integers(0, 256, (len(p), 4)).astype(np.uint8),
        "_CUSTOM": rng.random((len(p), 1)).astype(np.float32),
    }
    first = np.zeros(len(p), np.int64)
    first[faces.reshape(-1)[::-1]] = np.arange(faces.size - 1, -1, -1)
    prim0 = _primitive(document, p, n, uv, faces, extra)
    prim0["attributes"]["TANGENT"] = add_accessor(
        document, tangents[first].astype(np.float32), target=34962
    )
    q, m, uv2, faces2, _ = mirrored_sphere(6)
    prim1 = _primitive(document, q * 0.5, m, uv2, faces2, {})
    document.json["meshes"] = [
        {"name": "mirror", "primitives": [prim0]},
        {"name": "plain", "primitives": [prim1]},
    ]
    images = [png_bytes(np.full((4, 4, 3), 200)), png_bytes(np.tile([128, 128, 255], (4, 4, 1)))]
    _dress(document, images, folder)
    out = folder / name
    write_document(document, out)
    return out


def _merge(a: GltfDocument, b: GltfDocument) -> GltfDocument:
    """``b``'s meshes, materials, textures, images, samplers and data appended to ``a``."""
    doc = copy.deepcopy(a.json)
    other = b.json
    base = {
        k: len(doc.get(k, []))
        for k in (
            "accessors",
            "bufferViews",
            "buffers",
            "images",
            "textures",
            "materials",
            "samplers",
            "meshes",
        )
    }
    buffers = list(a.buffers) + list(b.buffers)
    for view in copy.deepcopy(other.get("bufferViews", [])):
        view["buffer"] += base["buffers"]
        doc["bufferViews"].append(view)
    doc["buffers"] = doc.get("buffers", []) + copy.deepcopy(other.get("buffers", []))
    for acc in copy.deepcopy(other.get("accessors", [])):
        acc["bufferView"] += base["bufferViews"]
        doc["accessors"].append(acc)
    for sampler in other.get("samplers", []):
        doc.setdefault("samplers", []).append(copy.deepcopy(sampler))
    for image in other.get("images", []):
        doc.setdefault("images", []).append(copy.deepcopy(image))
    for tex in copy.deepcopy(other.get("textures", [])):
        tex["source"] += base["images"]
        if "sampler" in tex:
            tex["sampler"] += base["samplers"]
        doc.setdefault("textures", []).append(tex)

    def shift(obj):
        if isinstance(obj, dict):
            return {k: (v + base["textures"] if k == "index" else shift(v)) for k, v in obj.items()}
        return obj

    for material in other.get("materials", []):
        doc.setdefault("materials", []).append(shift(copy.deepcopy(material)))
    for mesh in copy.deepcopy(other.get("meshes", [])):
        for prim in mesh["primitives"]:
            prim["attributes"] = {k: v + base["accessors"] for k, v in prim["attributes"].items()}
            prim["indices"] += base["accessors"]
            prim["material"] += base["materials"]
        doc["meshes"].append(mesh)
    files = dict(a.image_files)
    files.update({i + base["images"]: f for i, f in b.image_files.items()})
    return GltfDocument(json=doc, buffers=buffers, image_files=files, path=a.path)


def asset_scene(mirror: Path, suzanne: Path, out: Path) -> Path:
    """NormalTangentMirrorTest plus Suzanne (TANGENT removed) under one hierarchy, with a camera."""
    document = _merge(read_document(mirror), read_document(suzanne))
    doc = document.json
    doc["meshes"][1]["primitives"][0]["attributes"].pop("TANGENT")
    prim = doc["meshes"][0]["primitives"][0]
    from envtool.io.gltf import accessor_raw

    uv = accessor_raw(document, prim["attributes"]["TEXCOORD_0"])
    count = len(uv)
    rng = np.random.default_rng(5)
    prim["attributes"]["TEXCOORD_1"] = add_accessor(
        document, (uv[:, ::-1] * 0.5).astype(np.float32), target=34962
    )
    prim["attributes"]["COLOR_0"] = add_accessor(
        document, rng.random((count, 3)).astype(np.float32), target=34962
    )
    _dress(document, None, out.parent)
    write_document(document, out)
    return out
