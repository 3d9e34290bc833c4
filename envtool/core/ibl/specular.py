"""GGX-prefiltered specular cube mip chains (the first sum of Karis' split sum).

Level ``i`` of ``L`` has perceptual roughness ``r = i / (L - 1)`` and GGX
``alpha = r^2`` (the convention of the Khronos glTF-IBL-Sampler and sample
viewer), and holds, for every texel direction ``n`` (with ``n = v = r``),

    P(n) = integral L(l) D(h) (n.l)+ dl  /  integral D(h) (n.l)+ dl,

``h = (n + l) / |n + l|``: the lobe Karis (2013) prefilters, with the ``n.l``
weighting, normalised so that a constant environment stays constant at every
level. Level 0 is the area-filtered cube itself.

Two ways of computing ``P``, chosen per level:

``exact``
    The integral as a sum over every texel of an area-filtered source level
    (``chain.area_mip_chain``) with its exact solid angle. With
    ``n = v``, ``D(h)`` depends on ``n.l`` only, so the weights are one
    function of one matrix product. Used where the work (output texels x
    source texels) is small: the rough levels, and every level at
    ``quality="reference"`` (then against the full-resolution level 0).
``filtered importance sampling``
    Křivánek and Colbert (2008), "Real-time shading with filtered importance
    sampling": stratified GGX samples (``ggx.ggx_half_vectors``), each looked
    up trilinearly in the area mip chain at the level whose texel solid angle
    matches the sample's, ``lod = 1/2 log2(omega_s / omega_p) + bias`` with
    ``omega_s = 1 / (K pdf(l))``, ``pdf(l) = D(h) / 4`` for ``n = v`` (bias 0 here:
    Křivánek and Colbert add 1, which blurs 2-3x more than the stratified
    samples need, measured in docs/ibl.md). A sun
    of 10^5 is spread over each sample's footprint instead of landing in
    single texels, so there are no fireflies, and lookups are seamless across
    face edges (``chain.CubeChain``).

    Filtered samples still smear a sun over footprints that do not match the
    lobe (bright ghosts near the sun at small ``r``, a glow on the far side at
    large ``r``). So the environment is split first: ``peaks`` are the
    radiance above ``PEAK_RATIO`` times the mean (at most ``PEAK_TEXELS``
    texels of level 0), convolved exactly as a sparse sum; the rest, whose
    range is then at most ``PEAK_RATIO : 1`` above the mean, is sampled. The
    two add up to the whole because the lobe is linear in ``L``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envtool.core import conventions
from envtool.core._shared.arrays import saturate
from envtool.core.ibl import ggx
from envtool.core.ibl.chain import CubeChain, area_mip_chain
from envtool.errors import ParameterError

__all__ = [
    "QUALITIES",
    "QualitySettings",
    "quality_settings",
    "level_count",
    "level_roughness",
    "ggx_convolve_exact",
    "prefilter_specular",
    "REFERENCE_MAX_WORK",
]

QUALITIES = ("draft", "default", "high", "reference")

#: texels brighter than this times the mean radiance are convolved exactly (see above)
PEAK_RATIO = 16.0
#: at most this many texels of level 0 go to the exact sum (the brightest)
PEAK_TEXELS = 512

#: weights evaluated by ``quality="reference"`` before it refuses (about a minute on 2 cores)
REFERENCE_MAX_WORK = 2.0e10


@dataclass(frozen=True)
class QualitySettings:
    """How one ``--quality`` computes each level.

    Attributes
    ----------
    rings, per_ring : int
        Filtered importance sampling: ``rings * per_ring`` samples per texel.
    exact_budget : float
        A level is convolved exactly when output texels x source texels is at
        most this (``inf``: always, against level 0).
    texels_per_alpha : float
        Exact convolution: the source level has at least this many texels per
        face edge per radian of ``alpha`` (``N >= texels_per_alpha / alpha``).
    lod_bias : float
        Added to Křivánek and Colbert's level of detail.
    """

    rings: int
    per_ring: int
    exact_budget: float
    texels_per_alpha: float
    lod_bias: float


_QUALITY = {
    "draft": QualitySettings(6, 6, 4e6, 3.0, 0.0),
    "default": QualitySettings(8, 8, 1.2e7, 4.0, 0.0),
    "high": QualitySettings(16, 12, 6e7, 6.0, 0.0),
    "reference": QualitySettings(0, 0, math.inf, math.inf, 0.0),
}


def quality_settings(quality: str) -> QualitySettings:
    if quality not in _QUALITY:
        raise ParameterError(f"unknown quality {quality!r}; use one of {', '.join(QUALITIES)}")
    return _QUALITY[quality]


def level_count(size: int, min_size: int = 4) -> int:
    """Levels from ``size`` down to ``min_size`` by halving (``size`` 256 -> 7, 64 -> 5)."""
    count = 1
    while size > min_size and size % 2 == 0:
        size //= 2
        count += 1
    return count


def level_roughness(levels: int) -> list[float]:
    """Perceptual roughness of each level: ``i / (levels - 1)``."""
    if levels == 1:
        return [0.0]
    return [i / (levels - 1) for i in range(levels)]


def _check_faces(faces) -> np.ndarray:
    f = np.asarray(faces, dtype=np.float32)
    if f.ndim != 4 or f.shape[0] != 6 or f.shape[1] != f.shape[2]:
        raise ParameterError(f"cube faces must have shape (6, N, N, C); got {tuple(f.shape)}")
    return f


def ggx_convolve_exact(
    source: np.ndarray, dirs: np.ndarray, roughness: float, *, block: int = 1 << 22
) -> np.ndarray:
    """The prefiltered lobe at arbitrary directions, by brute-force integration.

    Parameters
    ----------
    source : ndarray, shape ``(6, N, N, C)``
        The environment (area-filtered texels).
    dirs : ndarray, shape ``(M, 3)``
        Unit directions ``n = v``.
    roughness : float
        Perceptual roughness ``r > 0``; ``alpha = r^2``.

    Returns
    -------
    ndarray, shape ``(M, C)``, float32
        ``sum L D (n.l)+ omega / sum D (n.l)+ omega`` over every source texel,
        with exact texel solid angles.
    """
    source = _check_faces(source)
    n = source.shape[1]
    channels = source.shape[3]
    alpha = ggx.alpha_of(roughness)
    src_dirs = conventions.face_directions(n, dtype=np.float32).reshape(-1, 3)
    omega = np.tile(conventions.face_texel_solid_angles(n).ravel(), 6).astype(np.float32)
    values = np.concatenate(
        [source.reshape(-1, channels), np.ones((src_dirs.shape[0], 1), np.float32)], 1
    )
    dirs = np.asarray(dirs, dtype=np.float32).reshape(-1, 3)
    out = np.empty((dirs.shape[0], channels), np.float32)
    rows = max(1, block // src_dirs.shape[0])
    src_t = np.ascontiguousarray(src_dirs.T)
    for start in range(0, dirs.shape[0], rows):
        nol = dirs[start : start + rows] @ src_t
        weight = ggx.ggx_d_of_nol(nol, alpha)
        weight *= np.maximum(nol, 0.0)
        weight *= omega
        acc = (weight @ values).astype(np.float64)
        out[start : start + rows] = acc[:, :channels] / np.maximum(acc[:, channels:], 1e-30)
    return out


def _exact_source_size(alpha: float, base: int, settings: QualitySettings) -> int:
    if math.isinf(settings.texels_per_alpha):
        return base
    need = settings.texels_per_alpha / max(alpha, 1e-6)
    size = 8
    while size < need and size < base:
        size *= 2
    return min(size, base)


def split_peaks(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split a cube into a bounded background and its brightest texels.

    Returns
    -------
    background : ndarray, ``(6, N, N, C)``
        ``faces`` with every texel above the threshold scaled down to it
        (all channels alike, so hues stay).
    peak_dirs : ndarray, ``(P, 3)``
        Directions of the texels above the threshold.
    peak_energy : ndarray, ``(P, C)``
        Their radiance above the threshold times their solid angle.
    """
    n, channels = faces.shape[1], faces.shape[3]
    omega = _solid_angles(n)
    level = faces.max(axis=3) if channels > 1 else faces[..., 0]
    mean = float((level * omega).sum() / (4 * np.pi))
    flat = level.ravel()
    threshold = PEAK_RATIO * max(mean, 1e-30)
    if flat.size > PEAK_TEXELS:
        threshold = max(threshold, float(np.partition(flat, -PEAK_TEXELS)[-PEAK_TEXELS]))
    bright = level > threshold
    if not bright.any():
        return faces, np.zeros((0, 3), np.float32), np.zeros((0, channels), np.float32)
    scale = np.ones_like(level)
    scale[bright] = threshold / level[bright]
    background = (faces * scale[..., None]).astype(np.float32)
    peak_energy = ((faces - background) * omega[..., None])[bright]
    peak_dirs = conventions.face_directions(n, dtype=np.float32)[bright]
    return background, peak_dirs, peak_energy.astype(np.float32)


def _solid_angles(n: int) -> np.ndarray:
    return np.broadcast_to(conventions.face_texel_solid_angles(n)[None], (6, n, n))


def lobe_integral(alpha: float) -> float:
    """``integral D(h) (n.l)+ dl`` for ``n = v`` (the normaliser of the lobe), by 1-D quadrature."""
    t = (np.arange(200000) + 0.5) / 200000  # n.l = 1 - t^2: dense where narrow lobes live
    nol = 1.0 - t * t
    return float(2 * np.pi * (ggx.ggx_d_of_nol(nol, alpha) * nol * 2 * t).sum() / t.size)


def _peaks_level(dirs, peak_dirs, peak_energy, alpha, block=1 << 22) -> np.ndarray:
    out = np.zeros((dirs.shape[0], peak_energy.shape[1]), np.float32)
    if peak_dirs.shape[0] == 0:
        return out
    rows = max(1, block // peak_dirs.shape[0])
    norm = np.float32(1.0 / lobe_integral(alpha))
    peak_t = np.ascontiguousarray(peak_dirs.T)
    for start in range(0, dirs.shape[0], rows):
        nol = dirs[start : start + rows] @ peak_t
        weight = ggx.ggx_d_of_nol(nol, alpha) * np.maximum(nol, 0.0)
        out[start : start + rows] = (weight @ peak_energy) * norm
    return out


def _frames(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # a tangent frame per direction, continuous except where n is near +-Y
    up = np.where(np.abs(dirs[:, 1:2]) < 0.999, [[0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]])
    t = np.cross(up, dirs)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(dirs, t)
    return t.astype(np.float32), b.astype(np.float32)


def _fis_level(
    chain: CubeChain, dirs: np.ndarray, alpha: float, settings: QualitySettings
) -> np.ndarray:
    h, pdf_h = ggx.ggx_half_vectors(alpha, settings.rings, settings.per_ring)
    # l = reflect(-v, h) with v = n: l = 2 (n.h) h - n, in the tangent frame
    nol = 2.0 * h[:, 2] ** 2 - 1.0
    keep = nol > 0
    h, pdf_h, nol = h[keep], pdf_h[keep], nol[keep]
    count = h.shape[0]
    # pdf of l for n = v: pdf_h / (4 v.h) = D(h) / 4
    pdf_l = pdf_h / (4.0 * h[:, 2])
    base = chain.sizes[0]
    omega_texel = 4.0 * np.pi / (6.0 * base * base)
    omega_sample = 1.0 / (h.shape[0] * pdf_l)
    lods = np.maximum(0.5 * np.log2(omega_sample / omega_texel) + settings.lod_bias, 0.0)
    t, b = _frames(dirs)
    # the weights normalised first: the sum is then a convex combination of
    # the lookups, which cannot overflow float32 however bright they are
    weights = (nol / nol.sum()).astype(np.float32)
    acc = np.zeros((dirs.shape[0], chain.channels), np.float32)
    for k in range(count):
        a = np.float32(2.0 * h[k, 2] * h[k, 0])
        c = np.float32(2.0 * h[k, 2] * h[k, 1])
        e = np.float32(nol[k])
        ldir = t * a + b * c + dirs * e
        acc += weights[k] * chain.lookup_lod(ldir, lods[k])
    return acc


def prefilter_specular(
    faces: np.ndarray,
    *,
    levels: int | None = None,
    quality: str = "default",
    min_size: int = 4,
    progress=None,
) -> list[np.ndarray]:
    """GGX-prefiltered specular mip chain of a cube map.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``
        Linear radiance, area-filtered at level 0; ``N`` a power of two.
    levels : int, optional, keyword-only
        Number of levels; default from ``N`` down to ``min_size`` (256 -> 7 levels).
    quality : {"draft", "default", "high", "reference"}, keyword-only
        ``reference`` integrates every level by brute force against level 0
        with exact texel solid angles (refused above ``REFERENCE_MAX_WORK``
        weights); the others trade samples for speed (``docs/ibl.md``).
    min_size : int, keyword-only
        Smallest face size of the default chain.
    progress : callable, optional
        Called with the finished fraction in ``[0, 1]``.

    Returns
    -------
    list of ndarray
        Level ``i`` is ``(6, N >> i, N >> i, C)`` float32 with perceptual
        roughness ``i / (levels - 1)``.

    References
    ----------
    Karis (2013), "Real shading in Unreal Engine 4". Křivánek and Colbert
    (2008), "Real-time shading with filtered importance sampling".
    """
    faces = _check_faces(faces)
    n = faces.shape[1]
    settings = quality_settings(quality)
    count = level_count(n, min_size) if levels is None else int(levels)
    if count < 1 or (n >> (count - 1)) < 1 or n % (1 << (count - 1)):
        raise ParameterError(f"{count} levels do not fit a {n}x{n} cube (halving each level)")
    sizes = [n >> i for i in range(count)]
    if quality == "reference":
        work = sum(6.0 * s * s for s in sizes[1:]) * 6.0 * n * n
        if work > REFERENCE_MAX_WORK:
            raise ParameterError(
                f"quality reference at {n}x{n} needs {work:.2g} weight evaluations (the limit is "
                f"{REFERENCE_MAX_WORK:.0e}); use a smaller --size or quality high"
            )
    # radiance near the float32 range (3e38 is a legal EXR value) can overflow
    # the float32 sums of a level: those texels saturate, silently, as an
    # exposure does (``arrays.saturate``)
    with np.errstate(over="ignore", invalid="ignore"):
        return _prefilter_levels(faces, quality, settings, sizes, progress)


def _prefilter_levels(faces, quality, settings, sizes, progress) -> list[np.ndarray]:
    n, count = sizes[0], len(sizes)
    if quality == "reference":
        background, peak_dirs, peak_energy = faces, np.zeros((0, 3), np.float32), None
    else:
        background, peak_dirs, peak_energy = split_peaks(faces)
    chain_levels = area_mip_chain(background)  # level 0 may be the caller's array: kept
    chain_levels[1:] = [saturate(level) for level in chain_levels[1:]]
    chain = None
    rough = level_roughness(count)
    result = [faces.copy()]
    for i in range(1, count):
        alpha = ggx.alpha_of(rough[i])
        dirs = conventions.face_directions(sizes[i], dtype=np.float32).reshape(-1, 3)
        src = _exact_source_size(alpha, n, settings)
        if dirs.shape[0] * 6.0 * src * src <= settings.exact_budget:
            source = chain_levels[int(round(math.log2(n // src)))]
            level = ggx_convolve_exact(source, dirs, rough[i])
        else:
            chain = CubeChain(chain_levels) if chain is None else chain
            level = _fis_level(chain, dirs, alpha, settings)
        if peak_dirs.shape[0]:
            level += _peaks_level(dirs, peak_dirs, peak_energy, alpha)
        result.append(saturate(level).reshape(6, sizes[i], sizes[i], -1))
        if progress is not None:
            progress(i / max(count - 1, 1))
    return result
