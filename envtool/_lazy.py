"""Names of a package imported from their modules on first use (PEP 562).

``import envtool`` and ``import envtool.pipelines.preview`` import nothing
heavy: each exported name is looked up in its module the first time it is
used, and kept in the package's namespace from then on.
"""

from __future__ import annotations

import importlib


def lazy_exports(namespace: dict, exports: dict[str, str]):
    """The ``__getattr__`` and ``__dir__`` of a package whose ``exports`` map names to modules.

    Parameters
    ----------
    namespace : dict
        The package's ``globals()``; a name, once imported, is stored there.
    exports : dict
        Exported name -> the dotted name of the module that defines it.
    """
    package = namespace["__name__"]

    def __getattr__(name: str):
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*namespace, *exports})

    return __getattr__, __dir__
