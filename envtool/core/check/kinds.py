"""What kind of asset an image is, from its name, shape and content.

Names count as evidence: a file named like a normal map (its texture-type
word one of :data:`NORMAL_WORDS`: ``normal``, ``nrm``, ``_n``, ``NormalGL``,
``NormalDX``, as Substance, ambientCG, Poly Haven and Unreal name them) is
judged as one, so that a broken map (channels swapped, a height map saved
under the normal map's name) fails with the reason instead of being skipped.
Otherwise an 8/16-bit image whose content is a normal map
(:func:`envtool.core.check.normals.normal_content`) is one; then the cube
layouts by aspect ratio (4:3, 3:4, 6:1, 1:6), then lat-long (2:1).
"""

from __future__ import annotations

import re

import numpy as np

from envtool.core.check.normals import normal_content
from envtool.core.cube.layouts import layout_from_shape

__all__ = ["NORMAL_WORDS", "named_like_normal_map", "detect_image_kind"]

#: The texture-type word of a normal map's file name (compared in lower case).
NORMAL_WORDS = frozenset(
    {"normal", "normals", "normalmap", "normalgl", "normaldx", "nrm", "nrml", "nor", "n"}
)
#: Words that may follow the texture type: a resolution, a convention, a format.
_TRAILING = re.compile(r"^(?:\d+k|\d+|\d+bit|gl|dx|ogl|opengl|directx|jpg|png|exr|tif|hdr)$")
_WORDS = re.compile(r"[_\-. ]+")


def named_like_normal_map(name: str) -> bool:
    """Whether a file name says "normal map": its texture-type word is one of :data:`NORMAL_WORDS`.

    The texture type is the last word of the name without extension, words split
    at ``_ - . space``, after trailing resolutions, conventions and formats
    (``1K``, ``gl``, ``dx``) are dropped: ``Chip005_1K_NormalGL.jpg``,
    ``Metal08_nrm.jpg``, ``T_Brick_N.png``, ``wood_nor_gl_1k.png`` are normal
    maps; ``NormalTangentMirrorTest_BaseColor.png`` (a model's name) and
    ``matcap_check_normal+y.exr`` are not.
    """
    base = re.split(r"[\\/]", str(name))[-1]
    stem = base.rsplit(".", 1)[0] if "." in base else base
    words = [w.lower() for w in _WORDS.split(stem) if w]
    while len(words) > 1 and _TRAILING.match(words[-1]):
        words.pop()
    return bool(words) and len(words) > (words[-1] == "n") and words[-1] in NORMAL_WORDS


def detect_image_kind(
    pixels: np.ndarray, *, is_float: bool, name: str = ""
) -> tuple[str | None, str]:
    """The kind of an image: ``(kind or None, why)``.

    Parameters
    ----------
    pixels : ndarray, shape ``(H, W, C)``, the file's numbers (data)
    is_float : bool
        A float file (never a normal map by content alone).
    name : str
        The file name; a normal-map name makes the image a normal map.

    Returns
    -------
    (str or None, str)
        ``"normal"``, ``"cube"`` (why: the layout), ``"latlong"``, or None
        with the reason it is no asset envtool checks.
    """
    h, w = pixels.shape[:2]
    c = pixels.shape[2] if pixels.ndim == 3 else 1
    if name and named_like_normal_map(name):
        return "normal", "named like a normal map"
    if not is_float and c >= 3 and normal_content(pixels)[1] == "normal map":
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
