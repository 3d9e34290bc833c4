"""Names of cube face files: the one place face sets are found and face paths made.

A cube stored as six files names each by a face token, with text around it
or without: ``{prefix}{sep}{face}``, ``{face}{sep}{suffix}`` or ``{face}``, in any naming of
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

#: Characters that may stand between a face token and the rest of a name:
#: ``sky_px``, ``sky-px``, ``sky.px``, ``sky px``, ``px_sky_1024``. Tokens of four
#: or more characters (``posx``, ``right``) and the signed ones (``+x``) need none
#: on their left (``skyposx``, ``sky+x``).
FACE_SEPARATORS = ("_", "-", ".", " ")

#: Faces of one naming found in a folder before an incomplete set is reported as a
#: broken cube (fewer are taken as unrelated files).
MIN_FACES_OF_A_SET = 4

#: Namings whose tokens are ordinary words (``wall_top.png``, ``door_left.png``):
#: only a complete set of six is a cube.
WORD_NAMINGS = ("words", "short")


@dataclass(frozen=True)
class FaceSet:
    """Face files in one folder sharing the text around the token, a naming and an extension.

    Attributes
    ----------
    folder : str
    prefix, suffix : str
        The name before and after the face token (``"sky_"`` and ``""`` for
        ``sky_posx.png``, ``""`` and ``"_1024"`` for ``px_1024.exr``, both
        ``""`` for a bare ``px.png``).
    naming : str
        A key of :data:`envtool.core.conventions.FACE_NAMINGS`.
    extension : str
        As spelled in the files (``".png"``).
    files : tuple
        ``(face index, path)`` of every file found, in face order.
    token_case : str
        ``"upper"`` when the tokens are spelled in capitals (``PX``), else ``"lower"``
        (the files themselves are matched whatever their case).
    """

    folder: str
    prefix: str
    suffix: str
    naming: str
    extension: str
    files: tuple
    token_case: str = "lower"

    @property
    def complete(self) -> bool:
        return {f for f, _ in self.files} == set(range(6))

    @property
    def bare(self) -> bool:
        """Named by the token alone (``px.png``): the folder is the cube."""
        return not self.prefix and not self.suffix

    @property
    def missing(self) -> tuple[int, ...]:
        have = {f for f, _ in self.files}
        return tuple(f for f in range(6) if f not in have)

    def token(self, face: int) -> str:
        t = FACE_NAMINGS[self.naming][face]
        return t.upper() if self.token_case == "upper" else t

    @property
    def template(self) -> str:
        """The ``{face}`` template that names these files (what ``check`` shows)."""
        return os.path.join(self.folder, f"{self.prefix}{{face}}{self.suffix}{self.extension}")

    def path(self, face: int) -> str:
        name = f"{self.prefix}{self.token(face)}{self.suffix}{self.extension}"
        return os.path.join(self.folder, name)

    def paths(self) -> list[str]:
        """The six face files in face order (only for a complete set)."""
        found = dict(self.files)
        return [found[f] for f in range(6)]


def _split_face_name(stem: str):
    # Every (prefix, suffix, naming, face, case) reading of a file stem: a token
    # with a separator (or the start) on its left and one (or the end) on its right.
    lower = stem.lower()
    out = []
    for naming, tokens in FACE_NAMINGS.items():
        for face, token in enumerate(tokens):
            start = lower.find(token)
            while start >= 0:
                end = start + len(token)
                left_ok = (
                    start == 0
                    or lower[start - 1] in FACE_SEPARATORS
                    or len(token) >= 4
                    or token[0] in "+-"
                )
                right_ok = end == len(lower) or lower[end] in FACE_SEPARATORS
                if left_ok and right_ok:
                    spelled = stem[start:end]
                    case = "upper" if spelled.isupper() else "lower"
                    out.append((stem[:start], stem[end:], naming, face, case))
                start = lower.find(token, start + 1)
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
        :data:`MIN_FACES_OF_A_SET` faces (reported as broken cubes; not for the
        word namings, :data:`WORD_NAMINGS`, whose tokens name other textures
        too), sorted by template; and the file names those sets hold (not assets of their own).

    Notes
    -----
    Each file joins at most one set: the reading with the most faces wins
    (``sky_px.png`` reads as prefix ``sky_`` with naming ``px``, ``+x_1024.exr``
    as suffix ``_1024``). See docs/check.md for every naming and the orientation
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
        for prefix, suffix, naming, face, case in _split_face_name(stem):
            key = (prefix, suffix, naming, ext)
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
        need = 6 if key[2] in WORD_NAMINGS else MIN_FACES_OF_A_SET
        if len(faces) < need:
            continue
        prefix, suffix, naming, ext = key
        files = tuple((f, os.path.join(folder, faces[f][0])) for f in sorted(faces))
        sets.append(FaceSet(folder, prefix, suffix, naming, ext, files, cases[key]))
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
    bare = [s for s in sets if s.bare] or sets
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
    if "{face}" in folder:
        # {face} names a folder (out/{face}/sky.exr): exact spellings only
        def lookup(candidate: str) -> str | None:
            return candidate if os.path.isfile(candidate) else None

        def spell(token: str) -> str:
            return template.replace("{face}", token)
    else:
        head, _, tail = name.partition("{face}")
        try:
            listing = {n.lower(): n for n in sorted(os.listdir(folder or "."), reverse=True)}
        except OSError:
            listing = {}

        def lookup(candidate: str) -> str | None:
            real = listing.get(os.path.basename(candidate).lower())
            return os.path.join(folder, real) if real else None

        def spell(token: str) -> str:
            return os.path.join(folder, f"{head}{token}{tail}")

    paths, missing = [], []
    for f in range(6):
        for tokens in FACE_NAMINGS.values():
            hit = lookup(spell(tokens[f]))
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
