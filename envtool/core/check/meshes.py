"""Rules for meshes: the TANGENT attribute against MikkTSpace (Mikkelsen 2008).

glTF 2.0 asks for MikkTSpace tangents when a mesh has a normal map and no
TANGENT; these rules check a stored TANGENT: unit xyz, orthogonal to the
normal, handedness w of +-1 shared by each triangle's corners, and agreement
with MikkTSpace recomputed by :mod:`envtool.core.tangents.mikktspace`.
"""

from __future__ import annotations

import math

import numpy as np

from envtool.core._shared.arrays import unit_vectors
from envtool.core.check.registry import RuleResult, register_threshold, result, rule, threshold_of

__all__ = [
    "rule_tangent_present",
    "rule_tangent_unit",
    "rule_tangent_orthogonal",
    "rule_tangent_w",
    "rule_tangent_w_per_triangle",
    "rule_tangent_mikktspace",
    "mesh_rules",
]

register_threshold("mesh.tangent_mikktspace.angle_deg", 5.0)


@rule(
    "mesh.tangent_present",
    figure="1 if the mesh has TANGENT, else 0",
    threshold=1,
)
def rule_tangent_present(tangents) -> RuleResult:
    """``mesh.tangent_present``: the mesh has a TANGENT attribute."""
    ok = tangents is not None
    return result(
        "mesh.tangent_present",
        ok,
        1 if ok else 0,
        1,
        "TANGENT present"
        if ok
        else "no TANGENT attribute: compute MikkTSpace tangents (envtool tangents)",
    )


@rule(
    "mesh.tangent_unit",
    figure="max | |T.xyz| - 1 |",
    threshold=1e-3,
)
def rule_tangent_unit(tangents: np.ndarray, *, threshold: float | None = None) -> RuleResult:
    """``mesh.tangent_unit``: ``max | |T.xyz| - 1 | <= threshold`` (1e-3).

    Parameters
    ----------
    tangents : ndarray, shape ``(V, 4)``, float
    """
    t = threshold_of(None, "mesh.tangent_unit") if threshold is None else float(threshold)
    length = np.linalg.norm(np.asarray(tangents, dtype=np.float64)[:, :3], axis=1)
    dev = np.abs(length - 1.0)
    fig = float(np.max(dev)) if dev.size else 0.0
    fig = fig if np.all(np.isfinite(dev)) else float("inf")
    ok = fig <= t
    bad = int(np.count_nonzero(~(dev <= t)))
    return result(
        "mesh.tangent_unit",
        ok,
        fig,
        t,
        f"max | |T| - 1 | = {fig:.3g} {'<=' if ok else '>'} {t:g}"
        + ("" if ok else f" ({bad} of {len(dev)} vertices)"),
    )


@rule(
    "mesh.tangent_orthogonal",
    figure="max |T.xyz . N| (unit vectors)",
    threshold=1e-2,
)
def rule_tangent_orthogonal(
    tangents: np.ndarray, normals: np.ndarray, *, threshold: float | None = None
) -> RuleResult:
    """``mesh.tangent_orthogonal``: ``max |T . N| <= threshold`` (0.01, 0.6 deg) on unit vectors.

    Parameters
    ----------
    tangents : ndarray, shape ``(V, 4)``; normals : ndarray, shape ``(V, 3)``
    """
    t = threshold_of(None, "mesh.tangent_orthogonal") if threshold is None else float(threshold)
    tv = unit_vectors(np.asarray(tangents, dtype=np.float64)[:, :3])
    nv = unit_vectors(np.asarray(normals, dtype=np.float64))
    dots = np.abs(np.einsum("ij,ij->i", tv, nv))
    fig = float(np.max(dots)) if dots.size else 0.0
    ok = fig <= t
    bad = int(np.count_nonzero(~(dots <= t)))
    return result(
        "mesh.tangent_orthogonal",
        ok,
        fig,
        t,
        f"max |T . N| = {fig:.3g} {'<=' if ok else '>'} {t:g}"
        + (
            ""
            if ok
            else f" on {bad} of {len(dots)} vertices: tangents not in the normal's tangent plane"
        ),
    )


@rule(
    "mesh.tangent_w",
    figure="max | |w| - 1 |",
    threshold=1e-3,
)
def rule_tangent_w(tangents: np.ndarray, *, threshold: float | None = None) -> RuleResult:
    """``mesh.tangent_w``: the handedness ``w`` is +1 or -1 (``max | |w| - 1 | <= 1e-3``)."""
    t = threshold_of(None, "mesh.tangent_w") if threshold is None else float(threshold)
    w = np.asarray(tangents, dtype=np.float64)[:, 3]
    dev = np.abs(np.abs(w) - 1.0)
    fig = float(np.max(dev)) if dev.size else 0.0
    fig = fig if np.all(np.isfinite(dev)) else float("inf")
    ok = fig <= t
    return result(
        "mesh.tangent_w", ok, fig, t, f"max | |w| - 1 | = {fig:.3g} {'<=' if ok else '>'} {t:g}"
    )


@rule(
    "mesh.tangent_w_per_triangle",
    figure="triangles whose corners disagree on sign(w)",
    threshold=0,
)
def rule_tangent_w_per_triangle(tangents: np.ndarray, faces: np.ndarray) -> RuleResult:
    """``mesh.tangent_w_per_triangle``: the three corners of a triangle share ``sign(w)``.

    A triangle is on one side of a mirror seam or the other; vertices on the
    seam must be split (one copy per side), so an indexed triangle whose
    vertices disagree on ``sign(w)`` is a seam vertex that was not split.

    Parameters
    ----------
    tangents : ndarray, shape ``(V, 4)``; faces : ndarray of int, shape ``(F, 3)``
    """
    s = np.asarray(tangents)[:, 3] >= 0
    f = np.asarray(faces, dtype=np.int64)
    per = s[f] if f.size else np.zeros((0, 3), bool)
    mixed = int(np.count_nonzero(per.any(axis=1) & ~per.all(axis=1)))
    ok = mixed == 0
    return result(
        "mesh.tangent_w_per_triangle",
        ok,
        mixed,
        0,
        f"{mixed} of {len(f)} triangles mix w = +1 and -1"
        + ("" if ok else ": split the vertices on the mirror seam"),
    )


@rule(
    "mesh.tangent_mikktspace",
    figure="fraction of corners whose tangent is more than the angle tolerance (5 deg) "
    "from MikkTSpace's, or whose w differs",
    threshold=0.01,
)
def rule_tangent_mikktspace(
    tangents: np.ndarray,
    positions: np.ndarray,
    normals: np.ndarray,
    uvs: np.ndarray,
    faces: np.ndarray,
    *,
    threshold: float | None = None,
    angle_deg: float | None = None,
) -> RuleResult:
    """``mesh.tangent_mikktspace``: the stored tangents are MikkTSpace's.

    Parameters
    ----------
    tangents : ndarray, shape ``(V, 4)``, float
    positions, normals : ndarray, shape ``(V, 3)``, float
    uvs : ndarray, shape ``(V, 2)``, float, ``v`` up
    faces : ndarray of int, shape ``(F, 3)``
    threshold : float
        Largest fraction of disagreeing corners (1 %).
    angle_deg : float
        Angle tolerance in degrees (5).

    Notes
    -----
    MikkTSpace is recomputed per corner with
    :func:`envtool.core.tangents.mikktspace.vertex_tangents`; corner ``c`` of vertex ``v``
    disagrees when ``angle(T_file[v], T_mikk[c]) > angle_deg`` or
    ``sign(w_file[v]) != w_mikk[c]``. The figure is the fraction of disagreeing
    corners.
    """
    from envtool.core.tangents.mikktspace import vertex_tangents

    t = threshold_of(None, "mesh.tangent_mikktspace") if threshold is None else float(threshold)
    a = (
        threshold_of(None, "mesh.tangent_mikktspace.angle_deg")
        if angle_deg is None
        else float(angle_deg)
    )
    f = np.asarray(faces, dtype=np.int64)
    if f.size == 0:
        return result("mesh.tangent_mikktspace", True, 0.0, t, "no triangles")
    ref = vertex_tangents(positions, normals, uvs, f).tangents
    stored = np.asarray(tangents, dtype=np.float64)[f.reshape(-1)]
    cosang = np.einsum("ij,ij->i", unit_vectors(stored[:, :3]), unit_vectors(ref[:, :3]))
    with np.errstate(invalid="ignore"):
        bad = ~(cosang >= math.cos(math.radians(a))) | (np.sign(stored[:, 3]) != ref[:, 3])
    frac = float(np.count_nonzero(bad)) / len(bad)
    ok = frac <= t
    return result(
        "mesh.tangent_mikktspace",
        ok,
        frac,
        t,
        f"{100 * frac:.3g}% of corners differ from MikkTSpace by more than {a:g} deg "
        f"or in w ({'<=' if ok else '>'} {100 * t:g}%)",
    )


def mesh_rules(
    positions: np.ndarray,
    normals: np.ndarray | None,
    uvs: np.ndarray | None,
    faces: np.ndarray,
    tangents: np.ndarray | None,
    *,
    thresholds: dict | None = None,
    skip=(),
) -> list[RuleResult]:
    """All mesh rules, in :data:`RULES` order.

    Parameters
    ----------
    positions : ndarray, shape ``(V, 3)``, float
    normals : ndarray, shape ``(V, 3)``, float, or None
    uvs : ndarray, shape ``(V, 2)``, float, ``v`` up, or None
    faces : ndarray of int, shape ``(F, 3)``
    tangents : ndarray, shape ``(V, 4)``, float, or None (no TANGENT)

    Without TANGENT only ``mesh.tangent_present`` runs (and fails); without
    NORMAL the orthogonality and MikkTSpace rules cannot run; without UVs the
    MikkTSpace rule cannot run.
    """
    out = []
    if "mesh.tangent_present" not in skip:
        out.append(rule_tangent_present(tangents))
    if tangents is None:
        return out
    if "mesh.tangent_unit" not in skip:
        out.append(
            rule_tangent_unit(tangents, threshold=threshold_of(thresholds, "mesh.tangent_unit"))
        )
    if normals is not None and "mesh.tangent_orthogonal" not in skip:
        out.append(
            rule_tangent_orthogonal(
                tangents, normals, threshold=threshold_of(thresholds, "mesh.tangent_orthogonal")
            )
        )
    if "mesh.tangent_w" not in skip:
        out.append(rule_tangent_w(tangents, threshold=threshold_of(thresholds, "mesh.tangent_w")))
    if "mesh.tangent_w_per_triangle" not in skip:
        out.append(rule_tangent_w_per_triangle(tangents, faces))
    if normals is not None and uvs is not None and "mesh.tangent_mikktspace" not in skip:
        out.append(
            rule_tangent_mikktspace(
                tangents,
                positions,
                normals,
                uvs,
                faces,
                threshold=threshold_of(thresholds, "mesh.tangent_mikktspace"),
                angle_deg=threshold_of(thresholds, "mesh.tangent_mikktspace.angle_deg"),
            )
        )
    return out
