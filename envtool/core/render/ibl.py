"""Spheres lit by image-based lighting: the split sum against brute-force integration.

A row of spheres of perceptual roughness ``r`` from 0 to 1, metallic (base
colour ``METAL_F0``) and dielectric (``F0 = 0.04``, diffuse albedo
``DIELECTRIC_ALBEDO``), seen orthographically from +Z (``v = +z``), each shaded
two ways with the same BRDF (GGX ``D`` with ``alpha = r^2``, Filament's
height-correlated Smith ``V``, Schlick's Fresnel, Lambert diffuse):

``split_sum``
    as an engine does (Karis 2013): the prefiltered chain looked up
    trilinearly at ``lod = r (L - 1)`` in the dominant direction of
    Lagarde and de Rousiers (2014, "Moving Frostbite to PBR", section 4.9.3;
    Filament does the same), ``lerp(n, r, s (sqrt(s) + alpha))`` with
    ``s = 1 - alpha``, which corrects most of the split sum's ``n = v = r``
    error at grazing angles, times
    ``F0 A + B`` from the BRDF table (bilinear), plus the irradiance cube at
    the normal times the diffuse albedo;
``brute_force``
    the reflected radiance integrated over every texel of an area-filtered
    copy of the source, ``sum (c / pi + D V F) L (n.l) omega``, with no
    approximation but the source's resolution (a mirror, ``r = 0``, is a
    lookup of the source at the reflected direction).

The difference is the split-sum approximation plus every error of the
prefiltered files: what ``envtool preview ibl`` shows and scores.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envtool.core import conventions
from envtool.core.cube.sampling import sample_cube
from envtool.core.ibl import ggx
from envtool.core.ibl.chain import CubeChain, area_mip_chain

__all__ = [
    "METAL_F0",
    "DIELECTRIC_F0",
    "DIELECTRIC_ALBEDO",
    "SphereView",
    "sphere_view",
    "shade_split_sum",
    "shade_brute_force",
    "sample_lut",
]

METAL_F0 = np.array([0.95, 0.93, 0.88], np.float32)  # silver-like (Karis 2013 table)
DIELECTRIC_F0 = np.array([0.04, 0.04, 0.04], np.float32)
DIELECTRIC_ALBEDO = np.array([0.8, 0.8, 0.8], np.float32)


@dataclass(frozen=True)
class SphereView:
    """The pixels of a sphere of ``diameter`` pixels: mask, normals, reflected directions."""

    mask: np.ndarray  # (D, D) bool
    normals: np.ndarray  # (P, 3) of the masked pixels
    reflected: np.ndarray  # (P, 3)
    nov: np.ndarray  # (P,)


def sphere_view(diameter: int) -> SphereView:
    c = (np.arange(diameter) + 0.5) / diameter * 2 - 1
    y, x = np.meshgrid(-c, c, indexing="ij")  # row 0 at the top: +y up
    rr = x * x + y * y
    mask = rr < 1.0
    n = np.stack([x[mask], y[mask], np.sqrt(np.maximum(0, 1 - rr[mask]))], -1)
    nov = np.clip(n[:, 2], 1e-4, 1.0)
    reflected = 2 * nov[:, None] * n - np.array([0.0, 0.0, 1.0])
    return SphereView(mask, n.astype(np.float32), reflected.astype(np.float32), nov)


def _image(view: SphereView, values: np.ndarray) -> np.ndarray:
    out = np.zeros(view.mask.shape + (3,), np.float32)
    out[view.mask] = values
    return out


def dominant_direction(view: SphereView, roughness: float) -> np.ndarray:
    """Lagarde and de Rousiers' (2014) specular dominant direction, unit ``(P, 3)``."""
    alpha = ggx.alpha_of(roughness)
    smooth = 1.0 - alpha
    t = smooth * (np.sqrt(smooth) + alpha)
    d = view.normals * (1 - t) + view.reflected * t
    return (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)


def sample_lut(lut: np.ndarray, nov: np.ndarray, roughness: float) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear lookup of ``(A, B)`` in a table laid out as ``envtool.core.ibl.brdf``."""
    height, width = lut.shape[:2]
    x = np.clip(nov * width - 0.5, 0, width - 1)
    y = np.clip(roughness * height - 0.5, 0, height - 1)
    x0 = np.minimum(np.floor(x).astype(int), width - 2) if width > 1 else np.zeros_like(x, int)
    y0 = min(int(np.floor(y)), height - 2) if height > 1 else 0
    fx = (x - x0)[:, None] if width > 1 else np.zeros((x.size, 1))
    fy = (y - y0) if height > 1 else 0.0
    x1 = np.minimum(x0 + 1, width - 1)
    y1 = min(y0 + 1, height - 1)
    row0 = lut[y0, x0] * (1 - fx) + lut[y0, x1] * fx
    row1 = lut[y1, x0] * (1 - fx) + lut[y1, x1] * fx
    ab = row0 * (1 - fy) + row1 * fy
    return ab[:, 0], ab[:, 1]


def shade_split_sum(
    view: SphereView,
    specular: CubeChain,
    irradiance: CubeChain,
    lut: np.ndarray,
    roughness: float,
    metallic: bool,
) -> np.ndarray:
    """An ``(D, D, 3)`` image of one sphere shaded as an engine does."""
    lod = roughness * (len(specular.levels) - 1)
    prefiltered = specular.lookup_lod(dominant_direction(view, roughness), lod)[:, :3]
    a, b = sample_lut(lut, view.nov, roughness)
    f0 = METAL_F0 if metallic else DIELECTRIC_F0
    colour = prefiltered * (f0[None, :] * a[:, None] + b[:, None])
    if not metallic:
        colour += DIELECTRIC_ALBEDO * irradiance.lookup(view.normals, 0)[:, :3]
    return _image(view, colour)


def shade_brute_force(
    view: SphereView, source: np.ndarray, roughness: float, *, max_source: int = 64
) -> tuple[np.ndarray, np.ndarray]:
    """Metallic and dielectric ``(D, D, 3)`` images by integrating over the source texels.

    The source is the area mip at most ``max_source`` with at least 3 texels
    per ``alpha`` per face edge (resampled bilinearly where the source is
    coarser); a mirror (``r = 0``) is looked up in the full-resolution source.
    """
    source = np.asarray(source, dtype=np.float32)[..., :3]
    chain = area_mip_chain(source)
    nov = view.nov
    diffuse = _diffuse_integral(view, chain)
    if roughness <= 0:
        radiance = CubeChain(chain[:1]).lookup(view.reflected, 0)
        fc = ggx.fresnel_schlick_weight(nov)[:, None]
        metal = radiance * (METAL_F0 + (1 - METAL_F0) * fc)
        dielectric = radiance * (DIELECTRIC_F0 + (1 - DIELECTRIC_F0) * fc)
        dielectric += DIELECTRIC_ALBEDO / np.pi * diffuse
        return _image(view, metal), _image(view, dielectric)
    alpha = ggx.alpha_of(roughness)
    want = min(max_source, 6.0 / alpha)
    level = next((lv for lv in chain if lv.shape[1] <= want), chain[-1])
    if level.shape[1] < want / 2:  # too coarse for the lobe: resample it finer (bilinear)
        n = level.shape[1]
        while n < want / 2:
            n *= 2
        fine = conventions.face_directions(n, dtype=np.float32).reshape(-1, 3)
        level = sample_cube(level, fine).reshape(6, n, n, -1)
    n = level.shape[1]
    dirs = conventions.face_directions(n, dtype=np.float32).reshape(-1, 3)
    omega = np.tile(conventions.face_texel_solid_angles(n).ravel(), 6).astype(np.float32)
    values = level.reshape(-1, 3) * omega[:, None]
    v = np.array([0.0, 0.0, 1.0], np.float32)
    a_term = np.zeros((nov.size, 3), np.float32)
    b_term = np.zeros((nov.size, 3), np.float32)
    rows = max(1, (1 << 21) // dirs.shape[0])
    for start in range(0, nov.size, rows):
        sl = slice(start, start + rows)
        nrm = view.normals[sl]
        nol = nrm @ dirs.T
        h = dirs[None, :, :] + v
        h /= np.linalg.norm(h, axis=-1, keepdims=True)
        noh = np.einsum("pk,tk->pt", nrm, h[0])
        voh = h[0, :, 2][None, :]
        nv = nov[sl, None].astype(np.float32)
        lit = np.maximum(nol, 0.0)
        f = ggx.ggx_d(noh, alpha) * ggx.v_smith_ggx_correlated(nv, lit, alpha) * lit
        f = np.where(nol > 0, f, 0.0).astype(np.float32)
        fc = ggx.fresnel_schlick_weight(voh).astype(np.float32)
        a_term[sl] = (f * (1 - fc)) @ values
        b_term[sl] = (f * fc) @ values
    metal = METAL_F0 * a_term + b_term
    dielectric = DIELECTRIC_F0 * a_term + b_term + DIELECTRIC_ALBEDO / np.pi * diffuse
    return _image(view, metal), _image(view, dielectric)


def _diffuse_integral(view: SphereView, chain: list[np.ndarray]) -> np.ndarray:
    level = next((lv for lv in chain if lv.shape[1] <= 32), chain[-1])
    n = level.shape[1]
    dirs = conventions.face_directions(n, dtype=np.float32).reshape(-1, 3)
    omega = np.tile(conventions.face_texel_solid_angles(n).ravel(), 6).astype(np.float32)
    weight = np.maximum(view.normals @ dirs.T, 0.0) * omega
    return weight @ level.reshape(-1, 3)
