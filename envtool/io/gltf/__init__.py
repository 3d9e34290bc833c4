"""glTF 2.0 documents: read, decode, edit and write whole scenes.

- :func:`read_document` / :func:`write_document` (``document.py``): the JSON, its
  buffers and images; URIs confined to the model's folder; ``.gltf`` or ``.glb`` out.
- :func:`accessor_values`, :func:`accessor_raw`, :func:`add_accessor`
  (``accessors.py``): interleaved, sparse and normalised (quantised) accessors.
- :func:`read_triangles` (``flatten.py``): the scene as world-space triangles, the
  one flattener ``check`` and ``preview`` use.
"""

from envtool.io.gltf.accessors import accessor_raw, accessor_values, add_accessor
from envtool.io.gltf.document import GLTF_EXTENSIONS, GltfDocument, read_document, write_document
from envtool.io.gltf.flatten import GltfPrimitive, read_triangles, scene_nodes

__all__ = [
    "GLTF_EXTENSIONS",
    "GltfDocument",
    "GltfPrimitive",
    "accessor_raw",
    "accessor_values",
    "add_accessor",
    "read_document",
    "read_triangles",
    "scene_nodes",
    "write_document",
]
