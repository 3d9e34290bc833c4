"""Finding what ``envtool check`` checks: files, folders, globs and cube face sets.

:func:`find_assets` takes files, folders (walked recursively, hidden entries
and ``node_modules`` left out, each real folder once) and globs
(``textures/**/*.png``). What it finds is a :class:`CheckTask`:

- a cube face set, found by :func:`envtool.io.cube_faces.find_face_sets` in every
  folder (``px.png`` ... ``nz.png``, ``sky_posx.png`` ..., ``venice_+x.exr``
  ..., several per folder): one cube asset, shown as its ``{face}`` template
  (or as the folder, for bare face names); its files are not looked at again.
  A set with a face missing is a cube that fails, naming the missing face;
- an image file (``.exr .hdr .png .tif .tiff .jpg .jpeg``): its kind is decided
  when it is checked (:func:`envtool.core.check.kinds.detect_image_kind`);
- a mesh file (``.gltf .glb .obj .ply .off``);
- a KTX2 or DDS cube container (``.ktx2 .dds``), where :mod:`envtool.io.ktx2`
  and :mod:`envtool.io.dds` exist to read it: a cube (its level 0 is checked);
- anything else is *skipped*, not failed, with the reason: a glTF's ``.bin``
  buffer, licence and read-me texts, ``.usda`` scenes, ``.mtl`` materials, ...

A folder that cannot be listed (no permission) is an asset in error, named,
and the walk goes on.
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass, field
from pathlib import Path

from envtool.errors import ParameterError
from envtool.io.check_config import CheckConfig
from envtool.io.cubes import IMAGE_EXTENSIONS, find_face_sets

__all__ = [
    "IMAGE_EXTENSIONS",
    "MESH_EXTENSIONS",
    "CONTAINER_READERS",
    "CheckTask",
    "container_reader",
    "find_assets",
]

MESH_EXTENSIONS = (".obj", ".ply", ".off", ".gltf", ".glb")

#: Cube-map containers and the module that reads each (``read_ktx2``, ``read_dds``).
CONTAINER_READERS = {".ktx2": "envtool.io.ktx2", ".dds": "envtool.io.dds"}


def container_reader(path: str):
    """The module reading the KTX2/DDS cube container ``path`` is, or None (not one, or
    this installation has no reader for it)."""
    import importlib
    import importlib.util

    name = CONTAINER_READERS.get(os.path.splitext(path)[1].lower())
    if name is None or importlib.util.find_spec(name) is None:
        return None
    return importlib.import_module(name)


#: extensions skipped without reading, with the reason given in the report
_SKIP_REASONS = {
    ".bin": "binary buffer (of a glTF)",
    ".mtl": "material library (of an OBJ)",
    ".usda": "USD scene (not checked)",
    ".usdc": "USD scene (not checked)",
    ".usd": "USD scene (not checked)",
    ".usdz": "USD scene (not checked)",
    ".txt": "text file",
    ".md": "text file",
    ".json": "JSON file",
    ".toml": "configuration file",
}
_TEXT_NAMES = ("license", "licence", "readme", "copying", "notice", "credits", "authors")
_SKIP_DIRS = ("node_modules", "__pycache__")


@dataclass(frozen=True)
class CheckTask:
    """One asset to check: what a worker needs, and nothing heavier than paths.

    Attributes
    ----------
    path : str
        Absolute path of the file, cube folder or ``{face}`` template (workers
        may run elsewhere, on the same shared storage).
    display : str
        The path as the report shows it (as found from the command line).
    kind : str or None
        The configured (or discovered: ``"cube"`` for a face set) kind, or None
        (decided from the file).
    settings : dict
        The resolved settings of :class:`~envtool.io.check_config.CheckConfig`.
    skip_reason : str
        Non-empty for a candidate that is skipped without reading.
    problem : str
        Non-empty for a candidate known to be broken before reading (a face
        set with a face missing, a folder that cannot be listed).
    """

    path: str
    display: str
    kind: str | None = None
    settings: dict = field(default_factory=dict, hash=False, compare=False)
    skip_reason: str = ""
    problem: str = ""


def _skip_reason(path: Path) -> str:
    ext = path.suffix.lower()
    if ext in IMAGE_EXTENSIONS or ext in MESH_EXTENSIONS:
        return ""
    if ext in CONTAINER_READERS:
        if container_reader(str(path)) is not None:
            return ""
        return f"{ext} cube container: this envtool has no reader for it"
    stem = path.stem.lower()
    if any(stem.startswith(n) for n in _TEXT_NAMES):
        return "licence or read-me text"
    return _SKIP_REASONS.get(ext, f"not an asset kind envtool checks ({ext or 'no extension'})")


def _display(path: str, given: str, given_path: str) -> str:
    if path == given_path:
        return given
    rel = os.path.relpath(path, given_path)
    if rel.startswith(".."):
        return path
    return os.path.join(given, rel) if rel != "." else given


def _walk(folder: str, seen: set):
    # (path, is_cube, problem) for every candidate under ``folder``, sorted, each
    # real folder once (symbolic-link loops end).
    real = os.path.realpath(folder)
    if real in seen:
        return
    seen.add(real)
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        yield folder, False, f"cannot list the folder ({reason}); check its permissions"
        return
    files, folders = [], []
    for entry in entries:
        if entry.name.startswith(".") or entry.name in _SKIP_DIRS:
            continue
        try:
            if entry.is_dir():
                folders.append(entry.path)
            elif entry.is_file():
                files.append(entry.name)
        except OSError:
            continue
    sets, used = find_face_sets(folder, files)
    for face_set in sets:
        problem = "" if face_set.complete else _missing(face_set)
        path = folder if face_set.bare and len(sets) == 1 else face_set.template
        yield path, True, problem
    for name in files:
        if name not in used:
            yield os.path.join(folder, name), False, ""
    for sub in folders:
        yield from _walk(sub, seen)


def _missing(face_set) -> str:
    from envtool.core.conventions import FACE_NAMES

    names = ", ".join(
        f"{FACE_NAMES[f]} ({os.path.basename(face_set.path(f))})" for f in face_set.missing
    )
    return f"the cube lacks face(s) {names}; a cube needs all six"


def find_assets(paths, config: CheckConfig | None = None) -> list[CheckTask]:
    """Every candidate under ``paths``, in a deterministic order.

    Parameters
    ----------
    paths : sequence of str
        Files, folders (recursive), ``{face}`` cube templates, or globs
        (``*``, ``?``, ``[...]``, ``**``).
    config : CheckConfig, optional

    Returns
    -------
    list of CheckTask
        Sorted by display path, each asset once (the first spelling wins);
        skipped candidates carry a ``skip_reason``; excluded paths are left out.

    Raises
    ------
    ParameterError
        A path that does not exist, or a glob that matches nothing.
    """
    config = config or CheckConfig()
    found: dict[str, CheckTask] = {}

    def add(path: str, display: str, is_cube: bool = False, problem: str = ""):
        absolute = os.path.abspath(path)
        if absolute in found or config.excluded(absolute):
            return
        kind, settings = config.settings_for(absolute)
        is_dir = os.path.isdir(absolute)
        reason = "" if is_cube or is_dir or problem else _skip_reason(Path(absolute))
        if kind is None and (
            is_cube or (not reason and Path(absolute).suffix.lower() in CONTAINER_READERS)
        ):
            kind = "cube"
        found[absolute] = CheckTask(absolute, display, kind, settings, reason, problem)

    for given in paths:
        given = os.fspath(given)
        if "{face}" in given:
            add(given, given, True)
            continue
        if glob.has_magic(given) and not os.path.exists(given):
            matches = sorted(glob.glob(given, recursive=True))
            if not matches:
                raise ParameterError(f"{given}: the pattern matches no file; check the path")
            targets = [(m, m) for m in matches]
        else:
            if not os.path.lexists(given):
                raise ParameterError(f"{given}: no such file or folder")
            targets = [(given, given)]
        for target, display in targets:
            if os.path.isdir(target):
                for path, is_cube, problem in _walk(target, set()):
                    add(path, _display(path, display, target), is_cube, problem)
            else:
                add(target, display)
    return sorted(found.values(), key=lambda t: (t.display, t.path))
