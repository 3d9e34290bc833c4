"""The configuration of ``envtool check``: which settings apply to which asset.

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
    skip_rules = ["latlong.poles"]   # rule names (envtool.core.check.RULES)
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

Every value is type-checked when the file is read, and a wrong one is one line
naming the file, the table and the key (``assets = 5``, a threshold of 0
where the rule needs a positive number, an unknown rule name).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from envtool.errors import ParameterError

__all__ = [
    "CheckConfig",
    "DEFAULT_SETTINGS",
    "find_config",
    "load_config",
    "glob_to_regex",
    "matches_pattern",
]

NORMAL_CONVENTIONS = ("opengl", "directx")

#: Thresholds that are ratios or angles: 0 would make the rule impossible to pass.
POSITIVE_THRESHOLDS = (
    "cube.seams",
    "cube.seams.corner",
    "latlong.seam",
    "latlong.poles",
    "normal.convention",
    "normal.convention.undetermined",
    "mesh.tangent_mikktspace.angle_deg",
)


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
            if matches_pattern(entry["pattern"], rel):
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
        return any(matches_pattern(p, rel) for p in self.exclude)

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


def matches_pattern(pattern: str, rel: str) -> bool:
    """Whether a configuration pattern matches a path relative to the configuration's folder."""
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

    from envtool.core.check import DEFAULT_THRESHOLDS, KINDS, RULES

    if path is None:
        return CheckConfig()
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError) as exc:
        raise ParameterError(f"{path}: cannot read the configuration ({exc})") from None
    if path.name == "pyproject.toml":
        table = data
        for key in ("tool", "envtool", "check"):
            table = table.get(key, {}) if isinstance(table, dict) else table
        where = "[tool.envtool.check]"
    else:
        table = data.get("check", data)
        where = "[check]" if "check" in data else "top level"
    if not isinstance(table, dict):
        raise ParameterError(f"{path}: {where} must be a table of settings; got {table!r}")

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
                        or (number == 0 and name in POSITIVE_THRESHOLDS)
                    ):
                        least = "> 0" if name in POSITIVE_THRESHOLDS else ">= 0"
                        raise ParameterError(
                            f"{path}: {context} threshold {name} must be a finite number "
                            f"{least}; got {number!r}"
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
    assets = table.get("assets", [])
    if not isinstance(assets, list):
        raise ParameterError(
            f"{path}: {where} assets must be a list of tables ([[...assets]] entries, each "
            f'with pattern = "..."); got {assets!r}'
        )
    entries = []
    for i, entry in enumerate(assets):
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
