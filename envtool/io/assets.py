"""Finding the assets ``envtool check`` checks, their kind, their configuration,
and checking one of them.

Finding
-------
:func:`find_assets` takes files, folders (walked recursively, hidden entries
and ``node_modules`` left out) and globs (``textures/**/*.png``). What it
finds is a *candidate*:

- an image file (``.exr .hdr .png .tif .tiff .jpg .jpeg``): its kind is decided
  from its pixels when it is checked (see below);
- a mesh file (``.gltf .glb .obj .ply .off``);
- a folder holding six face files named by a face token (``px nx py ny pz nz``,
  ``posx ... negz``, ``right ... back``): one cube asset, and the six files
  are not looked at again on their own;
- anything else is *skipped*, not failed, with the reason: a glTF's ``.bin``
  buffer, licence and read-me texts, ``.usda`` scenes, ``.mtl`` materials, ...

Kinds
-----
``cube`` (a face folder, or an image in a cross or strip layout: 4:3, 3:4,
6:1, 1:6), ``latlong`` (an image of 2:1), ``normal`` (an integer image whose
content is mostly blue with red and green about 0.5 on average; names are
not trusted: a model called "NormalTest" has a base colour map too; the
decoded length is not used to decide, since real maps are often far from unit
length: ambientCG's Moss002 has a median of 0.48, and ``normal.length`` is the
rule that reports it), ``mesh`` (by extension; a
mesh with neither UVs nor TANGENT is skipped, having no tangent space). An
image of none of these kinds (a base colour, a height map) is skipped. A
configured pattern's ``kind`` overrides all of this.

Configuration
-------------
``[tool.envtool.check]`` in a ``pyproject.toml``, or ``[check]`` (or the same
keys at the top level) in an ``envtool.toml``, found from the current folder
upward (the first folder holding either; ``envtool.toml`` wins in a folder)::

    [tool.envtool.check]
    normal_convention = "opengl"     # expected green channel: opengl | directx
    power_of_two = false             # also require power-of-two sizes
    sizes = [512, 1024, 2048]        # allowed sizes (cube face, lat-long height,
    max_size = 4096                  #   normal-map edges); both optional
    skip_rules = ["latlong.poles"]   # rule names (envtool.core.check.rules.RULES)
    exclude = ["build/**", "*_preview.png"]
    [tool.envtool.check.thresholds]
    "cube.seams" = 2.2
    [[tool.envtool.check.assets]]    # path patterns with their kind
    pattern = "unreal/**/*_N.png"
    kind = "normal"
    normal_convention = "directx"    # any of the keys above, for these paths only

Patterns are matched against the path relative to the configuration's folder
(``/`` separators, ``**`` any number of folders, ``*`` within one name); a
pattern without ``/`` is matched against the file name. The first matching
``[[assets]]`` entry applies.
"""

from __future__ import annotations

import glob
import math
import os
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from envtool.core.conventions import FACE_TOKEN_ALIASES
from envtool.errors import EnvtoolError, ParameterError

__all__ = [
    "IMAGE_EXTENSIONS",
    "MESH_EXTENSIONS",
    "KINDS",
    "CheckConfig",
    "CheckTask",
    "AssetReport",
    "find_config",
    "load_config",
    "find_assets",
    "check_asset",
    "colour_tags",
    "detect_image_kind",
    "glob_to_regex",
]

IMAGE_EXTENSIONS = (".exr", ".hdr", ".png", ".tif", ".tiff", ".jpg", ".jpeg")
MESH_EXTENSIONS = (".obj", ".ply", ".off", ".gltf", ".glb")
KINDS = ("cube", "latlong", "normal", "mesh")
NORMAL_CONVENTIONS = ("opengl", "directx")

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


# ---------------------------------------------------------------- configuration


@dataclass
class CheckConfig:
    """The ``[tool.envtool.check]`` settings (defaults when there is no file).

    Attributes
    ----------
    root : str or None
        The folder patterns are relative to (the configuration file's folder).
    source : str or None
        The configuration file, for messages.
    settings : dict
        Global settings: ``normal_convention``, ``power_of_two``, ``sizes``,
        ``max_size``, ``skip_rules``, ``thresholds``.
    exclude : list of str
        Patterns of paths not to check (not reported at all).
    assets : list of dict
        ``[[assets]]`` entries: ``pattern``, optional ``kind`` and any setting.
    """

    root: str | None = None
    source: str | None = None
    settings: dict = field(default_factory=dict)
    exclude: list = field(default_factory=list)
    assets: list = field(default_factory=list)

    def settings_for(self, path: str) -> tuple[str | None, dict]:
        """``(kind or None, settings)`` for one asset path (absolute)."""
        merged = {**DEFAULT_SETTINGS, **self.settings}
        merged["thresholds"] = dict(self.settings.get("thresholds", {}))
        merged["skip_rules"] = list(self.settings.get("skip_rules", []))
        kind = None
        rel = self._relative(path)
        for entry in self.assets:
            if _matches(entry["pattern"], rel):
                kind = entry.get("kind")
                for key, value in entry.items():
                    if key in ("pattern", "kind"):
                        continue
                    if key == "thresholds":
                        merged["thresholds"].update(value)
                    elif key == "skip_rules":
                        merged["skip_rules"].extend(value)
                    else:
                        merged[key] = value
                break
        return kind, merged

    def excluded(self, path: str) -> bool:
        rel = self._relative(path)
        return any(_matches(p, rel) for p in self.exclude)

    def _relative(self, path: str) -> str:
        p = Path(os.path.abspath(path))
        if self.root:
            try:
                return p.relative_to(self.root).as_posix()
            except ValueError:
                pass
        return p.as_posix()


DEFAULT_SETTINGS = {
    "normal_convention": "opengl",
    "power_of_two": False,
    "sizes": None,
    "max_size": None,
    "skip_rules": [],
    "thresholds": {},
}

_SETTING_TYPES = {
    "normal_convention": str,
    "power_of_two": bool,
    "sizes": list,
    "max_size": int,
    "skip_rules": list,
    "thresholds": dict,
}


def glob_to_regex(pattern: str) -> re.Pattern:
    """A compiled regex for a path pattern: ``**`` any folders, ``*`` and ``?`` within a name."""
    out = []
    i = 0
    while i < len(pattern):
        c = pattern[i]
        if pattern.startswith("**/", i):
            out.append("(?:.*/)?")
            i += 3
            continue
        if pattern.startswith("**", i):
            out.append(".*")
            i += 2
            continue
        if c == "*":
            out.append("[^/]*")
        elif c == "?":
            out.append("[^/]")
        else:
            out.append(re.escape(c))
        i += 1
    return re.compile("".join(out) + r"\Z")


def _matches(pattern: str, rel: str) -> bool:
    pattern = pattern.replace("\\", "/")
    if pattern.startswith("./"):
        pattern = pattern[2:]
    target = rel if "/" in pattern else rel.rsplit("/", 1)[-1]
    return glob_to_regex(pattern).match(target) is not None


def find_config(start: str | os.PathLike | None = None) -> Path | None:
    """The configuration file that applies in ``start`` (default: the current folder).

    Walks up from ``start``: in each folder ``envtool.toml`` first, then a
    ``pyproject.toml`` that has a ``[tool.envtool.check]`` table.
    """
    import tomllib

    folder = Path(os.path.abspath(start or os.getcwd()))
    for d in (folder, *folder.parents):
        candidate = d / "envtool.toml"
        if candidate.is_file():
            return candidate
        candidate = d / "pyproject.toml"
        if candidate.is_file():
            try:
                data = tomllib.loads(candidate.read_text(encoding="utf-8"))
            except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError):
                continue
            if "check" in data.get("tool", {}).get("envtool", {}):
                return candidate
    return None


def load_config(path: str | os.PathLike | None) -> CheckConfig:
    """Read a configuration file (see the module docstring); None gives the defaults.

    Raises
    ------
    ParameterError
        Unreadable TOML, an unknown key, kind, convention or rule, a value of
        the wrong type (the message names the file and the key).
    """
    import tomllib

    from envtool.core.check.rules import DEFAULT_THRESHOLDS, RULES

    if path is None:
        return CheckConfig()
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError) as exc:
        raise ParameterError(f"{path}: cannot read the configuration ({exc})") from None
    if path.name == "pyproject.toml":
        table = data.get("tool", {}).get("envtool", {}).get("check", {})
        where = "[tool.envtool.check]"
    else:
        table = data.get("check", data)
        where = "[check]" if "check" in data else "top level"

    def check_settings(entry: dict, context: str, allowed_extra=()) -> dict:
        out = {}
        for key, value in entry.items():
            if key in allowed_extra:
                continue
            if key not in _SETTING_TYPES:
                raise ParameterError(
                    f"{path}: unknown key {key!r} in {context}; use one of "
                    + ", ".join(sorted((*_SETTING_TYPES, *allowed_extra)))
                )
            want = _SETTING_TYPES[key]
            if not isinstance(value, want) or (want is int and isinstance(value, bool)):
                raise ParameterError(
                    f"{path}: {context} {key} must be a {want.__name__}; got {value!r}"
                )
            if key == "normal_convention" and value not in NORMAL_CONVENTIONS:
                raise ParameterError(
                    f"{path}: {context} normal_convention {value!r} is not one of "
                    + ", ".join(NORMAL_CONVENTIONS)
                )
            if key == "skip_rules":
                unknown = [r for r in value if r not in RULES]
                if unknown:
                    raise ParameterError(
                        f"{path}: {context} skip_rules names unknown rule(s) "
                        f"{', '.join(map(str, unknown))}; see docs/check-ci.md for the list"
                    )
            if key == "thresholds":
                for name, number in value.items():
                    if name not in DEFAULT_THRESHOLDS:
                        raise ParameterError(
                            f"{path}: {context} thresholds names unknown rule {name!r}"
                        )
                    if (
                        not isinstance(number, (int, float))
                        or isinstance(number, bool)
                        or not math.isfinite(number)
                        or number < 0
                    ):
                        raise ParameterError(
                            f"{path}: {context} threshold {name} must be a number >= 0; "
                            f"got {number!r}"
                        )
            if key == "sizes" and not all(isinstance(s, int) and s > 0 for s in value):
                raise ParameterError(f"{path}: {context} sizes must be positive integers")
            out[key] = value
        return out

    extra = ("exclude", "assets")
    settings = check_settings({k: v for k, v in table.items() if k not in extra}, where)
    exclude = table.get("exclude", [])
    if not isinstance(exclude, list) or not all(isinstance(p, str) for p in exclude):
        raise ParameterError(f"{path}: {where} exclude must be a list of path patterns")
    entries = []
    for i, entry in enumerate(table.get("assets", [])):
        context = f"{where} assets[{i}]"
        if not isinstance(entry, dict) or not isinstance(entry.get("pattern"), str):
            raise ParameterError(f'{path}: {context} needs a pattern = "..."')
        if "kind" in entry and entry["kind"] not in KINDS:
            raise ParameterError(
                f"{path}: {context} kind {entry['kind']!r} is not one of {', '.join(KINDS)}"
            )
        check_settings(entry, context, allowed_extra=("pattern", "kind"))
        entries.append(dict(entry))
    return CheckConfig(str(path.parent.resolve()), str(path), settings, list(exclude), entries)


# -------------------------------------------------------------------- candidates


@dataclass(frozen=True)
class CheckTask:
    """One asset to check: what a worker needs, and nothing heavier than paths.

    Attributes
    ----------
    path : str
        Absolute path of the file or cube folder (workers may run elsewhere,
        on the same shared storage).
    display : str
        The path as the report shows it (as found from the command line).
    kind : str or None
        The configured kind, or None (decided from the file).
    settings : dict
        The resolved settings of :class:`CheckConfig` for this asset.
    skip_reason : str
        Non-empty for a candidate that is skipped without reading.
    """

    path: str
    display: str
    kind: str | None = None
    settings: dict = field(default_factory=dict, hash=False, compare=False)
    skip_reason: str = ""


def _cube_folder(folder: Path) -> bool:
    faces = set()
    for entry in folder.iterdir():
        stem, ext = os.path.splitext(entry.name)
        if (
            entry.is_file()
            and ext.lower() in IMAGE_EXTENSIONS
            and stem.lower() in FACE_TOKEN_ALIASES
        ):
            faces.add(FACE_TOKEN_ALIASES[stem.lower()])
    return len(faces) == 6


def _skip_reason(path: Path) -> str:
    ext = path.suffix.lower()
    if ext in IMAGE_EXTENSIONS or ext in MESH_EXTENSIONS:
        return ""
    stem = path.stem.lower()
    if any(stem.startswith(n) for n in _TEXT_NAMES):
        return "licence or read-me text"
    return _SKIP_REASONS.get(ext, f"not an asset kind envtool checks ({ext or 'no extension'})")


def _display(path: Path, given: str, given_path: Path) -> str:
    if path == given_path:
        return given
    try:
        return os.path.join(given, path.relative_to(given_path).as_posix())
    except ValueError:
        return str(path)


def _walk(folder: Path, seen: set | None = None):
    # Files and cube folders under ``folder``, hidden entries left out, sorted;
    # each real folder once (symbolic-link loops end).
    seen = set() if seen is None else seen
    real = os.path.realpath(folder)
    if real in seen:
        return
    seen.add(real)
    cube = _cube_folder(folder)
    if cube:
        yield folder, True
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith(".") or entry.name in _SKIP_DIRS:
            continue
        if entry.is_dir():
            yield from _walk(entry, seen)
        elif entry.is_file():
            stem, ext = os.path.splitext(entry.name)
            if cube and ext.lower() in IMAGE_EXTENSIONS and stem.lower() in FACE_TOKEN_ALIASES:
                continue  # a face of the cube already yielded
            yield entry, False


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

    def add(p: Path, display: str, is_cube_folder: bool = False):
        absolute = os.path.abspath(p)
        if absolute in found or config.excluded(absolute):
            return
        kind, settings = config.settings_for(absolute)
        reason = "" if is_cube_folder or p.is_dir() else _skip_reason(p)
        if is_cube_folder and kind is None:
            kind = "cube"
        found[absolute] = CheckTask(absolute, display, kind, settings, reason)

    for given in paths:
        given = os.fspath(given)
        if "{face}" in given:
            add(Path(given), given, True)
            continue
        if glob.has_magic(given) and not os.path.exists(given):
            matches = sorted(glob.glob(given, recursive=True))
            if not matches:
                raise ParameterError(f"{given}: the pattern matches no file; check the path")
            targets = [(Path(m), m) for m in matches]
        else:
            if not os.path.exists(given):
                raise ParameterError(f"{given}: no such file or folder")
            targets = [(Path(given), given)]
        for target, display in targets:
            if target.is_dir():
                for entry, is_cube in _walk(target):
                    add(entry, _display(entry, display, target), is_cube)
            else:
                add(target, display)
    return sorted(found.values(), key=lambda t: (t.display, t.path))


# ------------------------------------------------------------------------ checking


@dataclass(frozen=True)
class AssetReport:
    """What ``check`` found for one asset.

    Attributes
    ----------
    path : str
        As displayed (:attr:`CheckTask.display`).
    kind : str
        ``cube``, ``latlong``, ``normal``, ``mesh``, or ``""`` when skipped or
        unreadable before its kind was known.
    status : {"passed", "failed", "skipped", "error"}
        ``failed``: a rule of severity error failed; ``error``: the file could
        not be read (counts as a failure); ``skipped``: no asset.
    results : tuple of RuleResult
    message : str
        Why it was skipped, what the error was, or a description of the asset.
    """

    path: str
    kind: str
    status: str
    results: tuple = ()
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status in ("passed", "skipped")

    def as_dict(self) -> dict:
        return {
            "path": self.path,
            "kind": self.kind,
            "status": self.status,
            "message": self.message,
            "rules": [r.as_dict() for r in self.results],
        }


def _status(results) -> str:
    return "failed" if any(not r.passed and r.severity == "error" for r in results) else "passed"


def colour_tags(path: str | os.PathLike) -> list[str]:
    """Colour-space tags in an image file that would make a loader decode it.

    PNG: the ``sRGB``, ``gAMA``, ``iCCP`` and ``cHRM`` chunks before the
    image data. JPEG: an ICC profile (APP2 ``ICC_PROFILE``). Other formats:
    none looked for (empty list).
    """
    p = Path(path)
    ext = p.suffix.lower()
    tags: list[str] = []
    try:
        with open(p, "rb") as f:
            if ext == ".png":
                if f.read(8) != b"\x89PNG\r\n\x1a\n":
                    return tags
                while True:
                    head = f.read(8)
                    if len(head) < 8:
                        break
                    length, ctype = struct.unpack(">I4s", head)
                    name = ctype.decode("latin-1")
                    if name in ("IDAT", "IEND"):
                        break
                    if name in ("sRGB", "gAMA", "iCCP", "cHRM"):
                        tags.append(name)
                    f.seek(length + 4, os.SEEK_CUR)
            elif ext in (".jpg", ".jpeg"):
                if f.read(2) != b"\xff\xd8":
                    return tags
                while True:
                    marker = f.read(4)
                    if len(marker) < 4 or marker[0] != 0xFF:
                        break
                    kind, length = marker[1], struct.unpack(">H", marker[2:])[0]
                    if kind in (0xDA, 0xD9):  # start of scan / end of image
                        break
                    body = f.read(length - 2)
                    if kind == 0xE2 and body.startswith(b"ICC_PROFILE\0"):
                        if "ICC profile" not in tags:
                            tags.append("ICC profile")
    except OSError:
        return tags
    return tags


def detect_image_kind(
    pixels: np.ndarray, *, is_float: bool, name: str = ""
) -> tuple[str | None, str]:
    """The kind of an image from its shape and content: ``(kind or None, why)``.

    Parameters
    ----------
    pixels : ndarray, shape ``(H, W, C)``, float32, the file's numbers (data)
    is_float : bool
        A float file (never a normal map by content).
    name : str
        File name (unused: names are not trusted).

    Notes
    -----
    Normal map: an integer file with at least 3 channels where, on a sample of
    about 65k texels, blue is the largest channel on 90 % of them, the mean
    blue is at least 0.6 and the mean red and green are within 0.1 of 0.5
    (the average normal of a surface points up).
    Then cube layouts by aspect ratio, then lat-long (2:1).
    """
    from envtool.core.cube.layouts import layout_from_shape

    h, w, c = pixels.shape
    if not is_float and c >= 3:
        step = max(1, int(math.sqrt(h * w / 65536)))
        s = pixels[::step, ::step, :3].reshape(-1, 3).astype(np.float64)
        mean = s.mean(axis=0)
        blue_most = np.mean((s[:, 2] >= s[:, 0]) & (s[:, 2] >= s[:, 1]))
        if (
            blue_most >= 0.9
            and mean[2] >= 0.6
            and abs(mean[0] - 0.5) < 0.1
            and abs(mean[1] - 0.5) < 0.1
        ):
            return "normal", "mostly blue, red and green about 0.5"
    layout = layout_from_shape(h, w)
    if layout is not None:
        return "cube", layout
    if w == 2 * h:
        return "latlong", "2:1"
    return None, (
        f"an image of {w}x{h} that is no cube layout, not 2:1 and not a normal map "
        "(a colour or height texture?)"
    )


def _settings_thresholds(settings: dict) -> dict:
    return dict(settings.get("thresholds") or {})


def check_asset(task: CheckTask) -> AssetReport:
    """Read one asset, decide its kind if not configured, and run its rules.

    Runs in a worker process (local or Dask): it gets paths and settings,
    reads the file itself, and returns a small :class:`AssetReport` (no pixels).
    Errors reading the file become a report with status ``error``.
    """
    if task.skip_reason:
        return AssetReport(task.display, "", "skipped", (), task.skip_reason)
    try:
        return _check(task)
    except EnvtoolError as exc:
        message = exc.message if exc.path in (None, task.path) else str(exc)
        return AssetReport(task.display, task.kind or "", "error", (), message)


def _check(task: CheckTask) -> AssetReport:
    from envtool.core.check import rules

    s = task.settings or DEFAULT_SETTINGS
    skip = set(s.get("skip_rules") or ())
    thresholds = _settings_thresholds(s)
    size_opts = {"sizes": s.get("sizes"), "max_size": s.get("max_size")}
    path = task.path
    ext = Path(path).suffix.lower()
    is_dir = os.path.isdir(path) or "{face}" in path

    if task.kind == "mesh" or (task.kind is None and ext in MESH_EXTENSIONS):
        return _check_mesh(task, skip, thresholds)

    if is_dir or task.kind == "cube":
        return _check_cube(task, s, skip, thresholds, size_opts)

    from envtool.io.images import read_image

    image = read_image(path, colorspace="data")
    kind, why = (
        (task.kind, "configured")
        if task.kind
        else detect_image_kind(image.pixels, is_float=image.is_float, name=path)
    )
    if kind is None:
        return AssetReport(task.display, "", "skipped", (), why)
    desc = (
        f"{image.width}x{image.height}, {image.channels} ch, {image.bits}-bit"
        f"{' float' if image.is_float else ''}"
    )
    if kind == "normal":
        results = rules.normal_map_rules(
            image.pixels,
            bits=image.bits,
            colour_tags=colour_tags(path),
            expected=s.get("normal_convention", "opengl"),
            power_of_two=bool(s.get("power_of_two")),
            thresholds=thresholds,
            skip=skip,
            **size_opts,
        )
        return AssetReport(
            task.display, kind, _status(results), tuple(results), f"normal map ({desc}; {why})"
        )
    if kind == "cube":
        return _check_cube(task, s, skip, thresholds, size_opts)
    # lat-long: linear colour (8/16-bit files are sRGB-decoded)
    if not image.is_float:
        image = read_image(path, colorspace="auto")
    results = rules.latlong_rules(
        image.pixels,
        alpha_channel=image.alpha_channel,
        thresholds=thresholds,
        skip=skip,
        **size_opts,
    )
    if s.get("power_of_two") and "latlong.power_of_two" not in skip:
        results.insert(1, rules.rule_power_of_two("latlong", image.height))
    return AssetReport(
        task.display, kind, _status(results), tuple(results), f"lat-long map ({desc})"
    )


def _check_cube(task, s, skip, thresholds, size_opts) -> AssetReport:
    from envtool.core.check import rules
    from envtool.errors import InvalidInputError
    from envtool.io.cubes import read_cube

    try:
        cube = read_cube(task.path, colorspace="auto")
    except InvalidInputError as exc:
        shapes = _face_shapes(task.path)
        if shapes is None or "cube.faces_square" in skip:
            raise
        square = rules.rule_cube_faces_square(shapes)
        if square.passed:
            raise
        return AssetReport(task.display, "cube", "failed", (square,), exc.message)
    face_shapes = None
    if cube.layout == "faces":
        face_shapes = [cube.faces.shape[1:3]] * 6
    results = rules.cube_rules(
        cube.faces,
        face_shapes=face_shapes,
        alpha_channel=cube.alpha_channel,
        power_of_two=bool(s.get("power_of_two")),
        thresholds=thresholds,
        skip=skip,
        **size_opts,
    )
    depth = f"{cube.bits}-bit{' float' if cube.is_float else ''}"
    return AssetReport(
        task.display,
        "cube",
        _status(results),
        tuple(results),
        f"cube map ({cube.layout}, {cube.size}x{cube.size} faces, {depth})",
    )


def _face_shapes(spec: str):
    # (h, w) of each face file of a face folder, from the headers; None if not a face folder.
    if not os.path.isdir(spec):
        return None
    import OpenImageIO as oiio

    shapes: dict[int, tuple[int, int]] = {}
    for entry in sorted(Path(spec).iterdir()):
        stem, ext = os.path.splitext(entry.name)
        if ext.lower() in IMAGE_EXTENSIONS and stem.lower() in FACE_TOKEN_ALIASES:
            inp = oiio.ImageInput.open(str(entry))
            if inp is None:
                oiio.geterror()
                return None
            spec_ = inp.spec()
            shapes.setdefault(FACE_TOKEN_ALIASES[stem.lower()], (spec_.height, spec_.width))
            inp.close()
    if len(shapes) != 6:
        return None
    return [shapes[f] for f in range(6)]


def _check_mesh(task, skip, thresholds) -> AssetReport:
    from envtool.core.check import rules
    from envtool.io.meshes import GLTF_EXTENSIONS, load_mesh, read_gltf

    path = task.path
    tangents = None
    if Path(path).suffix.lower() in GLTF_EXTENSIONS:
        prims = read_gltf(path)
        if not prims:
            return AssetReport(task.display, "mesh", "skipped", (), "no triangle primitives")
        pos, nrm, uvs, tan, faces = [], [], [], [], []
        offset = 0
        for p in prims:
            a = p.attributes
            pos.append(a["POSITION"])
            nrm.append(a.get("NORMAL"))
            uv = a.get("TEXCOORD_0")
            uvs.append(None if uv is None else np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1))
            tan.append(a.get("TANGENT"))
            faces.append(p.faces + offset)
            offset += len(a["POSITION"])
        positions = np.concatenate(pos)
        faces_all = np.concatenate(faces)
        normals = np.concatenate(nrm) if all(n is not None for n in nrm) else None
        uv_all = np.concatenate(uvs) if all(u is not None for u in uvs) else None
        tangents = np.concatenate(tan) if all(t is not None for t in tan) else None
        missing_some = tangents is None and any(t is not None for t in tan)
    else:
        mesh = load_mesh(path)
        positions, normals, uv_all, faces_all = mesh.positions, mesh.normals, mesh.uvs, mesh.faces
        missing_some = False
    if uv_all is None and tangents is None:
        return AssetReport(
            task.display,
            "mesh",
            "skipped",
            (),
            "a mesh without UVs or TANGENT has no tangent space to check",
        )
    results = rules.mesh_rules(
        positions, normals, uv_all, faces_all, tangents, thresholds=thresholds, skip=skip
    )
    desc = f"mesh ({len(faces_all)} triangles, {len(positions)} vertices"
    desc += ", TANGENT on some primitives only)" if missing_some else ")"
    return AssetReport(task.display, "mesh", _status(results), tuple(results), desc)
