"""The ``tangents`` pipeline: TANGENT added to a whole glTF scene, everything else kept.

As gltf-transform's ``tangents`` command (npm ``@gltf-transform/cli``, MikkTSpace
in WebAssembly) edits a document in place, this reads the whole document (or
builds one from an OBJ with its ``.mtl``, a PLY or an OFF), computes MikkTSpace
tangents (Mikkelsen 2008) for the primitives whose material has a normal texture
(every triangle primitive with ``all_primitives=True``; every primitive of a
mesh file without materials), and writes the same scene back as ``.glb`` or
``.gltf``, chosen by the output's extension. Several inputs (globs, an output
template with ``{stem}``) run through :func:`envtool.pipelines.files.run_file_batch`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from envtool.errors import ParameterError
from envtool.pipelines._tangent_primitives import (
    PrimitiveOutcome,
    edit_primitive,
    normal_texture_uv,
)
from envtool.pipelines.files import (
    FileBatchReport,
    batch_pairs,
    input_paths,
    run_file_batch,
    split_outcomes,
)

__all__ = ["TangentsReport", "TangentsBatchReport", "TangentSettings", "tangents"]

_SCENE_ARRAYS = (
    "scenes",
    "nodes",
    "meshes",
    "materials",
    "textures",
    "images",
    "samplers",
    "cameras",
    "skins",
    "animations",
)


@dataclass
class TangentsReport:
    """What :func:`tangents` read, did and wrote; ``as_dict()`` is what ``--json`` prints.

    Attributes
    ----------
    input, output : str
    method : str
    files_written : list of str
        The model, then any external images copied beside a ``.gltf`` output.
    scene : dict of str to int
        How many scenes, nodes, meshes, materials, ... the output holds (the same as
        the input: nothing is dropped).
    primitives : list of PrimitiveOutcome
        One per primitive of the document, in document order.
    """

    input: str
    output: str
    method: str
    files_written: list = field(default_factory=list)
    scene: dict = field(default_factory=dict)
    primitives: list = field(default_factory=list)

    @property
    def with_tangents(self) -> list[PrimitiveOutcome]:
        return [p for p in self.primitives if p.status in ("added", "recomputed")]

    def problems(self) -> list[str]:
        """Plain-language notes: primitives skipped for a reason, and mesh repairs."""
        notes = []
        for p in self.primitives:
            where = f"mesh {p.mesh} primitive {p.primitive}"
            if p.status == "skipped":
                notes.append(f"{where} skipped: {p.reason}")
            notes.extend(f"{where}: {note}" for note in p.notes)
        return notes

    def summary(self, *, hint: bool = True) -> str:
        """The line the command prints for this file (``hint``: point at ``--report``)."""
        done = self.with_tangents
        problems = self.problems()
        shown = self.output.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
        return (
            f"wrote {shown}: tangents on {len(done)} of {len(self.primitives)} primitive(s), "
            f"{sum(p.triangles for p in done)} triangles, {self.method}"
            + (f" ({len(problems)} note(s): --report)" if problems and hint else "")
        )

    def as_dict(self) -> dict[str, Any]:
        done = self.with_tangents
        changed = [p.changed_corners for p in done if p.changed_corners is not None]
        return {
            "input": self.input,
            "output": self.output,
            "method": self.method,
            "files_written": list(self.files_written),
            "scene": dict(self.scene),
            "primitives_with_tangents": len(done),
            "triangles": sum(p.triangles for p in done),
            "vertices_in": sum(p.vertices_in for p in done),
            "vertices_out": sum(p.vertices_out for p in done),
            "changed_corners": sum(changed) if changed else None,
            "primitives": [p.as_dict() for p in self.primitives],
            "problems": self.problems(),
        }


class TangentsBatchReport(FileBatchReport):
    """What :func:`tangents` did to several inputs: ``{"results": [...], "errors": [...],
    "failed": N}``, each result a :class:`TangentsReport`."""


@dataclass(frozen=True)
class TangentSettings:
    """The validated options of one run (picklable, for batches)."""

    method: str = "mikktspace"
    all_primitives: bool = False
    keep_existing: bool = False
    fix_nonfinite: bool = False
    unwrap: bool = False


def _check_output_extension(output: str) -> None:
    from envtool.io.gltf import GLTF_EXTENSIONS

    path = Path(output)
    if path.suffix.lower() not in GLTF_EXTENSIONS:
        raise ParameterError(
            f"the output must end in .glb or .gltf; got {path.name!r}", path=str(path)
        )


def _read(input_path: Path, unwrap: bool):
    from envtool.io.gltf import GLTF_EXTENSIONS, read_document
    from envtool.io.gltf.from_mesh import MESH_FILE_EXTENSIONS, read_mesh_document

    ext = input_path.suffix.lower()
    if ext in GLTF_EXTENSIONS:
        if unwrap:
            raise ParameterError(
                "--unwrap applies to OBJ, PLY and OFF inputs; a glTF keeps its own UVs",
                path=str(input_path),
            )
        return read_document(input_path), False
    if ext in MESH_FILE_EXTENSIONS:
        return read_mesh_document(input_path, unwrap=unwrap)
    from envtool.errors import MeshIOError

    raise MeshIOError(
        f"unknown mesh extension {ext or '(none)'!r}; use .gltf, .glb, .obj, .ply or .off",
        path=str(input_path),
    )


def tangents(
    inputs: str | os.PathLike | Sequence[str | os.PathLike],
    output: str | os.PathLike,
    *,
    method: str = "mikktspace",
    all_primitives: bool = False,
    keep_existing: bool = False,
    fix_nonfinite: bool = False,
    unwrap: bool = False,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    progress: bool = False,
) -> TangentsReport | TangentsBatchReport:
    """Add TANGENT to the primitives of glTF scenes that need it, and keep everything else.

    Parameters
    ----------
    inputs : path or sequence of paths
        ``.gltf``, ``.glb``, or a mesh file (``.obj`` with its ``.mtl``, ``.ply``,
        ``.off``); globs are expanded.
    output : str or os.PathLike
        ``.glb`` (images embedded) or ``.gltf`` (buffer embedded, external images kept
        beside it). Must not be an input. With several inputs a template holding
        ``{stem}`` (and optionally ``{ext}``), e.g. ``out/{stem}.glb``.
    method : {"mikktspace", "lengyel"}, keyword-only
        The tangent frame (see :func:`envtool.vertex_tangents`).
    all_primitives : bool, keyword-only
        Tangents for every triangle primitive, not only those with a normal texture.
    keep_existing : bool, keyword-only
        Leave primitives that already have TANGENT as they are (otherwise recomputed,
        and ``changed_corners`` counts corners that turned by more than 1 degree or
        changed handedness).
    fix_nonfinite : bool, keyword-only
        Replace NaN and infinite positions, normals and UVs (envtool's one policy,
        :func:`envtool.core._shared.arrays.fix_nonfinite`) instead of refusing them.
    unwrap : bool, keyword-only
        Generate UVs with xatlas for a mesh file (OBJ, PLY, OFF).
    jobs, executor, scheduler : keyword-only
        How a batch runs (:func:`envtool.batch.run_tasks`: local processes or Dask).
    progress : bool, keyword-only
        Draw a progress bar of a batch on stderr when it is a terminal.

    Returns
    -------
    TangentsReport or TangentsBatchReport
        One input with an output that has no ``{stem}``: a :class:`TangentsReport`.
        Otherwise a :class:`TangentsBatchReport` (``results``, ``errors``, ``failed``).

    Raises
    ------
    ParameterError
        Output equal to an input, a wrong output extension, an unknown method, a batch
        without ``{stem}`` or whose outputs collide.
    MeshIOError, InvalidInputError
        With one input: unreadable or malformed input (one line naming the file),
        non-finite geometry. With several, failures are in ``errors`` instead.

    References
    ----------
    .. [1] M. Mikkelsen, "Simulation of wrinkled surfaces revisited", MSc thesis,
       University of Copenhagen, 2008.
    .. [2] The Khronos Group, "glTF 2.0 Specification", sections 3.7 (meshes) and
       3.9.3 (normal textures), and the ``KHR_texture_transform`` extension.
    """
    from envtool.core.tangents.mikktspace import TANGENT_METHODS

    if method not in TANGENT_METHODS:
        raise ParameterError(
            f"unknown tangent method {method!r}; use one of " + ", ".join(TANGENT_METHODS)
        )
    output = os.fspath(output)
    if "{ext}" not in Path(output).suffix:
        _check_output_extension(output)
    settings = TangentSettings(method, all_primitives, keep_existing, fix_nonfinite, unwrap)
    paths = input_paths(inputs, "mesh")
    if len(paths) == 1 and "{stem}" not in output:
        return tangents_file(paths[0], output, settings)
    pairs = batch_pairs(paths, output)
    outcomes = run_file_batch(
        tangents_file,
        pairs,
        settings,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        progress=progress,
        label="tangents",
    )
    return TangentsBatchReport(*split_outcomes(pairs, outcomes))


def tangents_file(input: str, output: str, settings: TangentSettings) -> TangentsReport:
    """Add tangents to one scene with validated ``settings``; bad input raises, writes nothing."""
    from envtool.errors import MeshIOError
    from envtool.io.atomic import check_writable, refuse_overwriting_inputs
    from envtool.io.gltf import write_document
    from envtool.io.gltf.prune import prune_unused

    s = settings
    input_path, output_path = Path(os.fspath(input)), Path(os.fspath(output))
    _check_output_extension(str(output_path))
    refuse_overwriting_inputs([output_path], [input_path])
    if not input_path.is_file():
        raise MeshIOError("no such file; check the path", path=str(input_path))
    check_writable(output_path, error_class=MeshIOError)
    document, every_primitive = _read(input_path, s.unwrap)
    every_primitive = every_primitive or s.all_primitives
    doc = document.json
    report = TangentsReport(str(input_path), str(output_path), s.method)
    for m, mesh in enumerate(doc.get("meshes", [])):
        for p, prim in enumerate(mesh.get("primitives", [])):
            report.primitives.append(
                _one(
                    document,
                    m,
                    p,
                    prim,
                    s.method,
                    every_primitive,
                    s.keep_existing,
                    s.fix_nonfinite,
                )
            )
    if report.with_tangents:
        prune_unused(document)
    report.files_written = [str(f) for f in write_document(document, output_path)]
    report.scene = {name: len(doc.get(name, [])) for name in _SCENE_ARRAYS}
    return report


def _one(document, m, p, prim, method, every_primitive, keep_existing, fix_nonfinite):
    mode = prim.get("mode", 4)
    if mode != 4:
        return PrimitiveOutcome(m, p, "untouched", reason=f"mode {mode} is not triangles")
    wanted = normal_texture_uv(document.json, prim)
    has_tangent = "TANGENT" in prim["attributes"]
    if wanted is None and not every_primitive:
        return PrimitiveOutcome(m, p, "untouched", reason="its material has no normal texture")
    if has_tangent and keep_existing:
        return PrimitiveOutcome(m, p, "kept", reason="it has TANGENT (--keep-existing)")
    texcoord, transform = wanted if wanted is not None else (0, None)
    return edit_primitive(
        document,
        m,
        p,
        texcoord=texcoord,
        transform=transform,
        method=method,
        fix_nonfinite_values=fix_nonfinite,
    )
