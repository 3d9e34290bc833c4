"""Every convention of envtool, written once.

All other modules import their axes, face order, texel centres and projection
formulas from here; ``docs/conventions.md`` is the same content with pictures.
Each convention is written in this module, except the lat-long presets and
formulas, which are written in :mod:`envtool.core.latlong_conventions` and
re-exported here: import all of them as ``conventions.X``.

Image coordinates
-----------------
An image is a ``(H, W, C)`` array, row 0 at the top. Its normalised coordinates
are ``(u, v)`` in ``[0, 1]``: ``u`` grows to the right, ``v`` grows *down*.
The centre of pixel ``(row i, column j)`` is at ``u = (j + 1/2) / W``,
``v = (i + 1/2) / H``. Continuous *pixel coordinates* are ``x = u W - 1/2``,
``y = v H - 1/2``, so that pixel centres sit on integers.

World directions
----------------
Right-handed, +Y up, unit vectors ``(x, y, z)`` in the last axis of an array.

Cube maps
---------
Faces follow the OpenGL 4.6 cube-map face-selection table (section 8.13,
table 8.19), identical in Vulkan (section 16.5.4), Direct3D and KTX2: face order
+X, -X, +Y, -Y, +Z, -Z (file tokens ``px nx py ny pz nz``). For a direction
``r`` whose major axis is ``ma``::

    face  sc    tc    ma
    +X    -rz   -ry   rx
    -X    +rz   -ry   rx
    +Y    +rx   +rz   ry
    -Y    +rx   -rz   ry
    +Z    +rx   -ry   rz
    -Z    -rx   -ry   rz

    s = (sc / |ma| + 1) / 2,    t = (tc / |ma| + 1) / 2

with ``t = 0`` on the first (top) row of the face image and ``s = 0`` on its
first column. Texel centres are at ``(i + 1/2) / N``.

Lat-long maps
-------------
Presets (``LATLONG_CONVENTIONS``: cmft, gltf, blender, openexr and their
aliases), each a rotation of the canonical ``u = atan2(x, z) / 2pi + 1/2``,
``v = 1/2 - asin(y) / pi``: written in :mod:`envtool.core.latlong_conventions`.

Sphere and angular maps
-----------------------
The GL sphere map (mirror ball seen from +Z) and Debevec's angular map
(centre -Z, ``theta = pi rho``): ``sphere_directions``, ``angular_directions``
and their inverses, below.

Normal maps
-----------
Tangent-space x runs to the right along the image's columns, y *up* the image
(towards row 0), z out of the surface; stored as ``[R, G, B] = (n + 1) / 2``.
OpenGL (the default: glTF, Blender, Unity) stores y, DirectX (Unreal, 3ds
Max) stores -y: ``NORMAL_MAP_CONVENTIONS`` holds the sign of green.

Tangents
--------
MikkTSpace, as glTF 2.0 prescribes for TANGENT: UVs with v up (a glTF or OBJ
coordinate (u, v) enters as (u, 1 - v)), T follows +u, the bitangent is
``B = w cross(N, T)`` with ``w = -1`` where the triangle's signed UV area is
negative (mirrored UVs) and ``+1`` elsewhere.
"""

from __future__ import annotations

import functools
from typing import Final

import numpy as np

from envtool.core import latlong_conventions
from envtool.core.latlong_conventions import *  # noqa: F403 (re-exported: see __all__)

__all__ = [
    "FACE_TOKENS",
    "FACE_NAMES",
    "FACE_TOKEN_ALIASES",
    "FACE_NAMINGS",
    "FACE_AXES",
    "texel_centres",
    "face_directions",
    "face_texel_solid_angles",
    "directions_to_cube",
    *latlong_conventions.__all__,
    "sphere_directions",
    "sphere_disc_directions",
    "directions_to_sphere",
    "angular_directions",
    "angular_disc_directions",
    "directions_to_angular",
    "NORMAL_MAP_CONVENTIONS",
    "DEFAULT_NORMAL_MAP_CONVENTION",
]

# --------------------------------------------------------------------------- cube

FACE_TOKENS: tuple[str, ...] = ("px", "nx", "py", "ny", "pz", "nz")
FACE_NAMES: tuple[str, ...] = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
#: Every face naming envtool reads, each six tokens in face order (docs/check.md has the
#: table). ``words`` is the order of OpenGL's cube-map targets as tutorials name the
#: files (right = +X ... front = +Z, back = -Z, Y up); ``short`` abbreviates the same
#: words (rt lf up dn ft bk) with the same orientation.
FACE_NAMINGS: dict[str, tuple[str, ...]] = {
    "px": FACE_TOKENS,
    "posx": ("posx", "negx", "posy", "negy", "posz", "negz"),
    "pos_x": ("pos_x", "neg_x", "pos_y", "neg_y", "pos_z", "neg_z"),
    "+x": ("+x", "-x", "+y", "-y", "+z", "-z"),
    "words": ("right", "left", "top", "bottom", "front", "back"),
    "short": ("rt", "lf", "up", "dn", "ft", "bk"),
}
#: Every spelling of a face token (lower case), mapped to the face index.
FACE_TOKEN_ALIASES: dict[str, int] = {
    t: i for tokens in FACE_NAMINGS.values() for i, t in enumerate(tokens)
}


def _axes() -> np.ndarray:
    # rows: major axis, s axis, t axis; direction = major + sc * s_axis + tc * t_axis
    axes = np.array(
        [
            [[1, 0, 0], [0, 0, -1], [0, -1, 0]],  # +X: sc = -rz, tc = -ry
            [[-1, 0, 0], [0, 0, 1], [0, -1, 0]],  # -X: sc = +rz, tc = -ry
            [[0, 1, 0], [1, 0, 0], [0, 0, 1]],  # +Y: sc = +rx, tc = +rz
            [[0, -1, 0], [1, 0, 0], [0, 0, -1]],  # -Y: sc = +rx, tc = -rz
            [[0, 0, 1], [1, 0, 0], [0, -1, 0]],  # +Z: sc = +rx, tc = -ry
            [[0, 0, -1], [-1, 0, 0], [0, -1, 0]],  # -Z: sc = -rx, tc = -ry
        ],
        dtype=np.float64,
    )
    axes.setflags(write=False)
    return axes


#: ``(6, 3, 3)``: for face ``f``, ``FACE_AXES[f] = (major, s_axis, t_axis)``; the
#: direction of face coordinates ``(sc, tc)`` in ``[-1, 1]`` is
#: ``major + sc * s_axis + tc * t_axis`` (not normalised).
FACE_AXES: np.ndarray = _axes()


def texel_centres(size: int) -> np.ndarray:
    """Face-plane coordinates ``2 (i + 1/2) / size - 1`` of texel centres.

    Returns
    -------
    ndarray, shape ``(size,)``, float64, in ``(-1, 1)``, read-only.
    """
    return _texel_centres(int(size))


@functools.lru_cache(maxsize=16)
def _texel_centres(size: int) -> np.ndarray:
    c = (np.arange(size, dtype=np.float64) + 0.5) * (2.0 / size) - 1.0
    c.setflags(write=False)
    return c


def face_directions(size: int, *, dtype=np.float32) -> np.ndarray:
    """Unit directions of every texel centre of a cube map.

    Parameters
    ----------
    size : int
        Face edge length ``N`` in texels.
    dtype : numpy dtype
        float32 (default) or float64.

    Returns
    -------
    ndarray, shape ``(6, N, N, 3)``, read-only
        ``dirs[f, i, j]`` is the direction through the centre of row ``i``
        (``t = (i + 1/2) / N``), column ``j`` of face ``f``.
    """
    return _face_directions(int(size), np.dtype(dtype).str)


@functools.lru_cache(maxsize=4)
def _face_directions(size: int, dtype: str) -> np.ndarray:
    c = texel_centres(size)
    tc, sc = np.meshgrid(c, c, indexing="ij")
    d = (
        FACE_AXES[:, None, None, 0, :]
        + sc[None, :, :, None] * FACE_AXES[:, None, None, 1, :]
        + tc[None, :, :, None] * FACE_AXES[:, None, None, 2, :]
    )
    d /= np.sqrt(1.0 + sc * sc + tc * tc)[None, :, :, None]
    d = d.astype(dtype)
    d.setflags(write=False)
    return d


def _face_area_primitive(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # Solid angle of the face-plane rectangle [0, a] x [0, b] at distance 1.
    return np.arctan2(a * b, np.sqrt(a * a + b * b + 1.0))


def face_texel_solid_angles(size: int) -> np.ndarray:
    """Exact solid angle of each texel of one cube face, in steradians.

    Returns
    -------
    ndarray, shape ``(N, N)``, float64, read-only; sums to ``4 pi / 6``.

    Notes
    -----
    The face-plane rectangle ``[a0, a1] x [b0, b1]`` at unit distance subtends
    ``F(a1, b1) - F(a0, b1) - F(a1, b0) + F(a0, b0)`` with
    ``F(a, b) = atan2(a b, sqrt(a^2 + b^2 + 1))``.
    """
    return _face_texel_solid_angles(int(size))


@functools.lru_cache(maxsize=8)
def _face_texel_solid_angles(size: int) -> np.ndarray:
    e = np.linspace(-1.0, 1.0, size + 1)
    a, b = np.meshgrid(e, e, indexing="ij")
    f = _face_area_primitive(a, b)
    omega = f[1:, 1:] - f[:-1, 1:] - f[1:, :-1] + f[:-1, :-1]
    omega.setflags(write=False)
    return omega


def directions_to_cube(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face, ``s`` and ``t`` of directions, by the face-selection table.

    Parameters
    ----------
    dirs : array_like, shape ``(..., 3)``
        Directions, not necessarily unit. A zero vector selects +X at its centre.

    Returns
    -------
    face : ndarray of int8, shape ``(...)``
        Face index 0..5 (order +X -X +Y -Y +Z -Z).
    s, t : ndarray, shape ``(...)``
        Face coordinates in ``[0, 1]`` (``t = 0`` at the top row).

    Notes
    -----
    Ties between axes of equal magnitude go to X before Y before Z, so every
    direction has exactly one face.
    """
    d = np.asarray(dirs)
    if not np.issubdtype(d.dtype, np.floating):
        d = d.astype(np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    is_x = (ax >= ay) & (ax >= az)
    is_y = ~is_x & (ay >= az)
    is_z = ~is_x & ~is_y
    face = np.where(is_x, np.where(x >= 0, 0, 1), np.where(is_y, np.where(y >= 0, 2, 3), 0))
    face = np.where(is_z, np.where(z >= 0, 4, 5), face).astype(np.int8)
    ma = np.where(is_x, ax, np.where(is_y, ay, az))
    ma = np.where(ma > 0, ma, 1)
    # sc, tc per face from FACE_AXES: sc = dot(d, s_axis), tc = dot(d, t_axis)
    s_axis = FACE_AXES[face.astype(np.intp), 1].astype(d.dtype)
    t_axis = FACE_AXES[face.astype(np.intp), 2].astype(d.dtype)
    sc = np.einsum("...k,...k->...", d, s_axis) / ma
    tc = np.einsum("...k,...k->...", d, t_axis) / ma
    return face, np.clip((sc + 1) * 0.5, 0, 1), np.clip((tc + 1) * 0.5, 0, 1)


# ---------------------------------------------------------------- sphere, angular


def _disc_coordinates(size: int) -> tuple[np.ndarray, np.ndarray]:
    # p grows right, q grows up; both in (-1, 1) at pixel centres.
    c = texel_centres(size)
    q, p = np.meshgrid(-c, c, indexing="ij")
    return p, q


def sphere_directions(size: int) -> tuple[np.ndarray, np.ndarray]:
    """World direction seen at every pixel centre of a GL sphere map.

    A GL sphere map (``GL_SPHERE_MAP``) is the image of a mirror ball seen from
    +Z: its centre shows +Z (towards the viewer), its rim -Z, row 0 shows +Y.

    Returns
    -------
    dirs : ndarray, shape ``(size, size, 3)``, float64
        Unit reflection directions; pixels outside the disc get the direction
        of the nearest rim point (-Z).
    inside : ndarray of bool, shape ``(size, size)``
        Whether the pixel centre lies inside the unit disc.

    Notes
    -----
    With ``p = 2 s - 1``, ``q = 2 t - 1`` (``t`` up) the ball normal is
    ``n = (p, q, sqrt(1 - p^2 - q^2))`` and the reflection of the view vector
    ``v = (0, 0, 1)`` is ``r = 2 (n . v) n - v = (2 n_z p, 2 n_z q, 2 n_z^2 - 1)``.
    """
    return sphere_disc_directions(*_disc_coordinates(size))


def sphere_disc_directions(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sphere-map directions at disc coordinates ``p = 2u - 1`` (right), ``q = 1 - 2v`` (up).

    Returns
    -------
    dirs : ndarray, shape ``broadcast(p, q).shape + (3,)``, float64
        ``(2 n_z p, 2 n_z q, 2 n_z^2 - 1)`` with ``n_z = sqrt(1 - p^2 - q^2)``,
        clamped to the rim (-Z) outside the disc.
    inside : ndarray of bool
    """
    p, q = np.broadcast_arrays(np.asarray(p, np.float64), np.asarray(q, np.float64))
    r2 = p * p + q * q
    inside = r2 <= 1.0
    nz = np.sqrt(np.clip(1.0 - r2, 0.0, 1.0))
    d = np.stack([2 * nz * p, 2 * nz * q, 2 * nz * nz - 1], axis=-1)
    return d, inside


def directions_to_sphere(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sphere-map image coordinates ``(u, v)`` of world directions.

    Parameters
    ----------
    dirs : array_like, shape ``(..., 3)``
        Unit directions.

    Returns
    -------
    u, v : ndarray, shape ``(...)``, in ``[0, 1]``
        ``u = s = r_x / m + 1/2`` and ``v = 1 - t = 1/2 - r_y / m`` with
        ``m = 2 sqrt(r_x^2 + r_y^2 + (r_z + 1)^2)``. At the singular point
        ``r = -Z`` (the whole rim) the bottom rim point ``(1/2, 1)`` is
        returned instead of 0/0.
    """
    d = np.asarray(dirs)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    m = 2.0 * np.sqrt(x * x + y * y + (z + 1.0) ** 2)
    singular = m <= 1e-12
    m = np.where(singular, 1.0, m)
    u = np.where(singular, 0.5, x / m + 0.5)
    v = np.where(singular, 1.0, 0.5 - y / m)
    return np.clip(u, 0, 1), np.clip(v, 0, 1)


def angular_directions(size: int) -> tuple[np.ndarray, np.ndarray]:
    """World direction of every pixel centre of a Debevec angular map.

    The angular (light-probe) map's centre looks forward along -Z, its rim is
    backward (+Z), +X is to the right and +Y up; the angle from -Z grows
    linearly with the distance ``rho`` from the centre: ``theta = pi rho``.

    Returns
    -------
    dirs : ndarray, shape ``(size, size, 3)``, float64
        Unit directions; pixels outside the disc get the direction at ``rho = 1``.
    inside : ndarray of bool, shape ``(size, size)``

    Notes
    -----
    ``d = (sin(theta) p / rho, sin(theta) q / rho, -cos(theta))``; the 0/0 at the
    centre is avoided by ``sin(pi rho) / rho = pi sinc(rho)``.
    """
    return angular_disc_directions(*_disc_coordinates(size))


def angular_disc_directions(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angular-map directions at disc coordinates ``p = 2u - 1`` (right), ``q = 1 - 2v`` (up).

    Returns
    -------
    dirs : ndarray, shape ``broadcast(p, q).shape + (3,)``, float64
        ``(sin(theta) p / rho, sin(theta) q / rho, -cos(theta))``, ``theta = pi rho``,
        with ``sin(pi rho) / rho = pi sinc(rho)`` (no 0/0 at the centre); beyond
        the disc, the direction at ``rho = 1`` (+Z).
    inside : ndarray of bool
    """
    p, q = np.broadcast_arrays(np.asarray(p, np.float64), np.asarray(q, np.float64))
    rho = np.sqrt(p * p + q * q)
    inside = rho <= 1.0
    rho_c = np.minimum(rho, 1.0)
    scale = np.pi * np.sinc(rho_c) * np.where(rho > 1.0, 1.0 / np.maximum(rho, 1e-300), 1.0)
    d = np.stack([scale * p, scale * q, -np.cos(np.pi * rho_c)], axis=-1)
    return d, inside


def directions_to_angular(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angular-map image coordinates ``(u, v)`` of world directions.

    Parameters
    ----------
    dirs : array_like, shape ``(..., 3)``
        Unit directions.

    Returns
    -------
    u, v : ndarray, shape ``(...)``, in ``[0, 1]``
        ``theta = atan2(hypot(x, y), -z)``, ``rho = theta / pi``,
        ``(p, q) = rho (x, y) / hypot(x, y)``, ``u = (p + 1) / 2``,
        ``v = (1 - q) / 2``. At the singular point ``+Z`` (the whole rim) the
        bottom rim point ``(1/2, 1)`` is returned; at ``-Z`` the centre.
    """
    d = np.asarray(dirs)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    h = np.hypot(x, y)
    theta = np.arctan2(h, -z)
    singular = h <= 1e-12
    # rho / h = theta / (pi h); near -Z (theta -> 0) theta / h -> 1 / |z|.
    k = np.where(singular, 0.0, theta / (np.pi * np.where(singular, 1.0, h)))
    p = x * k
    q = y * k
    rim = singular & (z > 0)
    q = np.where(rim, -1.0, q)
    return np.clip((p + 1) * 0.5, 0, 1), np.clip((1 - q) * 0.5, 0, 1)


# ------------------------------------------------------------ normal maps, tangents

#: Sign of the stored green (y) component per convention. Tangent-space x runs
#: to the right along the image's columns, y *up* the image (towards row 0),
#: z out of the surface. OpenGL (glTF, Blender, Unity) stores that y; DirectX
#: (Unreal, 3ds Max, Substance's default) stores -y.
NORMAL_MAP_CONVENTIONS: dict[str, float] = {"opengl": 1.0, "directx": -1.0}
DEFAULT_NORMAL_MAP_CONVENTION: Final = "opengl"
