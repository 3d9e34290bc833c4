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
    The lecture's per-triangle formula (Lengyel 2001): per triangle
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

Nothing here reads or writes files, and nothing imports click; scipy's
``scipy.sparse.csgraph`` finds the groups (connected components).
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np

from envtool.errors import InvalidInputError, ParameterError

__all__ = [
    "TANGENT_METHODS",
    "TangentReport",
    "TangentResult",
    "vertex_tangents",
    "mikktspace_tangents",
    "lengyel_tangents",
    "angle_weighted_normals",
    "weld_rows",
    "DEFAULT_TANGENT",
]

TangentMethod = Literal["mikktspace", "lengyel"]
TANGENT_METHODS: tuple[str, ...] = ("mikktspace", "lengyel")

#: The tangent the reference gives a corner that no group reaches: ``(1, 0, 0)``
#: with ``w = -1`` (its table of spaces starts as ``(1, 0, 0)`` and ``bOrient = 0``).
DEFAULT_TANGENT: tuple[float, float, float, float] = (1.0, 0.0, 0.0, -1.0)

# The reference's test for "not zero": |x| > FLT_MIN.
_FLT_MIN = float(np.finfo(np.float32).tiny)


class TangentReport(NamedTuple):
    """What :func:`vertex_tangents` found in the mesh and did about it.

    Attributes
    ----------
    method : str
        ``"mikktspace"`` or ``"lengyel"``.
    triangles : int
        Number of triangles ``F``.
    corners : int
        ``3 F``: the rows of the result.
    welded_vertices : int
        Distinct ``(position, normal, uv)`` triples (exact equality).
    degenerate_triangles : int
        Triangles with two corners at exactly the same position (or, for
        ``"lengyel"``, a zero UV determinant or zero position area), and
        triangles with a non-finite position or UV. They add nothing to the sums;
        under ``"mikktspace"`` their corners copy the frame of the first healthy
        corner of the same welded vertex, as the reference does.
    zero_uv_area_triangles : int
        Healthy triangles whose UV area or UV derivatives are zero (the
        reference's "group with anything" triangles): they join the group of a
        neighbour and add nothing to it.
    mirrored_triangles : int
        Triangles with negative UV area (``w = -1``), among those with a UV area.
    default_tangent_corners : int
        Corners that no group (or no healthy triangle) reaches, and corners
        whose summed tangent is zero; they get :data:`DEFAULT_TANGENT`
        (``(1, 0, 0)``, ``w = -1``) as in the reference, where the reference
        itself would give a zero vector for the latter.
    repaired_normals : int
        Vertices whose normal was not finite or had zero length; they get the
        angle-weighted normal of their triangles (``(0, 0, 1)`` when that is
        zero too).
    max_abs_tangent_dot_normal : float
        ``max |T . N|`` over all corners, with unit ``N``: 0 up to rounding,
        except at corners with the default tangent.
    """

    method: str
    triangles: int
    corners: int
    welded_vertices: int
    degenerate_triangles: int
    zero_uv_area_triangles: int
    mirrored_triangles: int
    default_tangent_corners: int
    repaired_normals: int
    max_abs_tangent_dot_normal: float

    def problems(self) -> list[str]:
        """Plain-language notes on what in the mesh needed special handling."""
        notes = []
        if self.triangles == 0:
            notes.append("the mesh has no triangles")
        if self.degenerate_triangles:
            notes.append(
                f"{self.degenerate_triangles} degenerate triangle(s) (coincident corners "
                "or non-finite values) took their frame from a neighbour"
            )
        if self.zero_uv_area_triangles:
            notes.append(f"{self.zero_uv_area_triangles} triangle(s) with zero UV area")
        if self.default_tangent_corners:
            notes.append(
                f"{self.default_tangent_corners} corner(s) got the default tangent (1, 0, 0)"
            )
        if self.repaired_normals:
            notes.append(
                f"{self.repaired_normals} vertex normal(s) were NaN, infinite or zero and "
                "were recomputed from the triangles"
            )
        return notes


class TangentResult(NamedTuple):
    """Result of :func:`vertex_tangents`.

    Attributes
    ----------
    tangents : ndarray, shape ``(3 F, 4)``, float64
        Per corner (row ``3 f + i`` is corner ``i`` of triangle ``f``): unit
        tangent ``xyz`` in the mesh's object space, orthogonal to the corner's
        unit normal, and the handedness ``w`` in ``{-1, +1}``; the bitangent is
        ``w cross(N, T)``. Never NaN.
    normals : ndarray, shape ``(3 F, 3)``, float64
        The unit normal each corner was computed with (the input normalised,
        non-finite or zero normals repaired).
    report : TangentReport
    """

    tangents: np.ndarray
    normals: np.ndarray
    report: TangentReport


# ---------------------------------------------------------------------- helpers


def weld_rows(rows: np.ndarray) -> tuple[np.ndarray, int]:
    """Ids of rows that are exactly equal.

    Parameters
    ----------
    rows : array_like, shape ``(n, k)``, float
        One key per row. ``-0.0`` and ``0.0`` count as equal (as ``==`` does).
        Rows holding a NaN are equal to nothing, not even to themselves.

    Returns
    -------
    ids : ndarray of int64, shape ``(n,)``
        ``ids[a] == ids[b]`` exactly when rows ``a`` and ``b`` are equal. Ids are
        numbered in order of first appearance: ``ids[0] == 0`` and every new id is
        one more than the largest before it.
    count : int
        Number of distinct ids.

    Notes
    -----
    Rows are hashed (FNV-style over their 64-bit words) and sorted by hash; rows
    with equal hashes are then compared in full. If two different rows ever share
    a hash, the function falls back to an exact sort of the rows.
    """
    a = np.ascontiguousarray(np.asarray(rows, dtype=np.float64) + 0.0)  # -0.0 -> 0.0
    n = a.shape[0]
    if n == 0:
        return np.zeros(0, np.int64), 0
    a = a.reshape(n, -1)
    words = a.view(np.uint64)
    h = np.full(n, 0xCBF29CE484222325, dtype=np.uint64)
    prime = np.uint64(0x100000001B3)
    with np.errstate(over="ignore"):
        for k in range(words.shape[1]):
            h ^= words[:, k]
            h *= prime
            h ^= h >> np.uint64(29)
    order = np.argsort(h, kind="stable")
    hs = h[order]
    ws = words[order]
    same_hash = hs[1:] == hs[:-1]
    same_row = np.all(ws[1:] == ws[:-1], axis=1)
    nan_rows = np.isnan(a).any(axis=1)
    if np.any(same_hash & ~same_row):  # a collision: fall back to an exact sort
        view = a.view(np.dtype((np.void, a.dtype.itemsize * a.shape[1]))).ravel()
        _, first, group = np.unique(view, return_index=True, return_inverse=True)
        group = group.reshape(-1)
    else:
        new = np.ones(n, dtype=bool)
        new[1:] = ~(same_hash & same_row)
        sorted_ids = np.cumsum(new) - 1
        group = np.empty(n, np.int64)
        group[order] = sorted_ids
        first = order[new]  # the sort is stable: the first row of each run is the earliest
    if nan_rows.any():
        top = int(first.size)
        nan_index = np.flatnonzero(nan_rows)
        group[nan_index] = top + np.arange(nan_index.size)
        first = np.concatenate([first, nan_index])
        present = np.zeros(first.size, dtype=bool)
        present[group] = True
        first = np.where(present, first, n)
    # renumber in order of first appearance (deterministic, layout-independent)
    rank_order = np.argsort(first, kind="stable")
    count = int(np.count_nonzero(first < n))
    rank = np.empty(first.size, dtype=np.int64)
    rank[rank_order] = np.arange(first.size)
    return rank[group], count


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``cross(a, b)`` over the last axis (faster than np.cross for (n, 3))."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _normalize(v: np.ndarray, *, tiny: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors along the last axis, and where the length was > tiny."""
    length = np.sqrt(np.einsum("...k,...k->...", v, v))
    ok = length > tiny
    out = np.where(ok[..., None], v / np.where(ok, length, 1.0)[..., None], 0.0)
    return out, ok


def _corner_angles(corner_positions: np.ndarray, corner_normals: np.ndarray | None) -> np.ndarray:
    """Angle at every corner, between the two edges leaving it.

    ``corner_positions`` is ``(F, 3, 3)``; with normals ``(F, 3, 3)`` the edges are
    first projected on the tangent plane (as the reference does). Returns
    ``(F, 3)`` radians in ``[0, pi]``.
    """
    p = corner_positions
    prev_edge = np.roll(p, 1, axis=1) - p  # p[i-1] - p[i]
    next_edge = np.roll(p, -1, axis=1) - p  # p[i+1] - p[i]
    if corner_normals is not None:
        n = corner_normals
        prev_edge = prev_edge - np.einsum("fik,fik->fi", n, prev_edge)[..., None] * n
        next_edge = next_edge - np.einsum("fik,fik->fi", n, next_edge)[..., None] * n
    v1, _ = _normalize(prev_edge, tiny=_FLT_MIN)
    v2, _ = _normalize(next_edge, tiny=_FLT_MIN)
    cos = np.clip(np.einsum("fik,fik->fi", v1, v2), -1.0, 1.0)
    return np.arccos(cos)


def angle_weighted_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Smooth vertex normals: face normals summed with the corner angle as weight.

    Parameters
    ----------
    positions : array_like, shape ``(V, 3)``, float
        Vertex positions (any unit).
    faces : array_like of int, shape ``(F, 3)``
        Counter-clockwise triangles (front face seen from where the normal points).

    Returns
    -------
    ndarray, shape ``(V, 3)``, float64
        Unit normals. Vertices at exactly the same position share one normal
        (so a UV seam does not crease the shading). A vertex with no healthy
        triangle gets ``(0, 0, 0)``.

    Notes
    -----
    ``N_v = normalize(sum_f alpha_f(v) n_f)`` over the triangles ``f`` around the
    position of ``v``, with ``n_f = normalize((p1 - p0) x (p2 - p0))`` and
    ``alpha_f(v)`` the angle of ``f`` at ``v`` (Thürmer and Wüthrich 1998).
    """
    positions = np.asarray(positions, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    n_vertices = positions.shape[0]
    if faces.shape[0] == 0:
        return np.zeros((n_vertices, 3))
    finite = np.isfinite(positions).all(axis=1)
    position_ids, n_ids = weld_rows(np.where(finite[:, None], positions, np.nan))
    p = positions[faces]
    fn, ok = _normalize(_cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
    ok &= np.isfinite(fn).all(axis=1)
    with np.errstate(invalid="ignore"):
        angles = _corner_angles(p, None)
    angles = np.where(ok[:, None] & np.isfinite(angles), angles, 0.0)
    weighted = (angles[..., None] * np.where(ok[:, None], fn, 0.0)[:, None, :]).reshape(-1, 3)
    ids = position_ids[faces.reshape(-1)]
    acc = np.stack(
        [np.bincount(ids, weights=weighted[:, k], minlength=n_ids) for k in range(3)], axis=1
    )
    unit, _ = _normalize(acc, tiny=1e-300)
    return unit[position_ids]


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
    mesh = _prepare(positions, normals, uvs, faces)
    if method == "mikktspace":
        return _mikktspace(mesh)
    return _lengyel(mesh)


def mikktspace_tangents(positions, normals, uvs, faces=None) -> TangentResult:
    """:func:`vertex_tangents` with ``method="mikktspace"``."""
    return vertex_tangents(positions, normals, uvs, faces, method="mikktspace")


def lengyel_tangents(positions, normals, uvs, faces=None) -> TangentResult:
    """:func:`vertex_tangents` with ``method="lengyel"``."""
    return vertex_tangents(positions, normals, uvs, faces, method="lengyel")


# ------------------------------------------------------------------ preparation


class _Mesh(NamedTuple):
    p: np.ndarray  # (F, 3, 3) float64 corner positions
    n: np.ndarray  # (F, 3, 3) float64 unit corner normals
    uv: np.ndarray  # (F, 3, 2) float64
    uv32: bool  # UVs came as float32 (evaluate the UV area as the reference does)
    weld: np.ndarray  # (F, 3) int64 welded vertex id of every corner
    n_welded: int
    invalid: np.ndarray  # (F,) bool: a non-finite position or uv
    repaired_normals: int


def _as_float(name: str, value, width: int) -> np.ndarray:
    a = np.asarray(value)
    if a.ndim != 2 or a.shape[1] != width:
        raise InvalidInputError(
            f"parameter {name!r} must have shape (n, {width}); got {tuple(a.shape)}"
        )
    if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise InvalidInputError(f"parameter {name!r} must be numeric; got dtype {a.dtype}")
    return a


def _prepare(positions, normals, uvs, faces) -> _Mesh:
    positions = _as_float("positions", positions, 3)
    normals = _as_float("normals", normals, 3)
    uvs = _as_float("uvs", uvs, 2)
    n_vertices = positions.shape[0]
    if normals.shape[0] != n_vertices or uvs.shape[0] != n_vertices:
        raise InvalidInputError(
            f"positions, normals and uvs must have the same length; got {n_vertices}, "
            f"{normals.shape[0]} and {uvs.shape[0]}"
        )
    if faces is None:
        if n_vertices % 3:
            raise InvalidInputError(
                f"an unindexed mesh (faces=None) needs a multiple of 3 vertices; got {n_vertices}"
            )
        faces = np.arange(n_vertices, dtype=np.int64).reshape(-1, 3)
    else:
        faces = np.asarray(faces)
        if (
            faces.ndim != 2
            or faces.shape[1] != 3
            or not (np.issubdtype(faces.dtype, np.integer) or faces.size == 0)
        ):
            raise InvalidInputError(
                f"parameter 'faces' must be integer vertex indices of shape (F, 3); got "
                f"shape {tuple(faces.shape)}, dtype {faces.dtype}"
            )
        faces = faces.astype(np.int64)
        if faces.size and (faces.min() < 0 or faces.max() >= n_vertices):
            bad_index = int(faces.max()) if faces.max() >= n_vertices else int(faces.min())
            raise InvalidInputError(
                f"parameter 'faces' refers to vertex {bad_index}, but there are {n_vertices} "
                f"vertices (valid indices 0..{n_vertices - 1})"
            )
    uv32 = uvs.dtype == np.float32
    pos64 = positions.astype(np.float64)
    uv64 = uvs.astype(np.float64)
    nrm = normals.astype(np.float64)

    # repair normals that are not finite or have zero length
    with np.errstate(invalid="ignore", over="ignore"):
        unit, ok = _normalize(nrm, tiny=1e-300)
    ok &= np.isfinite(unit).all(axis=1)
    used = np.zeros(n_vertices, dtype=bool)
    used[faces.reshape(-1)] = True
    bad = ~ok & used
    repaired = int(bad.sum())
    if repaired:
        smooth = angle_weighted_normals(pos64, faces)
        zero = np.einsum("ij,ij->i", smooth, smooth) == 0
        smooth[zero] = (0.0, 0.0, 1.0)
        unit[bad] = smooth[bad]
    unit[~ok & ~used] = (0.0, 0.0, 1.0)

    finite = np.isfinite(pos64).all(axis=1) & np.isfinite(uv64).all(axis=1)
    key = np.concatenate([pos64, unit, uv64], axis=1)
    key[~finite] = np.nan  # a corner with a NaN position or uv welds with nothing
    vertex_weld, _ = weld_rows(key)
    weld = vertex_weld[faces]
    # corners of a non-finite vertex: one id per corner (the reference never welds NaN)
    invalid_corner = ~finite[faces]
    if invalid_corner.any():
        top = int(weld.max()) + 1
        weld = weld.copy()
        weld[invalid_corner] = top + np.arange(int(invalid_corner.sum()))
    n_welded = int(np.count_nonzero(np.bincount(weld.reshape(-1)))) if weld.size else 0
    if finite.all():
        p, uv = pos64[faces], uv64[faces]
    else:
        p = np.where(finite[:, None], pos64, 0.0)[faces]
        uv = np.where(finite[:, None], uv64, 0.0)[faces]
    return _Mesh(
        p=p,
        n=unit[faces],
        uv=uv,
        uv32=uv32,
        weld=weld,
        n_welded=n_welded,
        invalid=invalid_corner.any(axis=1),
        repaired_normals=repaired,
    )


def _signed_uv_area(mesh: _Mesh) -> np.ndarray:
    """``(t1 - t0) x (t2 - t0)`` per triangle, as the reference evaluates it."""
    uv = mesh.uv.astype(np.float32) if mesh.uv32 else mesh.uv
    t21 = uv[:, 1] - uv[:, 0]
    t31 = uv[:, 2] - uv[:, 0]
    area = t21[:, 0] * t31[:, 1] - t21[:, 1] * t31[:, 0]
    return area.astype(np.float64)


def _finish(tangents: np.ndarray, mesh: _Mesh, method: str, **counts) -> TangentResult:
    n = mesh.n.reshape(-1, 3)
    dot = np.abs(np.einsum("ij,ij->i", tangents[:, :3], n)) if len(n) else np.zeros(0)
    report = TangentReport(
        method=method,
        triangles=int(mesh.p.shape[0]),
        corners=int(tangents.shape[0]),
        welded_vertices=mesh.n_welded,
        repaired_normals=mesh.repaired_normals,
        max_abs_tangent_dot_normal=float(dot.max()) if dot.size else 0.0,
        **counts,
    )
    return TangentResult(tangents=tangents, normals=n, report=report)


# --------------------------------------------------------------------- MikkTSpace


def _mikktspace(mesh: _Mesh) -> TangentResult:
    n_tri = mesh.p.shape[0]
    n_corner = 3 * n_tri
    tangents = np.tile(np.array(DEFAULT_TANGENT), (n_corner, 1))
    defaulted = np.ones(n_corner, dtype=bool)
    if n_tri == 0:
        return _finish(
            tangents,
            mesh,
            "mikktspace",
            degenerate_triangles=0,
            zero_uv_area_triangles=0,
            mirrored_triangles=0,
            default_tangent_corners=0,
        )
    p, weld = mesh.p, mesh.weld
    # 1. degenerate: two corners at exactly the same position (and non-finite input)
    eq01 = np.all(p[:, 0] == p[:, 1], axis=1)
    eq02 = np.all(p[:, 0] == p[:, 2], axis=1)
    eq12 = np.all(p[:, 1] == p[:, 2], axis=1)
    degenerate = eq01 | eq02 | eq12 | mesh.invalid
    good = ~degenerate

    # 2. per-triangle first-order derivatives (reference eq. 18, 19)
    area = _signed_uv_area(mesh)
    d1 = p[:, 1] - p[:, 0]
    d2 = p[:, 2] - p[:, 0]
    t21 = mesh.uv[:, 1] - mesh.uv[:, 0]
    t31 = mesh.uv[:, 2] - mesh.uv[:, 0]
    v_os = t31[:, 1:2] * d1 - t21[:, 1:2] * d2
    v_ot = -t31[:, 0:1] * d1 + t21[:, 0:1] * d2
    orient = area > 0
    sign = np.where(orient, 1.0, -1.0)[:, None]
    v_os, os_ok = _normalize(v_os, tiny=_FLT_MIN)
    v_ot, ot_ok = _normalize(v_ot, tiny=_FLT_MIN)
    v_os *= sign
    v_ot *= sign
    area_ok = np.abs(area) > _FLT_MIN
    # fMagS = |vOs| / |A| must not be zero either: |vOs| > 0 covers it in float64
    group_with_any = ~(area_ok & os_ok & ot_ok)
    healthy = good & ~group_with_any  # "good" triangles that start groups

    # 3. neighbours across shared edges of welded vertices (good triangles only)
    nb_tri, nb_edge = _neighbours(weld, good)

    # 4. groups: connected corners around each welded vertex, same UV orientation
    corner_group, group_orient = _groups(weld, healthy, good, orient, nb_tri, nb_edge)

    # 5. per group: angle-weighted sum of the projected derivatives
    n = mesh.n
    proj = v_os[:, None, :] - np.einsum("fik,fk->fi", n, v_os)[..., None] * n
    proj, _ = _normalize(proj, tiny=_FLT_MIN)
    with np.errstate(invalid="ignore"):
        angles = _corner_angles(p, n)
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
    gt, gt_ok = _normalize(gsum, tiny=_FLT_MIN)

    assigned = np.flatnonzero(in_group)
    g = flat_group[assigned]
    ok_t = gt_ok[g]
    tangents[assigned[ok_t], :3] = gt[g[ok_t]]
    tangents[assigned[ok_t], 3] = np.where(group_orient[g[ok_t]], 1.0, -1.0)
    defaulted[assigned[ok_t]] = False
    for corner, vector in overrides.items():
        unit, unit_ok = _normalize(vector, tiny=_FLT_MIN)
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
    return _finish(
        tangents,
        mesh,
        "mikktspace",
        degenerate_triangles=int(degenerate.sum()),
        zero_uv_area_triangles=int((good & group_with_any).sum()),
        mirrored_triangles=int((has_area & ~orient).sum()),
        default_tangent_corners=default_corners,
    )


def _neighbours(weld: np.ndarray, good: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangle across each edge, paired as the reference's BuildNeighborsFast.

    Edge ``e`` of triangle ``f`` runs from corner ``e`` to corner ``e + 1``.
    Returns ``(F, 3)`` arrays: the neighbour triangle (-1 for none) and its edge.
    An edge is paired only with an edge running the other way; where more than
    two triangles share an edge, each takes the first free partner in triangle
    order.
    """
    n_tri = weld.shape[0]
    nb_tri = np.full((n_tri, 3), -1, dtype=np.int64)
    nb_edge = np.full((n_tri, 3), -1, dtype=np.int64)
    tri = np.flatnonzero(good)
    if tri.size == 0:
        return nb_tri, nb_edge
    a = weld[tri]  # (G, 3)
    start = a.reshape(-1)
    end = np.roll(a, -1, axis=1).reshape(-1)
    lo = np.minimum(start, end)
    hi = np.maximum(start, end)
    base = np.int64(int(weld.max()) + 1)
    key = lo * base + hi
    order = np.argsort(key, kind="stable")  # by (key, triangle, edge)
    ks = key[order]
    run_start = np.ones(ks.size, dtype=bool)
    run_start[1:] = ks[1:] != ks[:-1]
    starts = np.flatnonzero(run_start)
    lengths = np.diff(np.append(starts, ks.size))
    edge_tri = np.repeat(tri, 3)
    edge_num = np.tile(np.arange(3), tri.size)
    forward = start < end  # direction of the edge along its key

    pairs = starts[lengths == 2]
    e0 = order[pairs]
    e1 = order[pairs + 1]
    opposite = forward[e0] != forward[e1]
    e0, e1 = e0[opposite], e1[opposite]
    nb_tri[edge_tri[e0], edge_num[e0]] = edge_tri[e1]
    nb_edge[edge_tri[e0], edge_num[e0]] = edge_num[e1]
    nb_tri[edge_tri[e1], edge_num[e1]] = edge_tri[e0]
    nb_edge[edge_tri[e1], edge_num[e1]] = edge_num[e0]

    for s, length in zip(starts[lengths > 2], lengths[lengths > 2], strict=True):
        members = order[s : s + length]  # already in triangle order
        free = [True] * len(members)
        for i in range(len(members)):
            if not free[i]:
                continue
            for j in range(i + 1, len(members)):
                if free[j] and forward[members[i]] != forward[members[j]]:
                    ea, eb = members[i], members[j]
                    nb_tri[edge_tri[ea], edge_num[ea]] = edge_tri[eb]
                    nb_edge[edge_tri[ea], edge_num[ea]] = edge_num[eb]
                    nb_tri[edge_tri[eb], edge_num[eb]] = edge_tri[ea]
                    nb_edge[edge_tri[eb], edge_num[eb]] = edge_num[ea]
                    free[i] = free[j] = False
                    break
    return nb_tri, nb_edge


def _groups(weld, healthy, good, orient, nb_tri, nb_edge):
    """Group of every corner, as the reference's Build4RuleGroups assigns them.

    Corner ``(f, e)`` and corner ``(t, j)`` of the same welded vertex are linked
    when ``t`` is the neighbour of ``f`` across one of the two edges at that
    corner. Between two healthy triangles of the same orientation the link
    always holds, so those groups are connected components. Triangles with zero
    UV area ("group with anything") take the orientation of the first group
    that reaches them (groups are created in corner order) and then pass it on;
    that part is order dependent, as in the reference, and is replayed here
    corner by corner.

    Returns ``corner_group`` ``(F, 3)`` int64 (-1: no group) and the orientation
    of every group (bool).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n_tri = weld.shape[0]
    n_corner = 3 * n_tri
    # links: edge e of f (corners e -> e+1) against edge j of t (corners j -> j+1,
    # running the other way): corner e of f ~ corner j+1 of t, e+1 of f ~ j of t
    f_idx, e_idx = np.nonzero(nb_tri >= 0)
    t_idx = nb_tri[f_idx, e_idx]
    j_idx = nb_edge[f_idx, e_idx]
    keep = f_idx < t_idx  # each shared edge once
    f_idx, e_idx, t_idx, j_idx = f_idx[keep], e_idx[keep], t_idx[keep], j_idx[keep]
    ca = np.concatenate([3 * f_idx + e_idx, 3 * f_idx + (e_idx + 1) % 3])
    cb = np.concatenate([3 * t_idx + (j_idx + 1) % 3, 3 * t_idx + j_idx])
    ta, tb = ca // 3, cb // 3
    both_healthy = healthy[ta] & healthy[tb]
    strong = both_healthy & (orient[ta] == orient[tb])
    graph = coo_matrix(
        (np.ones(int(strong.sum()), dtype=np.int8), (ca[strong], cb[strong])),
        shape=(n_corner, n_corner),
    ).tocsr()
    _, label = connected_components(graph, directed=False)
    healthy_corner = np.repeat(healthy, 3)
    # components of healthy corners, numbered 0..C-1 in order of their first corner
    comp_of_label = np.full(label.max() + 1, -1, dtype=np.int64)
    hc = np.flatnonzero(healthy_corner)
    first_labels, first_pos = np.unique(label[hc], return_index=True)
    order = np.argsort(hc[first_pos], kind="stable")
    comp_of_label[first_labels[order]] = np.arange(order.size)
    corner_comp = np.full(n_corner, -1, dtype=np.int64)
    corner_comp[hc] = comp_of_label[label[hc]]
    n_comp = order.size
    comp_orient = np.zeros(n_comp, dtype=bool)
    comp_orient[corner_comp[hc]] = np.repeat(orient, 3)[hc]

    corner_group = corner_comp.copy()
    gwa_tri = good & ~healthy
    if gwa_tri.any() and n_comp:
        _replay_group_with_any(
            ca, cb, healthy, gwa_tri, corner_comp, comp_orient, corner_group, n_comp
        )
    return corner_group.reshape(n_tri, 3), comp_orient


def _replay_group_with_any(
    ca, cb, healthy, gwa_tri, corner_comp, comp_orient, corner_group, n_comp
):
    """Assign corners of zero-UV-area triangles to groups in the reference's order.

    Components of healthy corners are visited in creation order; from each, a
    depth-first walk over the zero-UV-area corners linked to it gives those
    corners (and their triangles' orientation, fixed by the first group to touch
    them) to the group, and absorbs the healthy components of the same
    orientation that the walk reaches. Only the corners touching zero-UV-area
    triangles are walked, in plain Python over lists.
    """
    ta, tb = ca // 3, cb // 3
    touches = gwa_tri[ta] | gwa_tri[tb]
    src = np.concatenate([ca[touches], cb[touches]])
    dst = np.concatenate([cb[touches], ca[touches]])
    order = np.argsort(src, kind="stable")
    src, dst = src[order], dst[order]
    src_gwa = gwa_tri[src // 3]
    dst_gwa = gwa_tri[dst // 3]
    # what the walk needs to know about a corner it steps onto: -1 for a
    # zero-area corner, else the component of the healthy corner
    dst_info = np.where(dst_gwa, -1, corner_comp[dst])

    def lists_by(keys, values):
        if keys.size == 0:
            return {}
        cuts = np.flatnonzero(np.diff(keys)) + 1
        heads = keys[np.concatenate([[0], cuts])].tolist()
        flat = values.tolist()
        bounds = [0, *cuts.tolist(), len(flat)]
        return {h: flat[a:b] for h, a, b in zip(heads, bounds[:-1], bounds[1:], strict=False)}

    # zero-area corner -> linked corners (and their info)
    g_src, g_dst, g_info = src[src_gwa], dst[src_gwa], dst_info[src_gwa]
    adjacency = lists_by(g_src, g_dst)
    adjacency_info = lists_by(g_src, g_info)
    # healthy component -> the zero-area corners linked to it
    h = ~src_gwa & dst_gwa
    h_comp, h_dst = corner_comp[src[h]], dst[h]
    by_comp = np.argsort(h_comp, kind="stable")
    frontier = lists_by(h_comp[by_comp], h_dst[by_comp])

    orient = comp_orient.tolist()
    processed = bytearray(n_comp)
    group_of_comp = np.arange(n_comp)
    gwa_group: dict[int, int] = {}  # zero-area corner -> group
    gwa_orient: dict[int, bool] = {}  # zero-area triangle -> orientation, once touched
    for comp in sorted(frontier):  # components are numbered in creation order
        if processed[comp]:
            continue
        processed[comp] = 1
        o = orient[comp]
        stack = [(c, -1) for c in reversed(frontier[comp])]
        while stack:
            c, info = stack.pop()
            if info < 0:  # a zero-area corner
                if c in gwa_group:
                    continue
                t = c // 3
                if gwa_orient.setdefault(t, o) != o:
                    continue
                gwa_group[c] = comp
                stack.extend(
                    zip(
                        reversed(adjacency.get(c, [])),
                        reversed(adjacency_info.get(c, [])),
                        strict=True,
                    )
                )
            else:  # a healthy corner of component ``info``
                if processed[info] or orient[info] != o:
                    continue
                processed[info] = 1  # absorbed into this group
                group_of_comp[info] = comp
                stack.extend((d, -1) for d in reversed(frontier.get(info, [])))
    healthy_corner = corner_comp >= 0
    corner_group[healthy_corner] = group_of_comp[corner_comp[healthy_corner]]
    if gwa_group:
        corners = np.fromiter(gwa_group.keys(), dtype=np.int64, count=len(gwa_group))
        groups = np.fromiter(gwa_group.values(), dtype=np.int64, count=len(gwa_group))
        corner_group[corners] = groups


def _reference_cosines(mesh: _Mesh, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise cosines of the corners' projected derivatives, as the reference has them.

    ``vOs`` and ``vOt`` of each corner's triangle, scaled, projected on the
    corner's tangent plane and normalised in float32 with the reference's exact
    sequence of operations; returns the ``(m, m)`` float32 matrices of their dot
    products. Its subgroup test ``cos <= -1`` is only met by exact symmetry, and
    single-precision rounding decides it, so it is replayed here to the bit.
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
        ok = size > f32(_FLT_MIN)
        factor = sign / np.where(ok, size, f32(1))
        return np.where(ok[:, None], factor[:, None] * v, f32(0))

    def project(v):  # v - (n . v) n, then Normalize where VNotZero
        dot = (n[:, 0] * v[:, 0] + n[:, 1] * v[:, 1]) + n[:, 2] * v[:, 2]
        v = v - dot[:, None] * n
        nonzero = np.any(np.abs(v) > f32(_FLT_MIN), axis=1)
        inverse = f32(1) / np.where(nonzero, length(v), f32(1))
        return np.where(nonzero[:, None], inverse[:, None] * v, v)

    def cosines(a):
        return (a[:, None, 0] * a[None, :, 0] + a[:, None, 1] * a[None, :, 1]) + (
            a[:, None, 2] * a[None, :, 2]
        )

    return cosines(project(scaled(v_os))), cosines(project(scaled(v_ot)))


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
    proj_t, _ = _normalize(proj_t, tiny=_FLT_MIN)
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
        cos_s, cos_t = _reference_cosines(mesh, members)
        compatible = (cos_s > -1.0) & (cos_t > -1.0)
        if compatible.all():
            continue
        w = weights[members]
        for row, corner in enumerate(members.tolist()):
            sub = compatible[row]
            overrides[corner] = (w[sub, None] * proj_s[members[sub]]).sum(axis=0)
    return overrides


# ------------------------------------------------------------------------ Lengyel


def _lengyel(mesh: _Mesh) -> TangentResult:
    n_tri = mesh.p.shape[0]
    n_corner = 3 * n_tri
    tangents = np.tile(np.array(DEFAULT_TANGENT), (n_corner, 1))
    if n_tri == 0:
        return _finish(
            tangents,
            mesh,
            "lengyel",
            degenerate_triangles=0,
            zero_uv_area_triangles=0,
            mirrored_triangles=0,
            default_tangent_corners=0,
        )
    p, uv = mesh.p, mesh.uv
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    st1 = uv[:, 1] - uv[:, 0]
    st2 = uv[:, 2] - uv[:, 0]
    det = st1[:, 0] * st2[:, 1] - st1[:, 1] * st2[:, 0]
    position_area = np.sqrt(np.einsum("ij,ij->i", *(2 * [_cross(e1, e2)])))
    usable = (np.abs(det) > _FLT_MIN) & (position_area > 0) & ~mesh.invalid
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
    t_unit, ok = _normalize(t_perp, tiny=0.0)
    # a tangent parallel to the normal (or no usable triangle) gets the default
    ok &= np.sqrt(np.einsum("ij,ij->i", t_perp, t_perp)) > 1e-12 * scale
    handed = np.einsum("ij,ij->i", _cross(n, t_unit), tan2)
    per_vertex = np.tile(np.array(DEFAULT_TANGENT), (n_ids, 1))
    per_vertex[ok, :3] = t_unit[ok]
    per_vertex[ok, 3] = np.where(handed[ok] < 0, -1.0, 1.0)
    tangents = per_vertex[ids]
    ok = ok[ids]
    degenerate = ~usable
    return _finish(
        tangents,
        mesh,
        "lengyel",
        degenerate_triangles=int(degenerate.sum()),
        zero_uv_area_triangles=int(((np.abs(det) <= _FLT_MIN) & ~mesh.invalid).sum()),
        mirrored_triangles=int((usable & (det < 0)).sum()),
        default_tangent_corners=int((~ok).sum()),
    )
