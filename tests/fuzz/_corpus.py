"""Seeded corpora of broken inputs: images, glTF, OBJ and configuration files.

Every maker writes into a folder and returns the path; nothing here comes from
outside the project. The valid seeds are small files envtool itself writes.
"""

from __future__ import annotations

import base64
import json
import struct
import zlib
from pathlib import Path

import numpy as np

from envtool.io.images import write_image


def _rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def sky(n: int = 16) -> np.ndarray:
    """A smooth lat-long (n x 2n x 3) float32 image of a function of direction (seamless)."""
    theta = (np.arange(n) + 0.5) / n * np.pi
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    x, y, z = np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)
    return np.stack([np.exp(0.5 * x), 1.2 + 0.5 * y, 1.0 + 0.3 * z], -1).astype(np.float32)


def valid_images(folder: Path) -> dict[str, Path]:
    """Small valid files of every format envtool reads, as seeds for mutation."""
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for ext in ("exr", "hdr", "png", "jpg", "tif"):
        p = folder / f"seed.{ext}"
        pixels = sky() if ext in ("exr", "hdr") else np.clip(sky() / 2, 0, 1)
        write_image(p, pixels)
        out[ext] = p
    return out


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def broken_images(folder: Path) -> list[Path]:
    """Files with image extensions that are not usable images."""
    folder.mkdir(parents=True, exist_ok=True)
    seeds = valid_images(folder / "seeds")
    rng = _rng(1)
    items: dict[str, bytes] = {
        "empty.png": b"",
        "empty.exr": b"",
        "empty.hdr": b"",
        "text.exr": b"hello, I am not an image\n",
        "garbage.png": rng.integers(0, 256, 300, dtype=np.uint8).tobytes(),
        "garbage.jpg": rng.integers(0, 256, 300, dtype=np.uint8).tobytes(),
        "garbage.hdr": b"#?RADIANCE\n" + rng.integers(0, 256, 300, dtype=np.uint8).tobytes(),
        "huge_header.png": b"\x89PNG\r\n\x1a\n"
        + _png_chunk(b"IHDR", struct.pack(">IIBBBBB", 2**31 - 1, 2**31 - 1, 8, 2, 0, 0, 0))
        + _png_chunk(b"IDAT", zlib.compress(b"\0" * 64))
        + _png_chunk(b"IEND", b""),
        "huge_header.hdr": b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1000000 +X 2000000\n"
        + b"\0" * 64,
        "zero_size.hdr": b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 0\n",
    }
    for ext, seed in seeds.items():
        data = seed.read_bytes()
        items[f"truncated.{ext}"] = data[: max(8, len(data) // 3)]
    paths = []
    for name, data in items.items():
        p = folder / name
        p.write_bytes(data)
        paths.append(p)
    (folder / "folder.png").mkdir()
    paths.append(folder / "folder.png")
    return paths


def mutate(data: bytes, seed: int) -> bytes:
    """``data`` with a few bytes flipped, a run cut out or the tail cut off (seeded)."""
    rng = _rng(seed)
    b = bytearray(data)
    kind = seed % 3
    if kind == 0:
        for i in rng.integers(0, len(b), 1 + seed % 8):
            b[int(i)] = int(rng.integers(0, 256))
    elif kind == 1:
        i = int(rng.integers(0, len(b)))
        del b[i : i + int(rng.integers(1, 64))]
    else:
        b = b[: int(rng.integers(1, len(b)))]
    return bytes(b)


# ---- glTF


def _triangle_buffers():
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    normals = np.array([[0, 0, 1]] * 3, np.float32)
    uvs = np.array([[0, 0], [1, 0], [0, 1]], np.float32)
    indices = np.array([0, 1, 2], np.uint16)
    blob = positions.tobytes() + normals.tobytes() + uvs.tobytes() + indices.tobytes() + b"\0\0"
    return positions, blob


def triangle_gltf(**changes) -> dict:
    """A one-triangle glTF with a normal-mapped material (data URI buffer); ``changes`` patch it."""
    positions, blob = _triangle_buffers()
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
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
        "images": [{"uri": "data:image/png;base64," + _tiny_png_base64()}],
        "buffers": [
            {
                "byteLength": len(blob),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
            }
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 36},
            {"buffer": 0, "byteOffset": 72, "byteLength": 24},
            {"buffer": 0, "byteOffset": 96, "byteLength": 6},
        ],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 3,
                "type": "VEC3",
                "min": positions.min(0).tolist(),
                "max": positions.max(0).tolist(),
            },
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
    }
    for path, value in changes.items():
        target = doc
        keys = path.split(".")
        for k in keys[:-1]:
            target = target[int(k)] if k.isdigit() else target[k]
        last = keys[-1]
        if last.isdigit():
            target[int(last)] = value
        else:
            target[last] = value
    return doc


def _tiny_png_base64() -> str:
    raw = b"".join(b"\0" + bytes([128, 128, 255]) * 2 for _ in range(2))
    png = (
        b"\x89PNG\r\n\x1a\n"
        + _png_chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 2, 8, 2, 0, 0, 0))
        + _png_chunk(b"IDAT", zlib.compress(raw))
        + _png_chunk(b"IEND", b"")
    )
    return base64.b64encode(png).decode()


def broken_gltfs(folder: Path) -> list[Path]:
    """glTF and GLB files whose structure or data is wrong, each in its own way."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "secret.bin").write_bytes(b"\0" * 200)
    sub = folder / "model"
    sub.mkdir()
    docs = {
        "not_json.gltf": "{ this is not json",
        "list.gltf": json.dumps([1, 2, 3]),
        "empty_object.gltf": "{}",
        "scene_out_of_range.gltf": triangle_gltf(scene=7),
        "node_mesh_out_of_range.gltf": triangle_gltf(**{"nodes.0.mesh": 9}),
        "accessor_out_of_range.gltf": triangle_gltf(
            **{"meshes.0.primitives.0.attributes": {"POSITION": 42}}
        ),
        "count_beyond_buffer.gltf": triangle_gltf(**{"accessors.0.count": 1000}),
        "indices_out_of_range.gltf": triangle_gltf(**{"accessors.3.byteOffset": 2}),
        "bad_data_uri.gltf": triangle_gltf(
            **{"buffers.0.uri": "data:application/octet-stream;base64,@@@not base64@@@"}
        ),
        "escaping_uri.gltf": triangle_gltf(**{"buffers.0.uri": "../secret.bin"}),
        "absolute_uri.gltf": triangle_gltf(**{"buffers.0.uri": str(folder / "secret.bin")}),
        "tangent_vec3.gltf": triangle_gltf(
            **{
                "meshes.0.primitives.0.attributes": {
                    "POSITION": 0,
                    "NORMAL": 1,
                    "TEXCOORD_0": 2,
                    "TANGENT": 1,
                }
            }
        ),
        "string_count.gltf": triangle_gltf(**{"accessors.0.count": "three"}),
        "negative_offset.gltf": triangle_gltf(**{"bufferViews.0.byteOffset": -12}),
    }
    paths = []
    for name, doc in docs.items():
        target = sub if "uri" in name else folder
        p = target / name
        p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
        paths.append(p)
    glbs = {
        "bad_magic.glb": b"glTX" + struct.pack("<II", 2, 20) + b"\0" * 8,
        "short.glb": b"glTF\x02\0",
        "chunk_too_long.glb": b"glTF"
        + struct.pack("<II", 2, 28)
        + struct.pack("<I", 10_000)
        + b"JSON"
        + b"{}      ",
    }
    for name, data in glbs.items():
        p = folder / name
        p.write_bytes(data)
        paths.append(p)
    return paths


def nonfinite_gltf(folder: Path) -> Path:
    """A triangle whose first position is NaN (valid JSON; the binary holds the NaN)."""
    positions = np.array([[np.nan, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    _, blob = _triangle_buffers()
    blob = positions.tobytes() + blob[36:]
    doc = triangle_gltf(
        **{
            "buffers.0.uri": "data:application/octet-stream;base64,"
            + base64.b64encode(blob).decode()
        }
    )
    doc["accessors"][0]["min"] = [0, 0, 0]
    doc["accessors"][0]["max"] = [1, 1, 0]
    p = folder / "nan_position.gltf"
    p.write_text(json.dumps(doc))
    return p


# ---- OBJ

GOOD_OBJ = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"


def broken_objs(folder: Path) -> list[Path]:
    """OBJ files with bad indices, bad numbers or no text at all."""
    folder.mkdir(parents=True, exist_ok=True)
    items = {
        "index_zero.obj": GOOD_OBJ + "f 0/0/1 1/1/1 2/2/1\n",
        "index_out_of_range.obj": GOOD_OBJ + "f 1/1/1 2/2/1 99/3/1\n",
        "nan_vertex.obj": "v nan 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
        "inf_vertex.obj": "v 1e39 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
        "no_faces.obj": GOOD_OBJ,
        "empty.obj": "",
    }
    paths = []
    for name, text in items.items():
        p = folder / name
        p.write_text(text)
        paths.append(p)
    p = folder / "binary.obj"
    p.write_bytes(_rng(3).integers(0, 256, 500, dtype=np.uint8).tobytes())
    paths.append(p)
    return paths


def broken_configs(folder: Path) -> list[Path]:
    """``envtool.toml`` files that are not valid TOML or hold values of the wrong type."""
    folder.mkdir(parents=True, exist_ok=True)
    items = {
        "not_toml.toml": "[check\nthis is = = not toml",
        "assets_number.toml": "assets = 5\n",
        "assets_not_tables.toml": "[check]\nassets = [1, 2]\n",
        "threshold_string.toml": '[check.thresholds]\n"cube.seams" = "high"\n',
        "threshold_nan.toml": '[check.thresholds]\n"cube.seams" = nan\n',
        "unknown_rule.toml": '[check.thresholds]\n"cube.sparkle" = 1\n',
        "sizes_negative.toml": "[check]\nsizes = [-4]\n",
    }
    paths = []
    for name, text in items.items():
        p = folder / name
        p.write_text(text)
        paths.append(p)
    return paths
