"""``envtool preview``: render assets on the CPU and turn each render into a verdict.

:func:`preview_cube`, :func:`preview_normals` and :func:`preview_tangents` are what
``envtool preview cube|normals|tangents`` run; each returns a report whose
``as_dict()`` is the command's ``--json`` and which carries the contact sheet.
See ``docs/preview.md``.
"""

from envtool.pipelines.preview.cube import PreviewCubeReport, preview_cube
from envtool.pipelines.preview.normals import PreviewNormalsReport, preview_normals
from envtool.pipelines.preview.tangents import PreviewTangentsReport, preview_tangents

__all__ = [
    "PreviewCubeReport",
    "PreviewNormalsReport",
    "PreviewTangentsReport",
    "preview_cube",
    "preview_normals",
    "preview_tangents",
]
