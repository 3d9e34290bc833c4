"""``envtool preview``: render assets on the CPU and turn each render into a verdict.

:func:`preview_cube`, :func:`preview_normals` and :func:`preview_tangents` are what
``envtool preview cube|normals|tangents`` run; each returns a report whose
``as_dict()`` is the command's ``--json`` and which carries the contact sheet.
See ``docs/preview.md``. Each name is imported from its module on first use, so
that one command does not import the other two.
"""

from __future__ import annotations

from envtool._lazy import lazy_exports

#: exported name -> the module that defines it
_EXPORTS = {
    "PreviewCubeReport": "envtool.pipelines.preview.cube",
    "preview_cube": "envtool.pipelines.preview.cube",
    "PreviewNormalsReport": "envtool.pipelines.preview.normals",
    "preview_normals": "envtool.pipelines.preview.normals",
    "PreviewTangentsReport": "envtool.pipelines.preview.tangents",
    "preview_tangents": "envtool.pipelines.preview.tangents",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(globals(), _EXPORTS)
