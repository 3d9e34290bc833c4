"""What kind of asset an image is, from its name, shape and content.

Names count as evidence: a file named like a normal map (:data:`NORMAL_NAME`:
``normal``, ``nrm``, ``_n.``, ``NormalGL``, ``NormalDX``, as Substance,
ambientCG, Poly Haven and Unreal name them) is judged as one, so that a broken
map (channels swapped, a height map saved under the normal map's name) fails
with the reason instead of being skipped. Otherwise an 8/16-bit image whose
content is a normal map (:func:`envtool.core.check.normals.normal_content`) is
one; then the cube layouts by aspect ratio (4:3, 3:4, 6:1, 1:6), then
lat-long (2:1).
"""

from __future__ import annotations

import re

import numpy as np

from envtool.core.check.normals import normal_content
from envtool.core.cube.layouts import layout_from_shape

__all__ = ["NORMAL_NAME", "named_like_normal_map", "detect_image_kind"]

#: File names (without folders) that say "normal map".
NORMAL_NAME = re.compile(r"normal|nrm|nor(?:mal)?_?(?:gl|dx)|[_\-.]n\.[a-z0-9]+$", re.IGNORECASE)


def named_like_normal_map(name: str) -> bool:
    """Whether a file name (the last path component is looked at) names a normal map."""
    base = re.split(r"[\\/]", str(name))[-1]
    return NORMAL_NAME.search(base) is not None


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
