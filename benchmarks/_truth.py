"""An analytic environment and its exact area averages, for ``bench_convert.py``.

The environment is a function of direction: a smooth sky, von Mises-Fisher
lobes of widths from one source pixel to a third of a radian (a bright sun
among them), and windowed plane-wave patterns whose period is a few source
pixels. Two grids are integrated exactly (to quadrature precision):

* a lat-long map: each pixel's value is the solid-angle mean of the function
  over the pixel, by Gauss-Legendre in longitude and latitude with the weight
  ``cos(latitude)`` (smooth at the poles, unlike ``sin(latitude)``);
* a cube map: each texel's value is the solid-angle mean over the texel's
  footprint, by Gauss-Legendre in the face plane ``(a, b)`` with the Jacobian
  ``(1 + a^2 + b^2)^(-3/2)``.

Means divide the quadrature integral by the exact cell solid angle
(``conventions.latlong_pixel_solid_angles``, ``face_texel_solid_angles``).
Each feature gets its own quadrature order from the ratio of the cell size to
its own scale, and is evaluated only on the cells its (compact) support can
touch, so narrow lobes get many nodes on few cells. Directions and face
orientation come from ``envtool.core.conventions`` (the cmft lat-long
convention, the OpenGL face table).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from envtool.core import conventions

#: Bumped whenever the environment or the quadrature changes (cache key).
VERSION = "env-v1"

#: vMF lobes are cut to zero beyond this many sigmas (value there < 7e-10 of the peak)
LOBE_SUPPORT_SIGMAS = 6.5


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class Lobe:
    """``colour * exp((cos(theta) - 1) / sigma^2)`` for ``theta <= 6.5 sigma``, else 0.

    ``theta`` is the angle to ``centre``; near the centre this is a Gaussian of
    standard deviation ``sigma`` radians with peak ``colour``.
    """

    centre: tuple[float, float, float]
    sigma: float
    colour: tuple[float, float, float]

    @property
    def support(self) -> float:
        return LOBE_SUPPORT_SIGMAS * self.sigma

    def order(self, cell: float) -> int:
        return max(3, math.ceil(1.5 * cell / self.sigma + 2.5))

    def terms(self, x, y, z):
        cx, cy, cz = self.centre
        c = x * cx + y * cy + z * cz
        value = np.exp((c - 1.0) * (1.0 / self.sigma**2))
        value[c < math.cos(self.support)] = 0.0
        return [(value, self.colour)]


@dataclass(frozen=True)
class Pattern:
    """A plane wave ``(1 + cos(k (axis . d) + phase)) / 2`` under a compact window.

    The window is ``max(0, (cos(theta) - cos(R)) / (1 - cos(R)))^4`` with
    ``theta`` the angle to ``centre``; ``axis`` is orthogonal to ``centre``, so
    near the centre the stripes have period ``2 pi / k`` radians.
    """

    centre: tuple[float, float, float]
    axis: tuple[float, float, float]
    k: float
    radius: float
    colour: tuple[float, float, float]
    phase: float = 0.0

    @property
    def support(self) -> float:
        return self.radius

    def order(self, cell: float) -> int:
        return max(3, math.ceil(0.5 * cell * self.k + 4.5))

    def terms(self, x, y, z):
        cx, cy, cz = self.centre
        ax, ay, az = self.axis
        cos_r = math.cos(self.radius)
        window = np.clip((x * cx + y * cy + z * cz - cos_r) * (1.0 / (1.0 - cos_r)), 0.0, None)
        window *= window
        window *= window
        wave = np.cos((x * ax + y * ay + z * az) * self.k + self.phase)
        wave += 1.0
        wave *= 0.5 * window
        return [(wave, self.colour)]


@dataclass(frozen=True)
class Sky:
    """A smooth polynomial sky over the whole sphere (always positive)."""

    def order(self, cell: float) -> int:
        return 3

    support = None

    def terms(self, x, y, z):
        xz = x * z
        return [
            (1.0 + 0.5 * y, (0.55, 0.65, 0.85)),
            (xz + 0.3 * x, (0.20, 0.12, 0.05)),
            (y * (y - xz), (0.05, 0.10, 0.15)),
        ]


def environment(source_width: int = 4096) -> list:
    """The benchmark's environment: a list of features whose sum is the radiance.

    Pattern periods are given in equatorial pixels of a ``source_width`` wide
    lat-long map (``2 pi / source_width`` radians each).
    """
    rng = np.random.default_rng(20261213)
    pixel = 2 * math.pi / source_width

    def colour(peak: float) -> tuple[float, float, float]:
        return tuple(float(c) for c in peak * rng.uniform(0.3, 1.0, 3))

    features: list = [Sky()]
    # the sun: 0.004 rad (about the sun's angular radius), peak 50
    features.append(Lobe(tuple(_unit([0.53, 0.57, 0.63])), 0.004, (50.0, 45.0, 37.5)))
    # narrow lobes placed on the hard spots: a corner, face edges, the lat-long
    # seam (-Z) and near the poles, plus random ones
    hard_spots = {
        0.0015: [[1, 1, 1], [1, 0.2, 1], [0.0, 0.1, -1], [0.02, 1, 0.03], [-0.6, -1, 0.61]],
        0.003: [[-1, 0.3, 0.2], [1, -1, 0.3], [0.002, -0.3, -1], [-1, -1, -1]],
        0.006: [[0.3, 1, -1], [-1, 0.5, 1]],
        0.012: [[1, 0.1, -0.4], [0.4, -1, 1]],
        0.03: [[-1, 0.2, -1], [0.5, 0.2, 1]],
        0.1: [[0.2, 0.8, -0.5]],
        0.3: [[-0.6, -0.3, 0.7]],
    }
    peaks = {0.0015: 8.0, 0.003: 6.0, 0.006: 4.0, 0.012: 3.0, 0.03: 2.0, 0.1: 1.0, 0.3: 0.5}
    for sigma, spots in hard_spots.items():
        random_spots = [rng.normal(size=3) for _ in range(3 if sigma < 0.02 else 0)]
        for spot in spots + random_spots:
            features.append(Lobe(tuple(_unit(spot)), sigma, colour(peaks[sigma])))
    # stripes of period 3, 4, 5 and 8 source pixels, across a face edge, a
    # corner, the -Y face and the seam
    for period, centre, seed_axis in (
        (3, [1, 0, 1], [0.3, 1, -0.5]),
        (5, [-1, 1, 1], [1, 0.2, 0.4]),
        (4, [0.3, -1, 0.2], [1, 0.1, 0.6]),
        (8, [0.2, -0.4, -1], [0.7, 1, 0]),
    ):
        c = _unit(centre)
        a = np.asarray(seed_axis, dtype=np.float64)
        a = _unit(a - (a @ c) * c)
        k = 2 * math.pi / (period * pixel)
        features.append(
            Pattern(tuple(c), tuple(a), k, 0.45, colour(0.8), float(rng.uniform(0, 6.3)))
        )
    return features


def evaluate(features, d: np.ndarray) -> np.ndarray:
    """Radiance ``(..., 3)`` float64 of the environment at unit directions ``d`` ``(..., 3)``.

    Every feature is a sum of terms ``scalar field x RGB colour``
    (``feature.terms(x, y, z)``).
    """
    d = np.asarray(d, dtype=np.float64)
    x, y, z = (np.ascontiguousarray(d[..., k]) for k in range(3))
    total = np.zeros(d.shape)
    for feature in features:
        for scalar, colour in feature.terms(x, y, z):
            total += scalar[..., None] * np.asarray(colour)
    return total


# ------------------------------------------------------------------- grids


@functools.lru_cache(maxsize=64)
def _gauss_legendre(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes in ``[0, 1]`` and weights summing to 1."""
    x, w = np.polynomial.legendre.leggauss(order)
    return (x + 1.0) * 0.5, w * 0.5


class LatLongGrid:
    """The pixels of an ``H x W`` lat-long map (cmft convention, centres at +1/2)."""

    def __init__(self, height: int, width: int):
        self.height, self.width = height, width
        self.count = height * width
        self.shape = (height, width)
        #: largest angular extent of a cell along one axis, radians
        self.cell = math.pi / height
        #: bound on the angle between a cell's centre and any of its points
        self.radius = math.hypot(math.pi / height, math.pi / width)

    @functools.cached_property
    def centres(self) -> np.ndarray:
        return conventions.latlong_directions(self.height, self.width).reshape(-1, 3)

    @functools.cached_property
    def omega(self) -> np.ndarray:
        rows = conventions.latlong_pixel_solid_angles(self.height, self.width)
        return np.repeat(rows, self.width)

    def nodes(self, cells: np.ndarray, order: int):
        """Quadrature nodes of ``cells``: ``x, y, z`` and solid-angle weights, each ``(M, q, q)``."""
        t, w = _gauss_legendre(order)
        i, j = np.divmod(cells, self.width)
        dlat, dlon = math.pi / self.height, 2 * math.pi / self.width
        lat = (0.5 - i[:, None] / self.height) * math.pi - t[None, :] * dlat  # (M, q)
        lon = (j[:, None] / self.width - 0.5) * 2 * math.pi + t[None, :] * dlon
        cl = np.cos(lat)[:, :, None]
        x = cl * np.sin(lon)[:, None, :]
        z = cl * np.cos(lon)[:, None, :]
        y = np.broadcast_to(np.sin(lat)[:, :, None], x.shape)
        weights = (w[:, None] * w[None, :])[None] * cl * (dlat * dlon)
        return x, np.ascontiguousarray(y), z, weights

    def to_image(self, values: np.ndarray) -> np.ndarray:
        return values.reshape(self.height, self.width, -1)


class CubeGrid:
    """The texels of six ``N x N`` faces (OpenGL face table, centres at +1/2)."""

    def __init__(self, size: int):
        self.size = size
        self.count = 6 * size * size
        self.shape = (6, size, size)
        self.cell = 2.0 / size
        self.radius = math.sqrt(2.0) / size * 1.01

    @functools.cached_property
    def centres(self) -> np.ndarray:
        return np.asarray(conventions.face_directions(self.size, dtype=np.float64)).reshape(-1, 3)

    @functools.cached_property
    def omega(self) -> np.ndarray:
        face = np.asarray(conventions.face_texel_solid_angles(self.size))
        return np.tile(face.reshape(-1), 6)

    def nodes(self, cells: np.ndarray, order: int):
        """Quadrature nodes of ``cells``: ``x, y, z`` and solid-angle weights, each ``(M, q, q)``.

        ``cells`` must be sorted (so that each face's cells are contiguous).
        """
        t, w = _gauss_legendre(order)
        n = self.size
        f, rest = np.divmod(cells, n * n)
        i, j = np.divmod(rest, n)
        a = (-1.0 + (2.0 * j[:, None] + 2.0 * t[None, :]) / n)[:, None, :]  # sc, along a row
        b = (-1.0 + (2.0 * i[:, None] + 2.0 * t[None, :]) / n)[:, :, None]  # tc, down a column
        r2 = 1.0 + a * a + b * b  # (M, q_b, q_a)
        inv = 1.0 / np.sqrt(r2)
        xyz = [np.empty(r2.shape) for _ in range(3)]
        for face in np.unique(f):
            rows = slice(*np.searchsorted(f, [face, face + 1]))
            major, s_axis, t_axis = conventions.FACE_AXES[face]
            for k in range(3):  # each axis is a signed unit vector: few terms survive
                value = major[k] + a[rows] * s_axis[k] + b[rows] * t_axis[k]
                xyz[k][rows] = value * inv[rows]
        weights = (w[:, None] * w[None, :])[None] * (inv * inv * inv) * (2.0 / n) ** 2
        return xyz[0], xyz[1], xyz[2], weights

    def to_image(self, values: np.ndarray) -> np.ndarray:
        return values.reshape(6, self.size, self.size, -1)


# --------------------------------------------------------------- integration

_NODES_PER_CHUNK = 1 << 20


def _support_cells(grid, feature) -> np.ndarray | None:
    """Cells whose footprint may meet the feature's support (None: all cells)."""
    if feature.support is None:
        return None
    reach = feature.support + grid.radius + 1e-3
    if reach >= math.pi:
        return None
    cache = grid.__dict__.setdefault("_supports", {})
    if feature not in cache:
        near = grid.centres @ np.asarray(feature.centre) >= math.cos(reach)
        cache[feature] = np.flatnonzero(near)
    return cache[feature]


def area_means(
    features, grid, *, extra_order: int = 0, cells: np.ndarray | None = None, progress=None
) -> np.ndarray:
    """Solid-angle mean of the environment over every cell of ``grid``.

    Parameters
    ----------
    features : list
        From ``environment()``.
    grid : LatLongGrid or CubeGrid
    extra_order : int
        Added to every feature's Gauss-Legendre order (convergence checks).
    cells : ndarray of int, optional
        Only these cells (others are left 0).

    Returns
    -------
    ndarray, shape ``(grid.count, 3)``, float64
        ``(1 / Omega_cell) * integral over the cell of f dOmega``.
    """
    total = np.zeros((grid.count, 3))
    # features over the whole sphere share nodes (grouped by order); each local
    # feature is integrated alone over the cells its support can touch
    groups: list[tuple[int, list, np.ndarray]] = []
    global_orders: dict[int, list] = {}
    for feature in features:
        order = feature.order(grid.cell) + extra_order
        support = _support_cells(grid, feature)
        if support is None:
            global_orders.setdefault(order, []).append(feature)
        else:
            groups.append((order, [feature], support))
    for order, members in global_orders.items():
        groups.insert(0, (order, members, np.arange(grid.count)))
    for order, members, selected in groups:
        if cells is not None:
            selected = np.intersect1d(selected, cells, assume_unique=True)
        step = max(1, _NODES_PER_CHUNK // (order * order))
        for start in range(0, selected.size, step):
            chunk = selected[start : start + step]
            x, y, z, weights = grid.nodes(chunk, order)
            weights = weights.reshape(chunk.size, -1)
            for feature in members:
                for scalar, colour in feature.terms(x, y, z):
                    integral = np.einsum("mq,mq->m", weights, scalar.reshape(chunk.size, -1))
                    total[chunk] += integral[:, None] * np.asarray(colour)
        if progress is not None:
            progress(f"order {order}: {len(members)} features on {selected.size} cells")
    total /= grid.omega[:, None]
    return total
