"""The seam check: is every face of a cube map where its neighbours expect it?

The 12 edges and 8 corners of the cube are derived from the face table of
:mod:`envtool.core.conventions` by geometry, in :mod:`envtool.core.cube.topology`
(:func:`~envtool.core.cube.topology.cube_edges`,
:func:`~envtool.core.cube.topology.cube_corners`). For each edge the
check compares the jump *across* the edge with the variation *inside* the two
faces next to it; a face that is rotated, mirrored or swapped puts unrelated
texels side by side and the jump across its edges grows far beyond the
variation inside.

Metric (the "seam ratio")
-------------------------
1. Perceptual domain. Colour channels (alpha left out) are clamped to ``>= 0``,
   divided by the median luminance ``m`` of the cube (the mean of the colour
   channels, over at most ~65,000 texels at a fixed stride; exposure invariance) and
   compressed with ``p = y / (1 + y)`` (Reinhard): ``p`` is in ``[0, 1)``, the
   median sits at 0.5, and a sun of 50,000 weighs at most 1 like any other
   saturated texel, so it cannot dominate an edge.
2. For an edge between faces ``a`` and ``b`` and a band width ``w``, let
   ``a0`` be the mean of the first ``w`` texel lines of face ``a`` counted from
   the edge, ``a1`` the mean of the next ``w`` lines, both box-filtered over
   ``w`` texels along the edge; ``b0, b1`` likewise on face ``b``, aligned texel
   by texel along the edge by
   :func:`~envtool.core.cube.topology.cube_edges`. Then::

       cross = mean |a0 - b0|
       inner = mean (|a0 - a1| + |b0 - b1|) / 2
       ratio(w) = cross / (inner + floor)

   means over the positions along the edge and the colour channels, with
   ``floor = 1e-3`` (a quarter of an 8-bit code at mid-grey), so that flat
   regions give ``0 / floor``, never ``0 / 0``. The band centres of ``a0`` and
   ``b0`` are ``w`` texels apart across the edge, like those of ``a0`` and
   ``a1``: on a correct cube the ratio is about 1 (about 0 with edge-inclusive
   sampling, where both faces store the edge itself).
3. ``score = min(2 min(ratio(1), ratio(2)), ratio(W))`` with ``W = N / 32``
   (at least 2; for ``N < 64`` the scales are 1 and 2, and ``W = 2``). The
   fine scales keep a sharp content edge lying along a cube edge, and blocky
   faces (nearest lookups repeat source pixels near cube edges, where texels
   are smallest), from failing at the coarse scale; the coarse scale sees a
   broken face in content that is noise-like at the texel scale. The fine
   ratios count double because unrelated lines of a star field already differ
   by only about 1.4 times the variation inside a face at 1-2 texels: only a
   fine ratio below 0.95 (threshold / 2) is evidence of continuity there.
   ``cross`` and ``inner`` are reported at the scale that gave the score.
4. An edge passes when ``score <= threshold`` (default 1.9). Measured on seven
   real HDRIs resampled to cubes in five ways (``docs/check.md``): correct
   cubes score at most 1.76, cubes with one face rotated, mirrored or swapped
   at least 2.02 (the median is far higher); the edge-inclusive real cubes
   score 0, their broken variants at least 2.3.
5. Corners: the same multi-scale ratio on ``w x w`` blocks at the corner of each
   of the three faces (``cross``: mean difference between the three corner
   blocks; ``inner``: between each corner block and the next block inward
   along either edge). A single corner patch is noisier than a whole edge, so
   corners have their own threshold (default 4.0).

The cube passes when every edge and every corner passes. A face of 1 texel has
no orientation: every score is 0 and the check passes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from envtool.core._shared.arrays import count_nonfinite, median
from envtool.core.conventions import FACE_NAMES
from envtool.core.cube.topology import CubeCorner, CubeEdge, cube_corners, cube_edges
from envtool.errors import InvalidInputError

__all__ = [
    "DEFAULT_SEAM_THRESHOLD",
    "DEFAULT_CORNER_THRESHOLD",
    "MIN_CONCLUSIVE_SIZE",
    "band_width",
    "band_widths",
    "SEAM_FLOOR",
    "FINE_WEIGHT",
    "EdgeReport",
    "CornerReport",
    "SeamReport",
    "perceptual",
    "check_cube_seams",
]

#: Default pass threshold of the seam ratio (see the module docstring).
DEFAULT_SEAM_THRESHOLD = 1.9
#: Smallest face size whose verdict is conclusive: below it, a content edge lying
#: along a cube edge spans whole texels on both sides and correct real cubes
#: score up to 7 (docs/check.md), so smaller cubes are measured but not failed.
MIN_CONCLUSIVE_SIZE = 64
#: Default pass threshold of the corner ratio (corners are single small patches, noisier).
DEFAULT_CORNER_THRESHOLD = 4.0
#: Weight of the fine-scale (1- and 2-texel) ratios against the coarse one (see step 3).
FINE_WEIGHT = 2.0
#: Floor added to the inner variation, in perceptual units (``p`` in [0, 1)).
SEAM_FLOOR = 1e-3


def _exposure(x: np.ndarray, keep: list[int] | None = None) -> float:
    # Median of the per-texel mean of the (clamped) colour channels, on at most ~65k
    # texels taken at a fixed stride (no full-size temporaries).
    flat = x.reshape(-1, x.shape[-1])
    step = max(1, flat.shape[0] // 65536)
    sample = flat[::step] if keep is None else flat[::step][:, keep]
    lum = np.maximum(sample.astype(np.float64), 0.0).mean(axis=-1)
    m = median(lum)
    if not m > 0:
        m = float(lum.mean())
    return m if m > 0 else 1.0


def _tone(x: np.ndarray, m: float) -> np.ndarray:
    y = np.maximum(x, 0.0, dtype=np.float64)  # (one pass, two temporaries in all)
    y /= m
    return np.divide(y, y + 1.0, out=y)


def perceptual(faces: np.ndarray, *, alpha_channel: int | None = None) -> np.ndarray:
    """Exposure-normalised, Reinhard-compressed colour of a cube (the check's domain).

    Parameters
    ----------
    faces : array_like, shape ``(6, N, N, C)``
        Linear scene-referred colour (any scale), float.
    alpha_channel : int, optional
        Channel to leave out.

    Returns
    -------
    ndarray, shape ``(6, N, N, C')``, float64, in ``[0, 1)``
        ``p = y / (1 + y)``, ``y = max(x, 0) / m``, ``m`` the median of the
        mean of the colour channels over the texels (at most ~65,000 of them,
        taken at a fixed stride; their mean if the median is 0, 1 if that is
        0 too). ``C' = C`` without alpha.
    """
    f = np.asarray(faces)
    keep = _colour_channels(f.shape[-1], alpha_channel)
    x = f if keep is None else f[..., keep]
    return _tone(x, _exposure(x))


def _colour_channels(channels: int, alpha_channel: int | None) -> list[int] | None:
    # Indices of the colour channels, or None for all of them.
    keep = [c for c in range(channels) if c != alpha_channel] or list(range(channels))
    return None if len(keep) == channels else keep


@dataclass(frozen=True)
class EdgeReport:
    """Seam ratio of one edge (see the module docstring)."""

    edge: CubeEdge
    cross: float
    inner: float
    score: float
    passed: bool

    @property
    def faces(self) -> tuple[str, str]:
        return (FACE_NAMES[self.edge.face_a], FACE_NAMES[self.edge.face_b])

    def as_dict(self) -> dict:
        e = self.edge
        return {
            "name": e.name,
            "faces": list(self.faces),
            "sides": [e.side_a, e.side_b],
            "reversed": e.reversed,
            "cross": self.cross,
            "inner": self.inner,
            "score": self.score,
            "passed": self.passed,
        }


@dataclass(frozen=True)
class CornerReport:
    """Seam ratio of one corner."""

    corner: CubeCorner
    cross: float
    inner: float
    score: float
    passed: bool

    @property
    def faces(self) -> tuple[str, ...]:
        return tuple(FACE_NAMES[f] for f, _, _ in self.corner.texels)

    def as_dict(self) -> dict:
        return {
            "name": self.corner.name,
            "position": list(self.corner.position),
            "faces": list(self.faces),
            "cross": self.cross,
            "inner": self.inner,
            "score": self.score,
            "passed": self.passed,
        }


@dataclass(frozen=True)
class SeamReport:
    """Result of :func:`check_cube_seams`."""

    edges: tuple[EdgeReport, ...]
    corners: tuple[CornerReport, ...]
    threshold: float
    corner_threshold: float
    size: int
    passed: bool
    conclusive: bool = True
    metric: str = field(
        default="seam ratio r(w) = mean|a0-b0| / (mean(|a0-a1|+|b0-b1|)/2 + 1e-3), "
        "score = min(2 min(r(1), r(2)), r(N/32)), p = y/(1+y), y = x / median luminance"
    )

    @property
    def worst_edge(self) -> EdgeReport:
        return max(self.edges, key=lambda r: r.score)

    @property
    def failed_faces(self) -> tuple[str, ...]:
        """Faces beside at least one failed edge, in face order."""
        bad: set[int] = set()
        for r in self.edges:
            if not r.passed:
                bad.update((r.edge.face_a, r.edge.face_b))
        return tuple(FACE_NAMES[f] for f in sorted(bad))

    @property
    def suspect_faces(self) -> tuple[str, ...]:
        """The faces most likely to be the broken ones: those with the most failed
        edges (at least two of their four), in face order. A rotated or mirrored
        face fails on its own edges, while each neighbour fails on one edge only."""
        counts = [0] * 6
        for r in self.edges:
            if not r.passed:
                counts[r.edge.face_a] += 1
                counts[r.edge.face_b] += 1
        top = max(counts)
        if top < 2:
            return ()
        return tuple(FACE_NAMES[f] for f in range(6) if counts[f] == top)

    def as_dict(self) -> dict:
        return {
            "passed": self.passed,
            "conclusive": self.conclusive,
            "suspect_faces": list(self.suspect_faces),
            "threshold": self.threshold,
            "corner_threshold": self.corner_threshold,
            "size": self.size,
            "metric": self.metric,
            "max_edge_score": self.worst_edge.score,
            "max_corner_score": max(r.score for r in self.corners),
            "edges": [r.as_dict() for r in self.edges],
            "corners": [r.as_dict() for r in self.corners],
        }


class _Toned:
    # The cube in the perceptual domain, computed only where it is looked at.
    def __init__(self, x: np.ndarray, keep: list[int] | None):
        self.x = x
        self.keep = keep
        self.m = _exposure(x, keep)
        self.shape = x.shape

    def __getitem__(self, key):
        part = self.x[key]
        return _tone(part if self.keep is None else part[..., self.keep], self.m)


def _side_strip(p: _Toned, face: int, side: str, lines: int) -> np.ndarray:
    # The first ``lines`` texel lines of ``face`` from ``side``, toned: shape
    # (lines, N, C), line 0 at the side, texels along the side in the face's order.
    n = p.shape[1]
    if side == "top":
        return p[face, :lines]
    if side == "bottom":
        return p[face, n - lines :][::-1]
    if side == "left":
        return p[face, :, :lines].transpose(1, 0, 2)
    return p[face, :, n - lines :][:, ::-1].transpose(1, 0, 2)


class _Bands:
    # Bands of one face along one side of an edge, from its toned strip: the mean
    # of lines start..start+width-1, box-filtered over ``width`` texels along the side.
    def __init__(self, p: _Toned, face: int, side: str, widths: tuple[int, ...], reverse: bool):
        n = p.shape[1]
        cuts = sorted({c for w in widths for c in (0, w, 2 * w) if c <= n})
        strip = _side_strip(p, face, side, cuts[-1])
        if reverse:
            strip = strip[:, ::-1]
        # the sums of lines 0..c-1 for every cut c: one pass over the strip
        parts = np.add.reduceat(strip, cuts[:-1], axis=0)
        self._sums = dict(zip(cuts[1:], np.cumsum(parts, axis=0), strict=True))
        self._sums[0] = 0.0

    def band(self, start: int, width: int) -> np.ndarray:
        band = (self._sums[start + width] - self._sums[start]) / width
        if width > 1:
            c = np.cumsum(np.concatenate([np.zeros_like(band[:1]), band]), axis=0)
            band = (c[width:] - c[:-width]) / width
        return band


def band_width(size: int) -> int:
    """Width ``w`` in texels of the wide band of the seam check: ``N / 32``, at least 2
    (at most ``N / 4``, at least 1)."""
    return max(1, min(size // 4, max(2, round(size / 32))))


def _edge_measures(p: _Toned, edge: CubeEdge, widths: tuple[int, ...]) -> list[tuple[float, float]]:
    # (cross, inner) at each band width; both faces' strips are toned once
    n = p.shape[1]
    a = _Bands(p, edge.face_a, edge.side_a, widths, False)
    b = _Bands(p, edge.face_b, edge.side_b, widths, edge.reversed)
    measures = []
    for w in widths:
        a0, b0 = a.band(0, w), b.band(0, w)
        cross = float(np.abs(a0 - b0).mean())
        if n < 2 * w:
            measures.append((cross, 0.0))
            continue
        a1, b1 = a.band(w, w), b.band(w, w)
        inner = float((np.abs(a0 - a1).mean() + np.abs(b0 - b1).mean()) * 0.5)
        measures.append((cross, inner))
    return measures


def _corner_measure(p: _Toned, corner: CubeCorner, b: int) -> tuple[float, float]:
    n = p.shape[1]

    def block(face, row_end, col_end, dr=0, dc=0):
        r0 = b * dr if row_end == 0 else n - b - b * dr
        c0 = b * dc if col_end == 0 else n - b - b * dc
        return p[face, r0 : r0 + b, c0 : c0 + b].mean(axis=(0, 1))

    at = [block(*t) for t in corner.texels]
    cross = float(np.mean([np.abs(at[i] - at[j]).mean() for i, j in ((0, 1), (0, 2), (1, 2))]))
    if n < 2 * b:
        return cross, 0.0
    inner_d = []
    for t, c in zip(corner.texels, at, strict=True):
        inner_d.append(np.abs(c - block(*t, dr=1)).mean())
        inner_d.append(np.abs(c - block(*t, dc=1)).mean())
    return cross, float(np.mean(inner_d))


def band_widths(size: int) -> tuple[int, ...]:
    """The band widths ``w`` the seam ratio is taken at: 1, 2 and ``N / 32``
    (each at most ``N / 2``, so that two bands fit in a face)."""
    return tuple(sorted({1, max(1, min(2, size // 2)), band_width(size)}))


def _best_scale(measures: list[tuple[float, float]]) -> tuple[float, float, float]:
    # measures: (cross, inner) at band_widths(N) in increasing order; the last is the
    # coarse scale. score = min(FINE_WEIGHT * min(fine ratios), coarse ratio).
    ratios = [c / (i + SEAM_FLOOR) for c, i in measures]
    if len(ratios) == 1:
        return measures[0][0], measures[0][1], ratios[0]
    k_fine = int(np.argmin(ratios[:-1]))
    fine, coarse = FINE_WEIGHT * ratios[k_fine], ratios[-1]
    k = k_fine if fine < coarse else len(ratios) - 1
    return measures[k][0], measures[k][1], min(fine, coarse)


def check_cube_seams(
    faces: np.ndarray,
    *,
    threshold: float = DEFAULT_SEAM_THRESHOLD,
    corner_threshold: float = DEFAULT_CORNER_THRESHOLD,
    alpha_channel: int | None = None,
    min_size: int = MIN_CONCLUSIVE_SIZE,
) -> SeamReport:
    """Check that the faces of a cube map continue each other across every edge.

    Parameters
    ----------
    faces : array_like, shape ``(6, N, N, C)``
        Linear colour (HDR, or LDR decoded to linear), faces in face order.
    threshold : float, keyword-only
        Largest seam ratio an edge may have and pass (default 1.9).
    corner_threshold : float, keyword-only
        Largest seam ratio a corner may have and pass (default 4.0).
    alpha_channel : int, optional, keyword-only
        Channel index of alpha, left out of the check.
    min_size : int, keyword-only
        Faces smaller than this (default 64) are measured, but the verdict is
        not conclusive: ``conclusive`` is False and ``passed`` True whatever the
        scores (each edge and corner still says whether it passed its
        threshold). Pass 1 to judge every size.

    Returns
    -------
    SeamReport
        Per edge and per corner ``cross``, ``inner``, ``score``, ``passed``;
        overall ``passed`` (every edge and every corner passes, or the faces
        are smaller than ``min_size``) and ``conclusive``.

    Raises
    ------
    InvalidInputError
        ``faces`` is not ``(6, N, N, C)``, holds NaN or infinite values (their
        count is given), or a threshold is not a positive number.

    Notes
    -----
    ``ratio(w) = mean|a0 - b0| / (mean(|a0 - a1| + |b0 - b1|) / 2 + 1e-3)`` and
    ``score = min(2 min(ratio(1), ratio(2)), ratio(N/32))`` in the domain ``p = y / (1 + y)``,
    ``y = x / median luminance``, with ``a0, a1`` (``b0, b1``) the first and
    second ``w``-line bands of one face (the other) from the edge, box-filtered
    along it. See the module docstring.
    """
    f = np.asarray(faces)
    if f.ndim != 4 or f.shape[0] != 6 or f.shape[1] != f.shape[2] or f.shape[1] < 1:
        raise InvalidInputError(f"cube faces must have shape (6, N, N, C); got {tuple(f.shape)}")
    for name, value in (("threshold", threshold), ("corner threshold", corner_threshold)):
        if not (isinstance(value, (int, float, np.floating)) and np.isfinite(value) and value > 0):
            raise InvalidInputError(f"the seam {name} must be a positive number; got {value!r}")
    bad = count_nonfinite(f)
    if bad:
        raise InvalidInputError(
            f"the cube holds {bad} NaN or infinite values; the seam check needs finite texels "
            "(replace them first, e.g. with --fix-nonfinite when converting)"
        )
    n = f.shape[1]
    p = _Toned(f, _colour_channels(f.shape[-1], alpha_channel))
    trivial = n == 1
    widths = band_widths(n)
    edge_reports = []
    for e in cube_edges():
        cross, inner, score = _best_scale(_edge_measures(p, e, widths))
        score = 0.0 if trivial else score
        edge_reports.append(EdgeReport(e, cross, inner, score, bool(score <= threshold)))
    corner_reports = []
    for c in cube_corners():
        cross, inner, score = _best_scale([_corner_measure(p, c, w) for w in widths])
        score = 0.0 if trivial else score
        corner_reports.append(CornerReport(c, cross, inner, score, bool(score <= corner_threshold)))
    passed = all(r.passed for r in edge_reports) and all(r.passed for r in corner_reports)
    conclusive = n >= min_size or trivial
    return SeamReport(
        tuple(edge_reports),
        tuple(corner_reports),
        float(threshold),
        float(corner_threshold),
        n,
        passed or not conclusive,
        conclusive,
    )
