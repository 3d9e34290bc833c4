"""``envtool preview``: render assets on the CPU and turn each render into a verdict.

:func:`preview_cube`, :func:`preview_normals` and :func:`preview_tangents` are what
``envtool preview cube|normals|tangents`` run; each returns a report whose
``as_dict()`` is the command's ``--json`` and which carries the contact sheet.
See ``docs/preview.md``. Each name is imported from its module on first use, so
that one command does not import the other two.
"""

from __future__ import annotations

import importlib

#: exported name -> the submodule that defines it
_EXPORTS = {
    "PreviewCubeReport": "cube",
    "preview_cube": "cube",
    "PreviewNormalsReport": "normals",
    "preview_normals": "normals",
    "PreviewTangentsReport": "tangents",
    "preview_tangents": "tangents",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    submodule = _EXPORTS.get(name)
    if submodule is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{submodule}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
