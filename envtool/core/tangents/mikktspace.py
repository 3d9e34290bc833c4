"""Per-corner tangent frames for normal mapping: MikkTSpace and Lengyel.

Two methods behind one front function, :func:`vertex_tangents`:

``"mikktspace"`` (default)
    Morten Mikkelsen's algorithm as the reference ``genTangSpaceDefault`` does it
    (the tangent space that Blender, Substance, Unity, Unreal and glTF 2.0 use),
    rewritten here with numpy: corners are welded by exact equality of
    position, normal and UV; triangles whose positions coincide are set aside;
    around every welded vertex the triangles are split into groups that grow
    only across shared edges between triangles of the same UV orientation (the
    split at mirror seams); each group sums its triangles' first-order UV
    derivatives, projected on the tangent plane of the normal and weighted by
    the corner angle.
``"lengyel"``
    The per-triangle formula of Lengyel (2001): per triangle
    ``r = 1 / (dST1.x dST2.y - dST1.y dST2.x)``, ``T = (dST2.y E1 - dST1.y E2) r``,
    ``B = (dST1.x E2 - dST2.x E1) r``, both summed over the triangles of every
    welded vertex, ``T`` made orthogonal to the normal (Gram-Schmidt) and
    ``w = sign(dot(cross(N, T), B))``.

Conventions
-----------
UVs are taken with ``v`` up (OpenGL, OBJ, Blender): a glTF ``TEXCOORD_0``
``(u, v_gltf)`` goes in as ``(u, 1 - v_gltf)``, as Blender's glTF exporter does,
and the sign ``w`` comes out as computed and is written as it is. The bitangent
is ``B = w cross(N, T)``. A triangle is *mirrored* (``w = -1``) when its signed
UV area ``(t1 - t0) x (t2 - t0)`` is negative.

Layout
------
Every array of results is *per corner*: row ``3 f + i`` is corner ``i`` of
triangle ``f``. With ``faces=None`` the input is unindexed (every three rows of
``positions`` are one triangle) and per corner is the same as per vertex.

Nothing here reads or writes files, and nothing imports click; the groups are
connected components found in numpy (:func:`envtool.core.tangents.groups.connected_components`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from envtool.core.tangents.frames import (
    DEFAULT_TANGENT,
    PreparedMesh,
    TangentReport,
    TangentResult,
    finish,
    finish_empty,
    prepare,
    signed_uv_area,
)
from envtool.core.tangents.groups import corner_groups, neighbours
from envtool.core.tangents.lengyel import lengyel
from envtool.core.tangents.mesh import (
    FLT_MIN,
    angle_weighted_normals,
    corner_angles,
    normalize,
    weld_rows,
)
from envtool.errors import ParameterError

__all__ = [
    "TANGENT_METHODS",
    "TangentReport",
    "TangentResult",
    "vertex_tangents",
    "angle_weighted_normals",
    "weld_rows",
    "DEFAULT_TANGENT",
]

TangentMethod = Literal["mikktspace", "lengyel"]
TANGENT_METHODS: tuple[str, ...] = ("mikktspace", "lengyel")


# ------------------------------------------------------------------ front function


def vertex_tangents(
    positions: np.ndarray,
    normals: np.ndarray,
    uvs: np.ndarray,
    faces: np.ndarray | None = None,
    *,
    method: TangentMethod = "mikktspace",
) -> TangentResult:
    """Tangent frame of every triangle corner, for tangent-space normal maps.

    Parameters
    ----------
    positions : array_like, shape ``(V, 3)``, float32 or float64
        Vertex positions in object space (any unit). With ``faces=None``,
        ``V = 3 F`` and rows ``3 f .. 3 f + 2`` are triangle ``f``.
    normals : array_like, shape ``(V, 3)``, float
        Vertex normals (normalised here; NaN, infinite or zero ones are
        recomputed from the triangles and counted in the report).
    uvs : array_like, shape ``(V, 2)``, float
        Texture coordinates with ``v`` up (for glTF, ``(u, 1 - v)``).
    faces : array_like of int, shape ``(F, 3)``, optional
        Vertex indices of counter-clockwise triangles; ``None`` for an
        unindexed mesh.
    method : {"mikktspace", "lengyel"}
        The algorithm (see the module docstring).

    Returns
    -------
    TangentResult
        ``tangents`` ``(3 F, 4)`` float64 per corner (``xyz`` unit and
        orthogonal to the normal, ``w`` = +-1), the ``normals`` used ``(3 F, 3)``,
        and a :class:`TangentReport`.

    Raises
    ------
    InvalidInputError
        Wrong shapes, face indices out of range.
    ParameterError
        An unknown ``method``.

    Notes
    -----
    MikkTSpace, per healthy triangle with edges ``E1 = p1 - p0``,
    ``E2 = p2 - p0`` and UV edges ``(s1, t1) = uv1 - uv0``,
    ``(s2, t2) = uv2 - uv0``::

        A   = s1 t2 - t1 s2                  (twice the signed UV area)
        T_f = sign(A) normalize(t2 E1 - t1 E2)
        T_c = normalize(sum_{f in group(c)} alpha_f normalize(T_f - (N.T_f) N))

    where ``alpha_f`` is the angle of ``f`` at the corner, measured between its
    edges projected on the tangent plane, and ``group(c)`` the triangles around
    the corner's welded vertex reachable across shared edges without changing
    the sign of ``A``. ``w = +1`` where ``A > 0``. Everything is evaluated in
    float64 on coordinate differences, so large offsets (1e5 with millimetre
    features) lose nothing; the sign of ``A`` is evaluated as the reference
    evaluates it (in single precision for float32 UVs) so that ``w`` agrees
    with the reference bit for bit.

    References
    ----------
    .. [1] M. Mikkelsen, "Simulation of wrinkled surfaces revisited", MSc
       thesis, University of Copenhagen, 2008; reference code ``mikktspace.c``
       (``genTangSpaceDefault``), http://www.mikktspace.com/
    .. [2] E. Lengyel, "Computing Tangent Space Basis Vectors for an Arbitrary
       Mesh", Terathon Software, 2001.
    """
    if method not in TANGENT_METHODS:
        raise ParameterError(
            f"unknown tangent method {method!r} (parameter 'method'); use one of "
            + ", ".join(TANGENT_METHODS)
        )
    mesh = prepare(positions, normals, uvs, faces)
    if method == "mikktspace":
        return _mikktspace(mesh)
    return lengyel(mesh)


# --------------------------------------------------------------------- MikkTSpace


def _mikktspace(mesh: PreparedMesh) -> TangentResult:
    n_tri = mesh.p.shape[0]
    n_corner = 3 * n_tri
    tangents = np.tile(np.array(DEFAULT_TANGENT), (n_corner, 1))
    defaulted = np.ones(n_corner, dtype=bool)
    if n_tri == 0:
        return finish_empty(mesh, "mikktspace")
    p, weld = mesh.p, mesh.weld
    # 1. degenerate: two corners at exactly the same position (and non-finite input)
    eq01 = np.all(p[:, 0] == p[:, 1], axis=1)
    eq02 = np.all(p[:, 0] == p[:, 2], axis=1)
    eq12 = np.all(p[:, 1] == p[:, 2], axis=1)
    degenerate = eq01 | eq02 | eq12 | mesh.invalid
    good = ~degenerate

    # 2. per-triangle first-order derivatives (reference eq. 18, 19)
    area = signed_uv_area(mesh)
    d1 = p[:, 1] - p[:, 0]
    d2 = p[:, 2] - p[:, 0]
    t21 = mesh.uv[:, 1] - mesh.uv[:, 0]
    t31 = mesh.uv[:, 2] - mesh.uv[:, 0]
    v_os = t31[:, 1:2] * d1 - t21[:, 1:2] * d2
    v_ot = -t31[:, 0:1] * d1 + t21[:, 0:1] * d2
    orient = area > 0
    sign = np.where(orient, 1.0, -1.0)[:, None]
    v_os, os_ok = normalize(v_os, tiny=FLT_MIN)
    v_ot, ot_ok = normalize(v_ot, tiny=FLT_MIN)
    v_os *= sign
    v_ot *= sign
    area_ok = np.abs(area) > FLT_MIN
    # fMagS = |vOs| / |A| must not be zero either: |vOs| > 0 covers it in float64
    group_with_any = ~(area_ok & os_ok & ot_ok)
    healthy = good & ~group_with_any  # "good" triangles that start groups

    # 3. neighbours across shared edges of welded vertices (good triangles only)
    nb_tri, nb_edge = neighbours(weld, good)

    # 4. groups: connected corners around each welded vertex, same UV orientation
    corner_group, group_orient = corner_groups(weld, healthy, good, orient, nb_tri, nb_edge)

    # 5. per group: angle-weighted sum of the projected derivatives
    n = mesh.n
    proj = v_os[:, None, :] - np.einsum("fik,fk->fi", n, v_os)[..., None] * n
    proj, _ = normalize(proj, tiny=FLT_MIN)
    with np.errstate(invalid="ignore"):
        angles = corner_angles(p, n)
    contributes = (corner_group >= 0) & healthy[:, None]
    weights = np.where(contributes, angles, 0.0).reshape(-1)
    flat_group = corner_group.reshape(-1)
    in_group = flat_group >= 0
    n_groups = group_orient.size
    gsum = np.zeros((n_groups, 3))
    if n_groups:
        gi = flat_group[in_group]
        wv = (weights[:, None] * proj.reshape(-1, 3))[in_group]
        for k in range(3):
            gsum[:, k] = np.bincount(gi, weights=wv[:, k], minlength=n_groups)
        overrides = _split_antiparallel(
            flat_group, proj.reshape(-1, 3), v_ot, mesh, weights, group_with_any, n_groups
        )
    else:
        overrides = {}
    gt, gt_ok = normalize(gsum, tiny=FLT_MIN)

    assigned = np.flatnonzero(in_group)
    g = flat_group[assigned]
    ok_t = gt_ok[g]
    tangents[assigned[ok_t], :3] = gt[g[ok_t]]
    tangents[assigned[ok_t], 3] = np.where(group_orient[g[ok_t]], 1.0, -1.0)
    defaulted[assigned[ok_t]] = False
    for corner, vector in overrides.items():
        unit, unit_ok = normalize(vector, tiny=FLT_MIN)
        if unit_ok:
            tangents[corner, :3] = unit
            tangents[corner, 3] = 1.0 if group_orient[flat_group[corner]] else -1.0
        else:
            tangents[corner] = DEFAULT_TANGENT
        defaulted[corner] = not unit_ok

    # 6. degenerate triangles copy from the first good corner of the same vertex
    flat_weld = weld.reshape(-1)
    good_corner = np.repeat(good, 3)
    if degenerate.any():
        first = np.full(int(flat_weld.max()) + 1, n_corner, dtype=np.int64)
        gc = np.flatnonzero(good_corner)
        np.minimum.at(first, flat_weld[gc], gc)
        dc = np.flatnonzero(~good_corner)
        src = first[flat_weld[dc]]
        found = src < n_corner
        tangents[dc[found]] = tangents[src[found]]
        defaulted[dc[found]] = defaulted[src[found]]
    default_corners = int(defaulted.sum())
    has_area = area_ok & good
    return finish(
        tangents,
        mesh,
        "mikktspace",
        degenerate_triangles=int(degenerate.sum()),
        zero_uv_area_triangles=int((good & group_with_any).sum()),
        mirrored_triangles=int((has_area & ~orient).sum()),
        default_tangent_corners=default_corners,
    )


def _reference_cosines(mesh: PreparedMesh, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise cosines of the corners' projected derivatives, as the reference has them.

    ``vOs`` and ``vOt`` of each corner's triangle, scaled, projected on the
    corner's tangent plane and normalised in float32 with the reference's exact
    sequence of operations; returns the two ``(m, 3)`` float32 arrays, whose dot
    products :func:`_cosines` takes. Its subgroup test ``cos <= -1`` is only met
    by exact symmetry, and single-precision rounding decides it, so it is
    replayed here to the bit.
    """
    f32 = np.float32
    tri = corners // 3
    p = mesh.p[tri].astype(f32)
    uv = mesh.uv[tri].astype(f32)
    n = mesh.n.reshape(-1, 3)[corners].astype(f32)
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    t21, t31 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    area = t21[:, 0] * t31[:, 1] - t21[:, 1] * t31[:, 0]
    sign = np.where(area > 0, f32(1), f32(-1))
    v_os = t31[:, 1:2] * d1 - t21[:, 1:2] * d2
    v_ot = (-t31[:, 0:1]) * d1 + t21[:, 0:1] * d2

    def length(v):
        return np.sqrt((v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1]) + v[:, 2] * v[:, 2])

    def scaled(v):  # vscale(fS / |v|, v) where |v| > FLT_MIN, else (0, 0, 0)
        size = length(v)
        ok = size > f32(FLT_MIN)
        factor = sign / np.where(ok, size, f32(1))
        return np.where(ok[:, None], factor[:, None] * v, f32(0))

    def project(v):  # v - (n . v) n, then Normalize where VNotZero
        dot = (n[:, 0] * v[:, 0] + n[:, 1] * v[:, 1]) + n[:, 2] * v[:, 2]
        v = v - dot[:, None] * n
        nonzero = np.any(np.abs(v) > f32(FLT_MIN), axis=1)
        inverse = f32(1) / np.where(nonzero, length(v), f32(1))
        return np.where(nonzero[:, None], inverse[:, None] * v, v)

    return project(scaled(v_os)), project(scaled(v_ot))


def _cosines(rows: np.ndarray, a: np.ndarray) -> np.ndarray:
    """float32 dot products of ``rows`` with every row of ``a``, summed as the reference sums."""
    return (rows[:, None, 0] * a[None, :, 0] + rows[:, None, 1] * a[None, :, 1]) + (
        rows[:, None, 2] * a[None, :, 2]
    )


#: Rows of the pairwise cosine matrix evaluated at once (bounds memory to ~block * m).
_COSINE_BLOCK = 1024


def _split_antiparallel(flat_group, proj_s, v_ot, mesh, weights, group_with_any, n_groups):
    """Subgroups of the reference at the 180 degree threshold.

    With ``genTangSpaceDefault`` two healthy triangles of a group fall into
    different subgroups only when their projected derivatives are exactly
    opposite (single-precision cosine <= -1). Groups whose derivatives all lie
    in one open hemisphere (positive dot product with their sum) cannot have
    such a pair and are left alone; the rest (rare) are checked pair by pair.
    Returns ``{corner: summed vector}`` for the healthy corners whose subgroup
    is not the whole group.
    """
    n = mesh.n.reshape(-1, 3)
    proj_t = np.repeat(v_ot, 3, axis=0)
    proj_t = proj_t - np.einsum("ij,ij->i", n, proj_t)[:, None] * n
    proj_t, _ = normalize(proj_t, tiny=FLT_MIN)
    healthy_corner = (flat_group >= 0) & ~np.repeat(group_with_any, 3)
    idx = np.flatnonzero(healthy_corner)
    overrides: dict[int, np.ndarray] = {}
    if idx.size == 0:
        return overrides
    g = flat_group[idx]
    ssum = np.zeros((n_groups, 3))
    tsum = np.zeros((n_groups, 3))
    for k in range(3):
        ssum[:, k] = np.bincount(g, weights=proj_s[idx, k], minlength=n_groups)
        tsum[:, k] = np.bincount(g, weights=proj_t[idx, k], minlength=n_groups)
    ds = np.einsum("ij,ij->i", proj_s[idx], ssum[g])
    dt = np.einsum("ij,ij->i", proj_t[idx], tsum[g])
    flagged = (ds <= 1e-6) | (dt <= 1e-6)
    suspect = np.bincount(g[flagged], minlength=n_groups) > 0
    if not suspect.any():
        return overrides
    pick = suspect[g]
    order = np.argsort(g[pick], kind="stable")
    members_all = idx[pick][order]
    bounds = np.flatnonzero(np.diff(g[pick][order])) + 1
    for members in np.split(members_all, bounds):
        a_s, a_t = _reference_cosines(mesh, members)
        w = weights[members]
        for start in range(0, len(members), _COSINE_BLOCK):
            block = slice(start, start + _COSINE_BLOCK)
            compatible = (_cosines(a_s[block], a_s) > -1.0) & (_cosines(a_t[block], a_t) > -1.0)
            # a corner compatible with its whole group keeps the group's sum
            for row in np.flatnonzero(~compatible.all(axis=1)).tolist():
                sub = compatible[row]
                overrides[int(members[start + row])] = (w[sub, None] * proj_s[members[sub]]).sum(
                    axis=0
                )
    return overrides
