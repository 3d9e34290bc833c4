"""Drop accessors and buffer views that nothing refers to any more (after an edit).

Only the references the glTF 2.0 core and the extensions listed in
:data:`KNOWN_EXTENSIONS` can hold are followed; a document using any other
extension is left as it is (an unknown extension could point at an accessor).
"""

from __future__ import annotations

from envtool.io.gltf.document import GltfDocument

__all__ = ["KNOWN_EXTENSIONS", "prune_unused"]

#: Extensions known to hold no accessor or buffer view index except where handled below.
KNOWN_EXTENSIONS = frozenset(
    {
        "KHR_materials_anisotropy",
        "KHR_materials_clearcoat",
        "KHR_materials_dispersion",
        "KHR_materials_emissive_strength",
        "KHR_materials_ior",
        "KHR_materials_iridescence",
        "KHR_materials_sheen",
        "KHR_materials_specular",
        "KHR_materials_transmission",
        "KHR_materials_unlit",
        "KHR_materials_variants",
        "KHR_materials_volume",
        "KHR_materials_pbrSpecularGlossiness",
        "KHR_lights_punctual",
        "KHR_mesh_quantization",
        "KHR_texture_transform",
        "KHR_texture_basisu",
        "KHR_xmp_json_ld",
        "EXT_texture_webp",
        "EXT_texture_avif",
        "EXT_mesh_gpu_instancing",
    }
)


def _accessor_refs(doc: dict):
    """``(container, key)`` of every accessor index in the document."""
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            attributes = prim.get("attributes", {})
            yield from ((attributes, k) for k in attributes)
            if "indices" in prim:
                yield prim, "indices"
            for target in prim.get("targets", []):
                yield from ((target, k) for k in target)
    for skin in doc.get("skins", []):
        if "inverseBindMatrices" in skin:
            yield skin, "inverseBindMatrices"
    for animation in doc.get("animations", []):
        for sampler in animation.get("samplers", []):
            yield from ((sampler, k) for k in ("input", "output") if k in sampler)
    for node in doc.get("nodes", []):
        instancing = (node.get("extensions") or {}).get("EXT_mesh_gpu_instancing")
        if isinstance(instancing, dict):
            attributes = instancing.get("attributes", {})
            yield from ((attributes, k) for k in attributes)


def _view_refs(doc: dict):
    for acc in doc.get("accessors", []):
        if "bufferView" in acc:
            yield acc, "bufferView"
        sparse = acc.get("sparse")
        if isinstance(sparse, dict):
            for part in ("indices", "values"):
                if "bufferView" in sparse.get(part, {}):
                    yield sparse[part], "bufferView"
    for image in doc.get("images", []):
        if "bufferView" in image:
            yield image, "bufferView"


def _compact(doc: dict, array: str, refs) -> None:
    refs = list(refs)
    used = sorted({container[key] for container, key in refs})
    if len(used) == len(doc.get(array, [])):
        return
    remap = {old: new for new, old in enumerate(used)}
    doc[array] = [doc[array][i] for i in used]
    for container, key in refs:
        container[key] = remap[container[key]]
    if not doc[array]:
        del doc[array]


def prune_unused(document: GltfDocument) -> bool:
    """Remove unreferenced accessors and buffer views in place; False when not safe to."""
    doc = document.json
    if not set(doc.get("extensionsUsed", [])) <= KNOWN_EXTENSIONS:
        return False
    _compact(doc, "accessors", _accessor_refs(doc))
    views = doc.get("bufferViews", [])
    kept = sorted({c[k] for c, k in _view_refs(doc)})
    if len(kept) != len(views):
        # the bytes go with the views: write_document copies only referenced views
        _compact(doc, "bufferViews", _view_refs(doc))
    return True
