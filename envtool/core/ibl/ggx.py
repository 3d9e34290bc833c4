"""GGX (Trowbridge-Reitz) microfacet terms: the prefilter, the BRDF table and the preview use them.

Roughness follows the glTF 2.0 metallic-roughness model and Karis (2013):
perceptual roughness ``r`` in ``[0, 1]``, GGX ``alpha = r^2``.

References
----------
Walter, Marschner, Li and Torrance (2007), "Microfacet models for refraction
through rough surfaces" (the GGX distribution). Karis (2013), "Real shading in
Unreal Engine 4" (split sum, importance sampling). Heitz (2014),
"Understanding the masking-shadowing function in microfacet-based BRDFs"
(height-correlated Smith). Lagarde and de Rousiers (2014), "Moving Frostbite to
PBR", and Filament's ``V_SmithGGXCorrelated``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "alpha_of",
    "ggx_d",
    "ggx_d_of_nol",
    "v_smith_ggx_correlated",
    "fresnel_schlick_weight",
    "ggx_half_vectors",
]


def alpha_of(roughness: float) -> float:
    """GGX ``alpha`` of a perceptual roughness: ``r^2``."""
    return float(roughness) ** 2


def ggx_d(noh, alpha: float):
    """GGX normal distribution ``D(h) = a^2 / (pi ((n.h)^2 (a^2 - 1) + 1)^2)``."""
    a2 = alpha * alpha
    d = noh * noh * (a2 - 1.0) + 1.0
    return a2 / (np.pi * d * d)


def ggx_d_of_nol(nol, alpha: float):
    """``D(h)`` for ``n = v``, as a function of ``n.l`` alone: ``(n.h)^2 = (1 + n.l) / 2``."""
    a2 = alpha * alpha
    d = (1.0 + nol) * 0.5 * (a2 - 1.0) + 1.0
    return a2 / (np.pi * d * d)


def v_smith_ggx_correlated(nov, nol, alpha: float):
    """Height-correlated Smith ``G / (4 n.l n.v)``, as Filament's ``V_SmithGGXCorrelated``."""
    a2 = alpha * alpha
    ggx_l = nov * np.sqrt((-nol * a2 + nol) * nol + a2)
    ggx_v = nol * np.sqrt((-nov * a2 + nov) * nov + a2)
    return 0.5 / np.maximum(ggx_v + ggx_l, 1e-30)


def fresnel_schlick_weight(voh):
    """Schlick's ``(1 - v.h)^5``: ``F = F0 + (1 - F0) * weight``."""
    return (1.0 - np.clip(voh, 0.0, 1.0)) ** 5


def ggx_half_vectors(alpha: float, rings: int, per_ring: int) -> tuple[np.ndarray, np.ndarray]:
    """A stratified set of GGX half vectors in the tangent frame (+z = normal).

    ``rings`` strata of equal probability in ``cos(theta_h)`` (their midpoints
    through the inverse CDF of Walter et al. 2007), ``per_ring`` equally spaced
    azimuths each, every ring turned by the golden angle.

    Returns
    -------
    h : ndarray, shape ``(rings * per_ring, 3)``
    pdf_h : ndarray, shape ``(rings * per_ring,)``
        ``D(h) (n.h)``, the density of ``h`` per steradian.
    """
    xi = (np.arange(rings) + 0.5) / rings
    a2 = alpha * alpha
    cos2 = (1.0 - xi) / (1.0 + (a2 - 1.0) * xi)
    cos_t = np.sqrt(cos2)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos2))
    phi = 2 * np.pi * (np.arange(per_ring) + 0.5) / per_ring
    golden = np.pi * (3.0 - np.sqrt(5.0))
    phi = phi[None, :] + golden * np.arange(rings)[:, None]
    h = np.stack(
        [
            sin_t[:, None] * np.cos(phi),
            sin_t[:, None] * np.sin(phi),
            np.broadcast_to(cos_t[:, None], phi.shape),
        ],
        -1,
    ).reshape(-1, 3)
    pdf = ggx_d(h[:, 2], alpha) * h[:, 2]
    return h, pdf
