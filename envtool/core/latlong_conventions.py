"""Lat-long (equirectangular) conventions: the presets and the mapping to directions.

Written once here and re-exported by :mod:`envtool.core.conventions`, which
every other module imports them from (``conventions.LATLONG_CONVENTIONS``,
``conventions.latlong_directions``, ...). Image and world coordinates are those
of :mod:`envtool.core.conventions`: ``(u, v)`` in ``[0, 1]`` with ``v`` down,
right-handed world with +Y up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "LatLongConvention",
    "LATLONG_CONVENTIONS",
    "DEFAULT_LATLONG_CONVENTION",
    "get_latlong_convention",
    "latlong_directions",
    "latlong_grid_directions",
    "directions_to_latlong",
    "latlong_pixel_solid_angles",
]


@dataclass(frozen=True)
class LatLongConvention:
    """How a lat-long (equirectangular) image maps to world directions.

    Every convention is the canonical one applied to a rotated (or mirrored)
    direction: ``d_canonical = to_canonical @ d_world``. In the canonical frame
    (cmft, Filament's cmgen, py360convert)::

        u = atan2(x, z) / (2 pi) + 1/2        v = 1/2 - asin(y) / pi

    so +Y is the top row, +Z the image centre, +X at ``u = 3/4``, -X at
    ``u = 1/4`` and the seam at -Z.

    Attributes
    ----------
    name : str
    to_canonical : ndarray, shape ``(3, 3)``
        Orthogonal matrix (determinant +1 or -1).
    edge_inclusive : bool
        False: pixel centres at ``(j + 1/2) / W`` (the seam between columns).
        True: pixel ``j`` at ``u = j / (W - 1)``, rows likewise, so the first
        and last column both lie on the seam and the first and last rows on
        the poles (OpenEXR's ``LatLongMap``).
    description : str
    """

    name: str
    to_canonical: np.ndarray
    edge_inclusive: bool = False
    description: str = field(default="", compare=False)

    def __post_init__(self):
        m = np.asarray(self.to_canonical, dtype=np.float64)
        m.setflags(write=False)
        object.__setattr__(self, "to_canonical", m)


LATLONG_CONVENTIONS: dict[str, LatLongConvention] = {
    c.name: c
    for c in (
        LatLongConvention(
            "cmft",
            np.eye(3),
            description="+Y up, +Z at the centre, +X at u = 3/4, seam at -Z "
            "(cmft, Filament cmgen, py360convert)",
        ),
        LatLongConvention(
            "gltf",
            np.array([[0, 0, 1], [0, 1, 0], [1, 0, 0]]),
            description="+Y up, +X at the centre, +Z at u = 3/4, seam at -X "
            "(three.js / glTF viewers: u = atan2(z, x) / 2pi + 1/2)",
        ),
        LatLongConvention(
            "blender",
            np.array([[0, -1, 0], [0, 0, 1], [1, 0, 0]]),
            description="Blender's world, Z up: +X at the centre, -Y at u = 3/4, "
            "seam at -X; cube faces are in Blender's axes (+Z face = sky)",
        ),
        LatLongConvention(
            "openexr",
            np.diag([-1.0, 1.0, 1.0]),
            edge_inclusive=True,
            description="OpenEXR LatLongMap (ImfEnvmap): +Y up, +Z at the centre, "
            "-X at u = 3/4, first and last column on the seam, rows on the poles",
        ),
    )
}
LATLONG_CONVENTIONS["cmgen"] = LATLONG_CONVENTIONS["cmft"]
LATLONG_CONVENTIONS["py360convert"] = LATLONG_CONVENTIONS["cmft"]
LATLONG_CONVENTIONS["threejs"] = LATLONG_CONVENTIONS["gltf"]
DEFAULT_LATLONG_CONVENTION = "cmft"


def get_latlong_convention(convention: str | LatLongConvention) -> LatLongConvention:
    """Look up a lat-long convention by name (or pass one through)."""
    if isinstance(convention, LatLongConvention):
        return convention
    try:
        return LATLONG_CONVENTIONS[convention]
    except KeyError:
        from envtool.errors import ParameterError

        names = ", ".join(sorted(LATLONG_CONVENTIONS))
        raise ParameterError(
            f"unknown lat-long convention {convention!r}; use one of {names}"
        ) from None


def _latlong_pixel_uv(n: int, inclusive: bool) -> np.ndarray:
    if inclusive:
        return np.arange(n, dtype=np.float64) / max(n - 1, 1)
    return (np.arange(n, dtype=np.float64) + 0.5) / n


def latlong_directions(
    height: int, width: int, convention: str | LatLongConvention = DEFAULT_LATLONG_CONVENTION
) -> np.ndarray:
    """Unit world direction of every pixel centre of a lat-long image.

    Returns
    -------
    ndarray, shape ``(height, width, 3)``, float64
    """
    conv = get_latlong_convention(convention)
    u = _latlong_pixel_uv(width, conv.edge_inclusive)
    v = _latlong_pixel_uv(height, conv.edge_inclusive)
    return latlong_grid_directions(u, v, conv)


def latlong_grid_directions(
    u: np.ndarray, v: np.ndarray, convention: str | LatLongConvention = DEFAULT_LATLONG_CONVENTION
) -> np.ndarray:
    """Unit world directions on the grid of lat-long coordinates ``v x u``.

    Parameters
    ----------
    u : ndarray, shape ``(W,)``
        Horizontal coordinates in ``[0, 1]`` (any values: they wrap).
    v : ndarray, shape ``(H,)``
        Vertical coordinates in ``[0, 1]``, 0 at the top (+Y) pole.

    Returns
    -------
    ndarray, shape ``(H, W, 3)``, float64
        The inverse of :func:`directions_to_latlong`.
    """
    conv = get_latlong_convention(convention)
    phi = (np.asarray(u, np.float64) - 0.5) * (2 * np.pi)
    lat = (0.5 - np.asarray(v, np.float64)) * np.pi
    cl = np.cos(lat)[:, None]
    d = np.empty((lat.size, phi.size, 3))
    d[..., 0] = cl * np.sin(phi)[None, :]
    d[..., 1] = np.sin(lat)[:, None]
    d[..., 2] = cl * np.cos(phi)[None, :]
    # world = to_canonical^T @ canonical (orthogonal)
    return d @ conv.to_canonical


def directions_to_latlong(
    dirs: np.ndarray, convention: str | LatLongConvention = DEFAULT_LATLONG_CONVENTION
) -> tuple[np.ndarray, np.ndarray]:
    """Lat-long ``(u, v)`` of world directions.

    Parameters
    ----------
    dirs : array_like, shape ``(..., 3)``
        Directions, not necessarily unit; a zero vector maps to the image centre.

    Returns
    -------
    u : ndarray, shape ``(...)``, in ``[0, 1]``
        ``u = atan2(x, z) / 2pi + 1/2`` in the canonical frame (0 and 1 are the seam).
    v : ndarray, shape ``(...)``, in ``[0, 1]``
        ``v = 1/2 - atan2(y, hypot(x, z)) / pi``; 0 at the +Y pole (top row).
    """
    conv = get_latlong_convention(convention)
    d = np.asarray(dirs)
    if not np.array_equal(conv.to_canonical, np.eye(3)):
        d = d @ conv.to_canonical.T.astype(d.dtype)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    u = np.arctan2(x, z) * (0.5 / np.pi) + 0.5
    v = 0.5 - np.arctan2(y, np.hypot(x, z)) * (1 / np.pi)
    return u, v


def latlong_pixel_solid_angles(
    height: int, width: int, convention: str | LatLongConvention = DEFAULT_LATLONG_CONVENTION
) -> np.ndarray:
    """Solid angle of each pixel row of a lat-long image, in steradians.

    Returns
    -------
    ndarray, shape ``(height,)``, float64
        Every pixel of row ``i`` subtends ``omega[i]``; ``width * omega.sum()``
        is ``4 pi``. For an edge-inclusive convention the first and last
        columns and rows cover half a pixel (their area counts half).

    Notes
    -----
    A row between latitudes ``lat1 > lat0`` subtends
    ``(2 pi / W) (sin lat1 - sin lat0)`` per pixel.
    """
    conv = get_latlong_convention(convention)
    if conv.edge_inclusive:
        edges = np.concatenate([[0.0], (np.arange(height - 1) + 0.5) / max(height - 1, 1), [1.0]])
        dphi = 2 * np.pi / max(width - 1, 1)
    else:
        edges = np.arange(height + 1, dtype=np.float64) / height
        dphi = 2 * np.pi / width
    lat = (0.5 - edges) * np.pi
    return dphi * (np.sin(lat[:-1]) - np.sin(lat[1:]))
