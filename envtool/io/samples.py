"""Write the project's sample assets (``samples/``) from :mod:`envtool.core.samples`.

    python samples/make_samples.py          # or: envtool.write_samples("samples")

Every file is made by envtool's own code from closed-form functions, so it is
reproducible byte for byte (``tests/test_samples.py`` regenerates them and
compares). The glTF is written here, not by :func:`envtool.io.meshes.write_gltf`,
because the sample needs a material whose ``normalTexture`` is the sample normal
map and no ``TANGENT`` (computing it is the job of ``envtool tangents``).
"""

from __future__ import annotations

import base64
import json
import os
from pathlib import Path

import numpy as np

from envtool.core import samples as core
from envtool.core.normals.height import encode_normals
from envtool.errors import MeshIOError
from envtool.io.atomic import atomic_path
from envtool.io.images import write_image

__all__ = ["SAMPLE_FILES", "write_panel_gltf", "write_samples"]

#: the files :func:`write_samples` writes, with what each is
SAMPLE_FILES = {
    "sky.hdr": "HDR lat-long sky (cmft convention), 1024 x 512 Radiance RGBE",
    "height.png": "height map, 512 x 512, 16-bit grey (data, no colour tag)",
    "normal_gl.png": "the height map's exact normal map at strength 8, OpenGL, 8-bit RGB",
    "panel.gltf": "half cylinder with a mirrored UV island wearing normal_gl.png",
}
#: sizes of the committed samples
SKY_HEIGHT = 512
HEIGHT_SIZE = 512

_FLOAT, _UINT32 = 5126, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


def _gltf_document(mesh: core.PanelMesh, normal_map_uri: str) -> dict:
    """The glTF 2.0 JSON of ``mesh`` with its buffer embedded as a data URI."""
    blocks = [
        ("POSITION", mesh.positions, "VEC3"),
        ("NORMAL", mesh.normals, "VEC3"),
        ("TEXCOORD_0", mesh.uvs, "VEC2"),
    ]
    data, views, accessors, attributes = b"", [], [], {}
    for name, values, kind in blocks:
        raw = np.ascontiguousarray(values, dtype="<f4").tobytes()
        views.append(
            {"buffer": 0, "byteOffset": len(data), "byteLength": len(raw), "target": _ARRAY_BUFFER}
        )
        accessor = {
            "bufferView": len(views) - 1,
            "componentType": _FLOAT,
            "count": len(values),
            "type": kind,
        }
        if name == "POSITION":  # glTF requires the bounds of positions
            accessor["min"] = [float(x) for x in values.min(axis=0)]
            accessor["max"] = [float(x) for x in values.max(axis=0)]
        attributes[name] = len(accessors)
        accessors.append(accessor)
        data += raw
    indices = np.ascontiguousarray(mesh.faces, dtype="<u4").tobytes()
    views.append(
        {
            "buffer": 0,
            "byteOffset": len(data),
            "byteLength": len(indices),
            "target": _ELEMENT_ARRAY_BUFFER,
        }
    )
    accessors.append(
        {
            "bufferView": len(views) - 1,
            "componentType": _UINT32,
            "count": int(mesh.faces.size),
            "type": "SCALAR",
        }
    )
    data += indices
    return {
        "asset": {"version": "2.0", "generator": "envtool samples"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "mirrored_panel"}],
        "meshes": [
            {
                "name": "mirrored_panel",
                "primitives": [
                    {
                        "attributes": attributes,
                        "indices": len(accessors) - 1,
                        "material": 0,
                        "mode": 4,
                    }
                ],
            }
        ],
        "materials": [
            {
                "name": "riveted",
                "pbrMetallicRoughness": {
                    "baseColorFactor": [0.8, 0.8, 0.8, 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 0.5,
                },
                "normalTexture": {"index": 0},
            }
        ],
        "textures": [{"sampler": 0, "source": 0}],
        "images": [{"uri": normal_map_uri}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [
            {
                "byteLength": len(data),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode(),
            }
        ],
    }


def write_panel_gltf(
    path: str | os.PathLike, *, normal_map_uri: str = "normal_gl.png", columns: int = 24
) -> Path:
    """Write :func:`envtool.core.samples.mirrored_panel` as a one-file glTF 2.0.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.gltf`` file (JSON, buffer embedded); its folder must exist.
    normal_map_uri : str, keyword-only
        The material's ``normalTexture`` image, relative to ``path``.
    columns : int, keyword-only
        Quads around the shell (even); 8 rows.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    MeshIOError
        Not a ``.gltf`` name, or the folder is missing or not writable.
    """
    target = Path(os.fspath(path))
    if target.suffix.lower() != ".gltf":
        raise MeshIOError("the sample mesh is written as .gltf", path=str(target))
    doc = _gltf_document(core.mirrored_panel(columns), normal_map_uri)
    text = json.dumps(doc, indent=1) + "\n"
    with atomic_path(target, error_class=MeshIOError) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return target


def write_samples(folder: str | os.PathLike) -> list[Path]:
    """Write every sample (:data:`SAMPLE_FILES`) into ``folder``.

    Parameters
    ----------
    folder : str or os.PathLike
        An existing, writable folder. Files of the same names are replaced.

    Returns
    -------
    list of pathlib.Path
        The files written, in the order of :data:`SAMPLE_FILES`.

    Notes
    -----
    The sky is :func:`envtool.core.samples.sky_latlong`; the height map
    :func:`~envtool.core.samples.height_field` as 16-bit data, the normal map
    the exact :func:`~envtool.core.samples.height_field_normals` encoded as
    ``(n + 1) / 2`` in 8 bits (OpenGL); the mesh
    :func:`~envtool.core.samples.mirrored_panel`. The same code writes the same
    bytes.
    """
    root = Path(os.fspath(folder))
    paths = [root / name for name in SAMPLE_FILES]
    sky, height, normals, mesh = paths
    write_image(sky, core.sky_latlong(SKY_HEIGHT))
    write_image(height, core.height_field(HEIGHT_SIZE), bits=16, colorspace="data")
    encoded = encode_normals(core.height_field_normals(HEIGHT_SIZE))
    write_image(normals, encoded, bits=8, colorspace="data")
    write_panel_gltf(mesh, normal_map_uri=normals.name)
    return paths
