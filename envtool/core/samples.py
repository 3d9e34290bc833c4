"""Analytic sample assets: an HDR sky, a height map with its exact normals, a mirrored mesh.

Everything here is a closed-form function of its arguments (no random state, no
files), so the samples in ``samples/`` and the fixtures of the test suite are
the same numbers wherever they are made. :mod:`envtool.io.samples` writes them.

The sky
    :func:`sky_radiance` is defined on directions, so a test can compare a
    conversion with the function itself. A Preetham-like gradient (Preetham,
    Shirley and Smits 1999, simplified to a zenith-to-horizon blend), a sun
    disc of radius :data:`SUN_RADIUS` about 10^4 times brighter than the
    median sky, a checkered ground plane (``y = -1``, contrast fading with
    distance so that it does not alias at the horizon), and one marker per
    axis direction, coloured like the direction code of
    ``docs/conventions.md`` (+X red, +Y green, +Z blue; the negative axes
    their complements, drawn as rings). Each marker carries two dots: a large
    one towards the top of that axis' cube face (:data:`MARKER_UP`) and a
    small one towards its right (``+s``), so that a rotated face, a swapped face or a
    mirror shows at a glance.
The height map
    :func:`height_field` sums features at four scales, all periodic over the
    map (it tiles, as ``bake-normals --wrap repeat`` assumes): a wave over the
    whole map, ridges, rivets (compact bumps ``(1 - r^2/R^2)^3``) and a
    fine "noise" of sinusoids with golden-ratio phases. Its derivatives are
    computed in closed form, so :func:`height_field_normals` is the exact
    normal map of the continuous surface, not a finite difference.
The mesh
    :func:`mirrored_panel` is a half cylinder whose two halves share one UV
    island mirrored about the seam ``x = 0`` (like the Khronos
    NormalTangentMirrorTest): the tangent sign ``w`` flips across the seam.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from envtool.core import conventions as C

__all__ = [
    "AXIS_MARKER_COLOURS",
    "HEIGHT_STRENGTH",
    "MARKER_DOT_OFFSET",
    "MARKER_RADIUS",
    "MARKER_UP",
    "PanelMesh",
    "SUN_DIRECTION",
    "SUN_RADIANCE",
    "SUN_RADIUS",
    "height_field",
    "height_field_normals",
    "mirrored_panel",
    "sky_latlong",
    "sky_radiance",
]

_DEG = np.pi / 180.0

#: unit direction of the sun: 25 degrees up, 20 degrees from +Z towards +X (inside the +Z face)
SUN_DIRECTION = np.array(
    [
        np.cos(25 * _DEG) * np.sin(20 * _DEG),
        np.sin(25 * _DEG),
        np.cos(25 * _DEG) * np.cos(20 * _DEG),
    ]
)
#: angular radius of the sun disc, radians (3 texels of a 1024 x 512 lat-long)
SUN_RADIUS = 1.0 * _DEG
#: linear RGB radiance inside the sun disc
SUN_RADIANCE = np.array([9000.0, 8200.0, 7000.0])
#: angular radius of each axis marker, radians
MARKER_RADIUS = 6.0 * _DEG
#: marker colours (linear RGB) per axis, in face order +X -X +Y -Y +Z -Z
AXIS_MARKER_COLOURS = np.array(
    [
        [3.0, 0.1, 0.1],
        [0.1, 3.0, 3.0],
        [0.1, 3.0, 0.1],
        [3.0, 0.1, 3.0],
        [0.1, 0.1, 3.0],
        [3.0, 3.0, 0.1],
    ]
)
#: the "up" side of each axis marker, in face order: towards the top of that cube
#: face's image (``-t`` of :data:`envtool.core.conventions.FACE_AXES`); the large dot
#: sits there, the small one towards ``+s`` (the right of the face's image)
MARKER_UP = -C.FACE_AXES[:, 2]
#: angle between an axis marker's centre and each of its two dots, radians
MARKER_DOT_OFFSET = 9.5 * _DEG
_UP_DOT_RADIUS = 2.4 * _DEG
_RIGHT_DOT_RADIUS = 1.4 * _DEG
_RING_INNER = 3.0 * _DEG
_EDGE = 0.25 * _DEG  # width of the anti-aliased edge of discs

_ZENITH = np.array([0.20, 0.42, 1.10])
_HORIZON = np.array([1.60, 1.50, 1.30])
_GROUND = np.array([0.30, 0.25, 0.19])


def _coverage(angle: np.ndarray, radius: float) -> np.ndarray:
    """Soft disc: 1 inside ``radius``, 0 outside, linear over :data:`_EDGE`."""
    return np.clip((radius - angle) / _EDGE + 0.5, 0.0, 1.0)


def _angle(d: np.ndarray, axis: np.ndarray) -> np.ndarray:
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    return np.arccos(np.clip(d @ axis, -1.0, 1.0))


def _rotate_towards(axis: np.ndarray, side: np.ndarray, angle: float) -> np.ndarray:
    """``axis`` turned by ``angle`` towards the perpendicular ``side``."""
    return np.cos(angle) * axis + np.sin(angle) * side


def sky_radiance(directions) -> np.ndarray:
    """Linear RGB radiance of the sample sky in each world direction.

    Parameters
    ----------
    directions : array_like, shape ``(..., 3)``
        Unit world directions (+Y up, as everywhere in envtool:
        :mod:`envtool.core.conventions`).

    Returns
    -------
    ndarray, shape ``(..., 3)``, float64
        Radiance: the sky gradient between about 0.3 and 1.5, the ground about
        0.1, markers 3, the sun :data:`SUN_RADIANCE`.

    References
    ----------
    A. J. Preetham, P. Shirley and B. Smits, "A practical analytic model for
    daylight", SIGGRAPH 1999 (the gradient and the aureole are a simplified
    zenith-to-horizon blend in its spirit, not the full model).
    """
    d = np.asarray(directions, dtype=np.float64)
    y = d[..., 1:2]
    # sky: zenith-to-horizon blend and a forward-scattering aureole around the sun
    cos_sun = np.clip(d @ SUN_DIRECTION, -1.0, 1.0)[..., None]
    sky = _ZENITH + (_HORIZON - _ZENITH) * np.exp(-np.maximum(y, 0.0) / 0.22)
    sky = sky * (1.0 + 1.5 * np.exp((cos_sun - 1.0) / 0.02) + 0.3 * (1.0 + cos_sun) ** 2 / 4)
    # ground: a checkered plane y = -1 (squares of 1/2, off-centre so that the -Y face
    # has no symmetry), contrast fading with distance, a little brighter towards +X
    below = np.minimum(y, -1e-6)
    px, pz = d[..., 0:1] / -below, d[..., 2:3] / -below
    distance = np.sqrt(px * px + pz * pz)
    checker = np.tanh(2.5 * np.sin(2 * np.pi * (px + 0.23)) * np.sin(2 * np.pi * (pz + 0.11)))
    fade = np.exp(-distance / 4.0)
    ground = _GROUND * (1.0 + 0.6 * checker * fade) * (0.6 + 0.4 * np.exp(-distance / 20.0))
    ground = ground * (1.0 + 0.3 * np.tanh(0.5 * px))
    # a soft horizon (half a degree) between the two
    t = np.clip(y / (0.5 * _DEG) * 0.5 + 0.5, 0.0, 1.0)
    out = ground + (sky - ground) * (t * t * (3.0 - 2.0 * t))
    for face in range(6):
        axis, right, down = C.FACE_AXES[face]
        up = -down
        a = _angle(d, axis)
        cover = _coverage(a, MARKER_RADIUS)
        if face % 2:  # negative axes are rings
            cover = cover * (1.0 - _coverage(a, _RING_INNER))
        for side, radius in ((up, _UP_DOT_RADIUS), (right, _RIGHT_DOT_RADIUS)):
            dot = _rotate_towards(axis, side, MARKER_DOT_OFFSET)
            cover = np.maximum(cover, _coverage(_angle(d, dot), radius))
        out = out + (AXIS_MARKER_COLOURS[face] - out) * cover[..., None]
    sun = _coverage(np.arccos(cos_sun[..., 0]), SUN_RADIUS)[..., None]
    return out + (SUN_RADIANCE - out) * sun


def sky_latlong(height: int = 512, *, convention: str = C.DEFAULT_LATLONG_CONVENTION) -> np.ndarray:
    """The sample sky as a lat-long image.

    Parameters
    ----------
    height : int
        Rows; the width is ``2 * height``.
    convention : str, keyword-only
        Lat-long convention (:data:`envtool.core.conventions.LATLONG_CONVENTIONS`).

    Returns
    -------
    ndarray, shape ``(height, 2 * height, 3)``, float32
        :func:`sky_radiance` at every pixel centre.
    """
    height = int(height)
    if not 2 <= height <= 8192:
        from envtool.errors import ParameterError

        raise ParameterError(f"sky height {height} is outside 2..8192")
    d = C.latlong_directions(height, 2 * height, convention)
    return sky_radiance(d).astype(np.float32)


# ------------------------------------------------------------------ height map

#: the strength (``bake-normals --strength``) :func:`height_field_normals` is exact for
HEIGHT_STRENGTH = 8.0
_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def _check_size(size) -> int:
    size = int(size)
    if not 16 <= size <= 8192 or size % 16:
        from envtool.errors import ParameterError

        raise ParameterError(f"height map size {size} must be a multiple of 16 in 16..8192")
    return size


def _noise_waves(size: int):
    """Integer frequency vectors (cycles per map) and phases of the fine noise."""
    waves = []
    for i in range(16):
        period = 6.0 + 10.0 * ((i * _GOLDEN) % 1.0)  # texels, 6 to 16
        angle = 2.0 * np.pi * ((i * _GOLDEN * _GOLDEN + 0.1) % 1.0)
        cycles = size / period
        mx, my = int(round(cycles * np.cos(angle))), int(round(cycles * np.sin(angle)))
        waves.append((mx, my, 2.0 * np.pi * ((i * 0.7548776662) % 1.0)))
    return waves


def _height_and_slopes(size: int):
    """Height in [0, 1] and its exact derivatives per texel along columns and rows."""
    n = float(size)
    col, row = np.meshgrid(np.arange(size) + 0.0, np.arange(size) + 0.0)
    h = np.full((size, size), 0.3)
    dcol = np.zeros((size, size))
    drow = np.zeros((size, size))

    def add_wave(amplitude, mc, mr, phase, power=1):
        # amplitude * ((1 + cos(theta)) / 2) ** power, theta = 2 pi (mc col + mr row) / n + phase
        nonlocal h, dcol, drow
        theta = 2.0 * np.pi * (mc * col + mr * row) / n + phase
        c = 0.5 * (1.0 + np.cos(theta))
        dc = -0.5 * np.sin(theta)
        h = h + amplitude * c**power
        factor = amplitude * power * c ** (power - 1) * dc * 2.0 * np.pi / n
        dcol = dcol + factor * mc
        drow = drow + factor * mr

    add_wave(0.25, 1, 1, 0.0)  # the whole-map scale
    add_wave(0.12, 6, 6, 0.0, power=3)  # diagonal ridges
    for mc, mr, phase in _noise_waves(size):  # fine noise
        add_wave(0.012, mc, mr, phase)
    # rivets: an 8 x 8 lattice of compact bumps (1 - r^2/R^2)^3, radius R = n / 48
    spacing, radius = n / 8.0, n / 48.0
    dx = (col - spacing / 2.0) % spacing - spacing / 2.0
    dy = (row - spacing / 2.0) % spacing - spacing / 2.0
    s = 1.0 - (dx * dx + dy * dy) / (radius * radius)
    inside = s > 0
    s = np.where(inside, s, 0.0)
    h = h + 0.2 * s**3
    dcol = dcol + 0.2 * 3.0 * s**2 * (-2.0 * dx / radius**2)
    drow = drow + 0.2 * 3.0 * s**2 * (-2.0 * dy / radius**2)
    return h, dcol, drow


def height_field(size: int = 256) -> np.ndarray:
    """The sample height map: features at four scales, periodic over the map.

    Parameters
    ----------
    size : int
        Width and height in texels, a multiple of 16.

    Returns
    -------
    ndarray, shape ``(size, size)``, float64, in ``[0, 1]``
        A wave over the whole map (amplitude 0.25), diagonal ridges (6 per side,
        ``((1 + cos) / 2)^3``), an 8 x 8 lattice of rivets (``0.2 (1 - r^2/R^2)^3``,
        ``R = size / 48``) and 16 sinusoids of period 6 to 16 texels (0.012
        each); all in whole cycles, so the map tiles.
    """
    h, _, _ = _height_and_slopes(_check_size(size))
    return h


def height_field_normals(
    size: int = 256, *, strength: float = HEIGHT_STRENGTH, convention: str = "opengl"
) -> np.ndarray:
    """The exact unit normals of :func:`height_field` scaled by ``strength``.

    ``n = normalize(-k dh/dx, -k dh/dy, 1)`` with x to the right and y up the
    image (OpenGL; DirectX negates y), the convention of
    :func:`envtool.core.normals.height.height_to_normals`, but with the
    derivatives of the continuous surface instead of a finite difference: a
    finite-difference baker differs from it by its kernel's error only.

    Parameters
    ----------
    size : int
    strength : float, keyword-only
    convention : {"opengl", "directx"}, keyword-only

    Returns
    -------
    ndarray, shape ``(size, size, 3)``, float64
    """
    if convention not in C.NORMAL_MAP_CONVENTIONS:
        from envtool.errors import ParameterError

        raise ParameterError(f"unknown normal map convention {convention!r}")
    _, dcol, drow = _height_and_slopes(_check_size(size))
    green = C.NORMAL_MAP_CONVENTIONS[convention]
    k = float(strength)
    n = np.stack([-k * dcol, green * k * drow, np.ones_like(dcol)], axis=-1)  # dh/dy = -dh/drow
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


# ------------------------------------------------------------------ mesh


class PanelMesh(NamedTuple):
    """An indexed triangle mesh; ``uvs`` in glTF's convention (``v`` down the image)."""

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    faces: np.ndarray


def mirrored_panel(columns: int = 24, rows: int = 8) -> PanelMesh:
    """A half cylinder whose two halves wear one UV island, mirrored.

    The shell ``(sin a, y, cos a)``, ``a`` in ``[-90, 90]`` degrees, ``y`` in
    ``[-1, 1]``, radius 1, facing +Z. The left half (``x < 0``) maps ``u`` from
    0 to 1 left to right, the right half from 1 back to 0, so the texture is
    mirrored about the seam ``x = 0``, where the two halves share their
    vertices (same position, normal and UV): a MikkTSpace baker must split
    them, because the tangent points along +X on the left and -X on the
    right, with the bitangent sign ``w`` flipped.

    Parameters
    ----------
    columns : int
        Quads around the shell (even).
    rows : int
        Quads along ``y``.

    Returns
    -------
    PanelMesh
        float32 positions, unit normals, glTF UVs and uint32 counter-clockwise
        triangles (seen from outside).
    """
    columns, rows = int(columns), int(rows)
    if columns < 2 or columns % 2 or not 1 <= rows <= 1024 or columns > 1024:
        from envtool.errors import ParameterError

        raise ParameterError(f"panel of {columns} x {rows} quads: columns must be even, 2..1024")
    a = np.linspace(-np.pi / 2, np.pi / 2, columns + 1)
    y = np.linspace(1.0, -1.0, rows + 1)
    aa, yy = np.meshgrid(a, y)
    positions = np.stack([np.sin(aa), yy, np.cos(aa)], -1).reshape(-1, 3)
    normals = np.stack([np.sin(aa), np.zeros_like(aa), np.cos(aa)], -1).reshape(-1, 3)
    u = 1.0 - np.abs(aa) / (np.pi / 2)
    v = (1.0 - yy) / 2.0
    uvs = np.stack([u, v], -1).reshape(-1, 2)
    idx = np.arange((rows + 1) * (columns + 1)).reshape(rows + 1, columns + 1)
    top_left, top_right = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    bottom_left, bottom_right = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate(
        [
            np.stack([top_left, bottom_left, bottom_right], 1),
            np.stack([top_left, bottom_right, top_right], 1),
        ]
    )
    return PanelMesh(
        positions.astype(np.float32),
        normals.astype(np.float32),
        uvs.astype(np.float32),
        faces.astype(np.uint32),
    )
