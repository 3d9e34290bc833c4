"""What both tangent methods share: the result and report types, input checks, welding.

:func:`prepare` checks and normalises the arrays of
:func:`envtool.core.tangents.mikktspace.vertex_tangents` and welds corners by exact
equality of position, normal and UV, as the reference MikkTSpace does.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from envtool.core.tangents.mesh import angle_weighted_normals, normalize, weld_rows
from envtool.errors import InvalidInputError

__all__ = [
    "DEFAULT_TANGENT",
    "TangentReport",
    "TangentResult",
    "PreparedMesh",
    "prepare",
    "finish",
    "finish_empty",
    "signed_uv_area",
]

#: The tangent the reference gives a corner that no group reaches: ``(1, 0, 0)``
#: with ``w = -1`` (its table of spaces starts as ``(1, 0, 0)`` and ``bOrient = 0``).
DEFAULT_TANGENT: tuple[float, float, float, float] = (1.0, 0.0, 0.0, -1.0)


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


class PreparedMesh(NamedTuple):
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


def prepare(positions, normals, uvs, faces) -> PreparedMesh:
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
        unit, ok = normalize(nrm, tiny=1e-300)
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
    return PreparedMesh(
        p=p,
        n=unit[faces],
        uv=uv,
        uv32=uv32,
        weld=weld,
        n_welded=n_welded,
        invalid=invalid_corner.any(axis=1),
        repaired_normals=repaired,
    )


def signed_uv_area(mesh: PreparedMesh) -> np.ndarray:
    """``(t1 - t0) x (t2 - t0)`` per triangle, as the reference evaluates it."""
    uv = mesh.uv.astype(np.float32) if mesh.uv32 else mesh.uv
    t21 = uv[:, 1] - uv[:, 0]
    t31 = uv[:, 2] - uv[:, 0]
    area = t21[:, 0] * t31[:, 1] - t21[:, 1] * t31[:, 0]
    return area.astype(np.float64)


def finish(tangents: np.ndarray, mesh: PreparedMesh, method: str, **counts) -> TangentResult:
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


def finish_empty(mesh: PreparedMesh, method: str) -> TangentResult:
    """The result for a mesh without triangles: no rows, every count 0."""
    return finish(
        np.zeros((0, 4)),
        mesh,
        method,
        degenerate_triangles=0,
        zero_uv_area_triangles=0,
        mirrored_triangles=0,
        default_tangent_corners=0,
    )
