"""The split-sum BRDF table (the second sum of Karis 2013).

For ``n.v`` and perceptual roughness ``r`` (GGX ``alpha = r^2``), with ``n = +z``
and ``v = (sqrt(1 - nov^2), 0, nov)``,

    integral f(l, v) (n.l) dl = F0 * A + B,
    A = integral D V (1 - Fc) (n.l) dl,    B = integral D V Fc (n.l) dl,

where ``V`` is the height-correlated Smith visibility (Filament's
``V_SmithGGXCorrelated``, ``G / (4 n.l n.v)``) and ``Fc = (1 - v.h)^5``
(Schlick 1994). Integrated by stratified importance sampling of ``h``
(``ggx.ggx_half_vectors``), for which the weight of each sample is
``4 V (n.l) (v.h) / (n.h)``.

Layout: column ``i`` is ``n.v = (i + 1/2) / W``, row ``j`` counted from the top
is ``r = (j + 1/2) / H``; channel 0 (R) is ``A``, channel 1 (G) ``B``.
"""

from __future__ import annotations

import numpy as np

from envtool.core.ibl import ggx
from envtool.errors import ParameterError

__all__ = ["brdf_lut", "brdf_scale_bias", "LUT_SAMPLES"]

#: (rings, azimuths) of the stratified samples per quality
#: (many rings: the n.l > 0 cut-off near grazing n.v converges as 1 / rings; docs/ibl.md)
LUT_SAMPLES = {"draft": (128, 8), "default": (512, 8), "high": (1024, 16), "reference": (2048, 32)}


def brdf_scale_bias(nov: np.ndarray, roughness: float, *, rings: int = 512, per_ring: int = 8):
    """Karis' ``(A, B)`` at one roughness for an array of ``n.v`` in ``(0, 1]``.

    Returns
    -------
    a, b : ndarray, shape of ``nov``, float64
    """
    nov = np.asarray(nov, dtype=np.float64)
    alpha = max(ggx.alpha_of(roughness), 1e-4)
    h, _ = ggx.ggx_half_vectors(alpha, rings, per_ring)
    v = np.stack([np.sqrt(np.maximum(0.0, 1.0 - nov * nov)), np.zeros_like(nov), nov], -1)
    voh = v.reshape(-1, 3) @ h.T  # (M, K)
    noh = h[:, 2][None, :]
    nol = 2.0 * voh * noh - nov.reshape(-1, 1)  # (l = 2 (v.h) h - v).z
    valid = (nol > 0) & (voh > 0)
    nol_c = np.where(valid, nol, 0.0)
    vis = ggx.v_smith_ggx_correlated(nov.reshape(-1, 1), nol_c, alpha)
    g_vis = np.where(valid, 4.0 * vis * nol_c * voh / noh, 0.0)
    fc = ggx.fresnel_schlick_weight(voh)
    count = h.shape[0]
    a = ((1.0 - fc) * g_vis).sum(axis=1) / count
    b = (fc * g_vis).sum(axis=1) / count
    return a.reshape(nov.shape), b.reshape(nov.shape)


def brdf_lut(
    width: int = 128, height: int | None = None, *, quality: str = "default"
) -> np.ndarray:
    """The split-sum BRDF table of Karis (2013).

    Parameters
    ----------
    width, height : int
        Columns (``n.v``) and rows (roughness); ``height`` defaults to ``width``.
    quality : {"draft", "default", "high", "reference"}, keyword-only
        Samples per texel: 1024, 4096, 16384 or 65536 (rings x azimuths:
        ``LUT_SAMPLES``; benchmarks/bench_ibl.py measures the default's largest
        error against 32768).

    Returns
    -------
    ndarray, shape ``(height, width, 2)``, float32
        ``[..., 0]`` the scale ``A``, ``[..., 1]`` the bias ``B``; column ``i``
        at ``n.v = (i + 1/2) / width``, row ``j`` (from the top) at roughness
        ``(j + 1/2) / height``.

    References
    ----------
    Karis (2013), "Real shading in Unreal Engine 4"; Heitz (2014); Filament's
    ``DFV`` table (height-correlated Smith).
    """
    height = width if height is None else height
    for name, value in (("width", width), ("height", height)):
        if not 1 <= int(value) <= 4096:
            raise ParameterError(f"the BRDF table {name} must be 1-4096, got {value}")
    if quality not in LUT_SAMPLES:
        raise ParameterError(f"unknown quality {quality!r}; use one of {', '.join(LUT_SAMPLES)}")
    rings, per_ring = LUT_SAMPLES[quality]
    nov = (np.arange(int(width)) + 0.5) / int(width)
    out = np.empty((int(height), int(width), 2), np.float32)
    for j in range(int(height)):
        a, b = brdf_scale_bias(nov, (j + 0.5) / int(height), rings=rings, per_ring=per_ring)
        out[j, :, 0] = a
        out[j, :, 1] = b
    return out
