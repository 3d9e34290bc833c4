"""Names of cube face files: the one place face sets are found and face paths made.

A cube stored as six files names each by a face token, with a prefix or
without: ``{prefix}{sep}{face}`` or ``{face}``, in any naming of
:data:`envtool.core.conventions.FACE_NAMINGS` (``px``, ``posx``, ``pos_x``,
``+x``, ``right ... back``, ``rt ... bk``; docs/check.md has the table with the
orientation each implies). :func:`find_face_sets` finds every set in a folder
(several per folder, as a batch ``convert -o 'cubes/{stem}_{face}.exr'`` writes
them), :func:`cube_face_paths` resolves a folder or a ``{face}`` template to six
existing files, and :func:`face_spec_paths` makes the six output names.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from envtool.core.conventions import FACE_NAMES, FACE_NAMINGS, FACE_TOKENS
from envtool.errors import InvalidInputError

__all__ = [
    "IMAGE_EXTENSIONS",
    "FACE_SEPARATORS",
    "FaceSet",
    "find_face_sets",
    "cube_face_paths",
    "face_spec_paths",
]

#: File extensions recognised as face files in a folder (lower case).
IMAGE_EXTENSIONS = (".exr", ".hdr", ".png", ".tif", ".tiff", ".jpg", ".jpeg")

#: Separators between a prefix and a face token: ``sky_px``, ``sky-px``, ``sky.px``, ``skypx``.
FACE_SEPARATORS = ("_", "-", ".", " ", "")

#: Faces of one naming found in a folder before an incomplete set is reported as a
#: broken cube (fewer are taken as unrelated files: a lone ``top.png``).
MIN_FACES_OF_A_SET = 4


@dataclass(frozen=True)
class FaceSet:
    """Face files in one folder sharing a prefix, a separator, a naming and an extension.

    Attributes
    ----------
    folder : str
    prefix : str
        The name before the separator (``"sky"`` of ``sky_posx.png``; ``""`` for
        bare ``px.png``).
    separator : str
    naming : str
        A key of :data:`envtool.core.conventions.FACE_NAMINGS`.
    extension : str
        As spelled in the files (``".png"``).
    files : tuple
        ``(face index, path)`` of every file found, in face order.
    token_case : str
        The spelling of the tokens found: ``"lower"``, ``"upper"`` or ``"title"``.
    """

    folder: str
    prefix: str
    separator: str
    naming: str
    extension: str
    files: tuple
    token_case: str = "lower"

    @property
    def complete(self) -> bool:
        return {f for f, _ in self.files} == set(range(6))

    @property
    def missing(self) -> tuple[int, ...]:
        have = {f for f, _ in self.files}
        return tuple(f for f in range(6) if f not in have)

    def token(self, face: int) -> str:
        t = FACE_NAMINGS[self.naming][face]
        return {"upper": t.upper(), "title": t.title()}.get(self.token_case, t)

    @property
    def template(self) -> str:
        """The ``{face}`` template that names these files (what ``check`` shows)."""
        name = f"{self.prefix}{self.separator}{{face}}{self.extension}"
        return os.path.join(self.folder, name)

    def path(self, face: int) -> str:
        return os.path.join(
            self.folder, f"{self.prefix}{self.separator}{self.token(face)}{self.extension}"
        )

    def paths(self) -> list[str]:
        """The six face files in face order (only for a complete set)."""
        found = dict(self.files)
        return [found[f] for f in range(6)]


def _split_face_name(stem: str):
    # Every (prefix, separator, naming, face, case) reading of a file stem.
    lower = stem.lower()
    out = []
    for naming, tokens in FACE_NAMINGS.items():
        for face, token in enumerate(tokens):
            if not lower.endswith(token):
                continue
            head = stem[: len(stem) - len(token)]
            spelled = stem[len(head) :]
            case = "upper" if spelled.isupper() else "title" if spelled[:1].isupper() else "lower"
            if not head:
                out.append(("", "", naming, face, case))
                continue
            for sep in FACE_SEPARATORS:
                if sep and head.endswith(sep) and len(head) > len(sep):
                    out.append((head[: -len(sep)], sep, naming, face, case))
                    break
            else:
                # no separator: only the long tokens, whose start cannot be a word's end
                if len(token) >= 4 and head[-1:].isalnum():
                    out.append((head, "", naming, face, case))
    return out


def find_face_sets(folder: str | os.PathLike, names=None) -> tuple[list[FaceSet], set[str]]:
    """The cube face sets in one folder (not recursive) and the files they use.

    Parameters
    ----------
    folder : str or os.PathLike
    names : iterable of str, optional
        The file names in the folder (default: listed here).

    Returns
    -------
    (list of FaceSet, set of str)
        Complete sets, and incomplete sets of at least
        :data:`MIN_FACES_OF_A_SET` faces (reported as broken cubes), sorted by
        template; and the file names those sets hold (not assets of their own).

    Notes
    -----
    Each file joins at most one set: the reading with the most faces wins
    (``sky_px.png`` reads as prefix ``sky`` with naming ``px``; a bare ``+x.png``
    as prefix ``""``). See docs/check.md for every naming and the orientation
    it implies.
    """
    folder = os.fspath(folder)
    if names is None:
        try:
            names = os.listdir(folder)
        except OSError:
            return [], set()
    groups: dict[tuple, dict[int, list[str]]] = {}
    cases: dict[tuple, str] = {}
    readings: dict[str, list[tuple]] = {}
    for name in sorted(names):
        if name.startswith("."):
            continue
        stem, ext = os.path.splitext(name)
        if ext.lower() not in IMAGE_EXTENSIONS:
            continue
        for prefix, sep, naming, face, case in _split_face_name(stem):
            key = (prefix, sep, naming, ext)
            groups.setdefault(key, {}).setdefault(face, []).append(name)
            cases.setdefault(key, case)
            readings.setdefault(name, []).append(key)
    used: set[str] = set()
    sets = []
    # the best-filled groups first; a file already in a set joins no other
    order = sorted(groups, key=lambda k: (-len(groups[k]), k))
    for key in order:
        faces = {f: [n for n in names_ if n not in used] for f, names_ in groups[key].items()}
        faces = {f: n for f, n in faces.items() if n}
        if len(faces) < MIN_FACES_OF_A_SET:
            continue
        prefix, sep, naming, ext = key
        files = tuple((f, os.path.join(folder, faces[f][0])) for f in sorted(faces))
        sets.append(FaceSet(folder, prefix, sep, naming, ext, files, cases[key]))
        used.update(n for f in faces for n in faces[f])
    namings = list(FACE_NAMINGS)
    return sorted(sets, key=lambda s: (s.template, namings.index(s.naming))), used


def _missing_message(face_set: FaceSet) -> str:
    names = ", ".join(
        f"{FACE_NAMES[f]} ({os.path.basename(face_set.path(f))})" for f in face_set.missing
    )
    return f"the cube {face_set.template} lacks face(s) {names}; a cube needs all six"


def _folder_faces(folder: Path) -> list[str]:
    sets, _ = find_face_sets(folder)
    bare = [s for s in sets if s.prefix == ""] or sets
    if not bare:
        raise InvalidInputError(
            "the folder holds no cube faces; a cube folder holds six image files named "
            "px nx py ny pz nz (or posx ... negz, right left top bottom front back, ...; "
            "see docs/check.md)",
            path=str(folder),
        )
    complete = [s for s in bare if s.complete]
    if len(complete) > 1:
        raise InvalidInputError(
            f"the folder holds {len(complete)} cubes ("
            + ", ".join(f"{os.path.basename(s.path(0))} ..." for s in complete)
            + "); give one as a {face} template",
            path=str(folder),
        )
    if not complete:
        raise InvalidInputError(_missing_message(bare[0]), path=str(folder))
    return complete[0].paths()


def _template_faces(template: str) -> list[str]:
    folder, name = os.path.split(template)
    head, _, tail = name.partition("{face}")
    paths, missing = [], []
    for f in range(6):
        for tokens in FACE_NAMINGS.values():
            candidates = {tokens[f], tokens[f].upper(), tokens[f].title()}
            hit = next(
                (
                    os.path.join(folder, f"{head}{t}{tail}")
                    for t in sorted(candidates)
                    if os.path.isfile(os.path.join(folder, f"{head}{t}{tail}"))
                ),
                None,
            )
            if hit:
                paths.append(hit)
                break
        else:
            missing.append(f)
    if missing:
        names = ", ".join(
            f"{FACE_NAMES[f]} ({template.replace('{face}', FACE_TOKENS[f])})" for f in missing
        )
        others = ", ".join(t[missing[0]] for t in list(FACE_NAMINGS.values())[1:])
        raise InvalidInputError(
            f"missing cube face(s) {names} (also tried {others}); a cube needs all six",
            path=template,
        )
    return paths


def cube_face_paths(spec: str | os.PathLike) -> list[str]:
    """The six existing face files of a folder or ``{face}`` template, in face order.

    Raises
    ------
    InvalidInputError
        A face is missing (named), or the folder holds no cube or several.
    """
    text = os.fspath(spec)
    return _template_faces(text) if "{face}" in text else _folder_faces(Path(text))


def face_spec_paths(spec: str | os.PathLike) -> list[str]:
    """The six output file names a face spec stands for, in face order.

    ``{face}`` in ``spec`` is replaced by ``px nx py ny pz nz``; without it,
    ``_{face}`` is put before the extension (``sky.exr`` -> ``sky_px.exr`` ...).
    """
    spec = os.fspath(spec)
    if "{face}" not in spec:
        root, ext = os.path.splitext(spec)
        spec = f"{root}_{{face}}{ext}"
    return [spec.replace("{face}", t) for t in FACE_TOKENS]
