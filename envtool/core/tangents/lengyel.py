"""Lengyel's per-triangle tangents (Lengyel 2001), summed per welded vertex.

Per triangle ``r = 1 / (dST1.x dST2.y - dST1.y dST2.x)``,
``T = (dST2.y E1 - dST1.y E2) r``, ``B = (dST1.x E2 - dST2.x E1) r``, both summed
over the triangles of every welded vertex, ``T`` made orthogonal to the normal
(Gram-Schmidt) and ``w = sign(dot(cross(N, T), B))``.
"""

from __future__ import annotations

import numpy as np

from envtool.core.tangents.frames import (
    DEFAULT_TANGENT,
    PreparedMesh,
    TangentResult,
    finish,
    finish_empty,
)
from envtool.core.tangents.mesh import FLT_MIN, cross, normalize

__all__ = ["lengyel"]


def lengyel(mesh: PreparedMesh) -> TangentResult:
    n_tri = mesh.p.shape[0]
    n_corner = 3 * n_tri
    tangents = np.tile(np.array(DEFAULT_TANGENT), (n_corner, 1))
    if n_tri == 0:
        return finish_empty(mesh, "lengyel")
    p, uv = mesh.p, mesh.uv
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    st1 = uv[:, 1] - uv[:, 0]
    st2 = uv[:, 2] - uv[:, 0]
    det = st1[:, 0] * st2[:, 1] - st1[:, 1] * st2[:, 0]
    position_area = np.sqrt(np.einsum("ij,ij->i", *(2 * [cross(e1, e2)])))
    usable = (np.abs(det) > FLT_MIN) & (position_area > 0) & ~mesh.invalid
    r = np.where(usable, 1.0 / np.where(usable, det, 1.0), 0.0)[:, None]
    sdir = (st2[:, 1:2] * e1 - st1[:, 1:2] * e2) * r
    tdir = (st1[:, 0:1] * e2 - st2[:, 0:1] * e1) * r
    ids = mesh.weld.reshape(-1)
    n_ids = int(ids.max()) + 1
    tan1 = np.zeros((n_ids, 3))
    tan2 = np.zeros((n_ids, 3))
    sdir_c = np.repeat(sdir, 3, axis=0)
    tdir_c = np.repeat(tdir, 3, axis=0)
    for k in range(3):
        tan1[:, k] = np.bincount(ids, weights=sdir_c[:, k], minlength=n_ids)
        tan2[:, k] = np.bincount(ids, weights=tdir_c[:, k], minlength=n_ids)
    # one normal per welded vertex (the weld includes the normal): work per vertex
    n = np.zeros((n_ids, 3))
    n[ids] = mesh.n.reshape(-1, 3)
    t_perp = tan1 - np.einsum("ij,ij->i", n, tan1)[:, None] * n
    scale = np.sqrt(np.einsum("ij,ij->i", tan1, tan1))
    t_unit, ok = normalize(t_perp, tiny=0.0)
    # a tangent parallel to the normal (or no usable triangle) gets the default
    ok &= np.sqrt(np.einsum("ij,ij->i", t_perp, t_perp)) > 1e-12 * scale
    handed = np.einsum("ij,ij->i", cross(n, t_unit), tan2)
    per_vertex = np.tile(np.array(DEFAULT_TANGENT), (n_ids, 1))
    per_vertex[ok, :3] = t_unit[ok]
    per_vertex[ok, 3] = np.where(handed[ok] < 0, -1.0, 1.0)
    tangents = per_vertex[ids]
    ok = ok[ids]
    degenerate = ~usable
    return finish(
        tangents,
        mesh,
        "lengyel",
        degenerate_triangles=int(degenerate.sum()),
        zero_uv_area_triangles=int(((np.abs(det) <= FLT_MIN) & ~mesh.invalid).sum()),
        mirrored_triangles=int((usable & (det < 0)).sum()),
        default_tangent_corners=int((~ok).sum()),
    )
