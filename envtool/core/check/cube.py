"""Rules for cube maps, and the diagnosis of a failed seam check.

The seam measure itself is :func:`envtool.core.cube.seams.check_cube_seams`.
When edges fail, :func:`diagnose_seams` finds the fault that explains them:
it tries undoing each plausible fault (one face rotated by 90, 180 or 270
degrees, mirrored left-right or top-bottom, or two faces swapped) on the cube
and keeps the one after which every edge passes (or the largest edge score
falls most). A face rotated in place fails its four edges while each
neighbour fails one, so counting failed edges alone names the neighbours too;
undoing the fault names the one face (or the two swapped faces) and how.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envtool.core.check.common import (
    allowed_size_result,
    count_negative,
    count_nonfinite,
    power_of_two_result,
)
from envtool.core.check.registry import RuleResult, register_threshold, result, rule, threshold_of
from envtool.core.conventions import FACE_NAMES
from envtool.core.cube.seams import (
    DEFAULT_CORNER_THRESHOLD,
    DEFAULT_SEAM_THRESHOLD,
    MIN_CONCLUSIVE_SIZE,
    SeamReport,
    check_cube_seams,
)

__all__ = [
    "SeamDiagnosis",
    "diagnose_seams",
    "rule_cube_faces_square",
    "rule_cube_power_of_two",
    "rule_cube_size",
    "rule_cube_finite",
    "rule_cube_non_negative",
    "rule_cube_seams",
    "cube_rules",
]

register_threshold("cube.seams.corner", DEFAULT_CORNER_THRESHOLD)

#: Faces are reduced to at most this size (box filter) to try the candidate fixes.
DIAGNOSIS_SIZE = 64


@rule("cube.faces_square", figure="number of faces not N x N (or not all the same N)")
def rule_cube_faces_square(face_shapes) -> RuleResult:
    """Six faces, each N x N, all the same N.

    Parameters
    ----------
    face_shapes : sequence of (int, int)
        ``(height, width)`` of each face as stored (six of them).
    """
    shapes = [tuple(int(v) for v in s[:2]) for s in face_shapes]
    if len(shapes) != 6:
        return result(
            "cube.faces_square", False, abs(6 - len(shapes)), 0, f"{len(shapes)} faces instead of 6"
        )
    sizes = [h for h, w in shapes if h == w]
    common = max(set(sizes), key=sizes.count) if sizes else None
    bad = [i for i, (h, w) in enumerate(shapes) if h != w or h != common]
    if not bad:
        return result("cube.faces_square", True, 0, 0, f"6 faces of {common} x {common}")
    listed = ", ".join(f"{FACE_NAMES[i]} {shapes[i][1]}x{shapes[i][0]}" for i in bad)
    return result(
        "cube.faces_square",
        False,
        len(bad),
        0,
        f"{len(bad)} face(s) not square or not {common} x {common}: {listed}",
    )


@rule("cube.power_of_two", figure="face size N (passes for a power of two; only when configured)")
def rule_cube_power_of_two(size: int) -> RuleResult:
    """The face size is a power of two (mip chains down to 1 x 1)."""
    return power_of_two_result("cube.power_of_two", size)


@rule("cube.size", figure="face size N (passes when allowed by the configured sizes)")
def rule_cube_size(size: int, *, sizes=None, max_size=None) -> RuleResult:
    """The face size is one of the configured sizes and at most the largest."""
    return allowed_size_result("cube.size", size, sizes=sizes, max_size=max_size)


@rule("cube.finite", figure="number of NaN or infinite samples")
def rule_cube_finite(faces: np.ndarray) -> RuleResult:
    """No NaN or infinite sample."""
    return count_nonfinite("cube.finite", faces)


@rule("cube.non_negative", figure="number of negative colour samples", severity="warning")
def rule_cube_non_negative(faces: np.ndarray, *, alpha_channel: int | None = None) -> RuleResult:
    """No negative colour sample (lossy EXR often holds small ones; a renderer clamps them)."""
    return count_negative("cube.non_negative", faces, alpha_channel=alpha_channel)


# ------------------------------------------------------------------ diagnosis


@dataclass(frozen=True)
class SeamDiagnosis:
    """The fault that explains a failed seam check.

    Attributes
    ----------
    faces : tuple of str
        The face (or the two swapped faces) at fault, e.g. ``("+Z",)``.
    fault : str
        ``"rotated 90° counter-clockwise"``, ``"rotated 180°"``, ``"rotated 90°
        clockwise"``, ``"mirrored left-right"``, ``"mirrored top-bottom"``, or
        ``"swapped with -X"``.
    explains : bool
        Whether undoing the fault makes every edge pass.
    score_before, score_after : float
        The largest edge score before and after undoing it (on the reduced cube).
    """

    faces: tuple
    fault: str
    explains: bool
    score_before: float
    score_after: float

    @property
    def text(self) -> str:
        return f"{self.faces[0]} {self.fault}"

    def as_dict(self) -> dict:
        return {
            "faces": list(self.faces),
            "fault": self.fault,
            "explains_every_edge": self.explains,
            "score_before": self.score_before,
            "score_after": self.score_after,
        }


# np.rot90(k) turns counter-clockwise; undoing fix k means the fault was rot90(-k)
_ROTATIONS = {1: "rotated 90° clockwise", 2: "rotated 180°", 3: "rotated 90° counter-clockwise"}


def _reduced(faces: np.ndarray, size: int) -> np.ndarray:
    n = faces.shape[1]
    k = n // size
    if k <= 1:
        return np.asarray(faces, dtype=np.float32)
    m = k * size
    f = np.asarray(faces[:, :m, :m], dtype=np.float32)
    return f.reshape(6, size, k, size, k, f.shape[-1]).mean(axis=(2, 4))


def _with_face(faces: np.ndarray, face: int, image: np.ndarray) -> np.ndarray:
    out = faces.copy()
    out[face] = image
    return out


def _max_edge(faces, threshold, corner_threshold, alpha_channel):
    report = check_cube_seams(
        faces,
        threshold=threshold,
        corner_threshold=corner_threshold,
        alpha_channel=alpha_channel,
        min_size=1,
    )
    return report.worst_edge.score, all(e.passed for e in report.edges)


def diagnose_seams(
    faces: np.ndarray,
    report: SeamReport,
    *,
    alpha_channel: int | None = None,
) -> SeamDiagnosis | None:
    """The single fault whose undoing best repairs the failed edges of ``report``.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``, float, linear, finite
    report : SeamReport
        :func:`~envtool.core.cube.seams.check_cube_seams` of ``faces``.
    alpha_channel : int, optional

    Returns
    -------
    SeamDiagnosis or None
        None when no edge failed, or when no single rotation, mirror or swap
        of the faces beside failed edges lowers the largest edge score by at
        least a third (the fault is elsewhere: a seam in the source, a
        resampling bug).

    Notes
    -----
    Candidates run on faces box-reduced to at most :data:`DIAGNOSIS_SIZE`
    texels, judged with the seam thresholds of ``report``: the faces with the
    most failed edges first, and the first candidate after which every edge
    passes ends the search (at most about 45 seam checks of 64 x 64 faces).
    """
    failed = [e for e in report.edges if not e.passed]
    if not failed:
        return None
    small = _reduced(np.asarray(faces), DIAGNOSIS_SIZE)
    t, ct = report.threshold, report.corner_threshold
    before, _ = _max_edge(small, t, ct, alpha_channel)
    counts = [0] * 6
    for e in failed:
        counts[e.edge.face_a] += 1
        counts[e.edge.face_b] += 1
    # the faces with the most failed edges first: a broken face fails all its own
    touched = sorted((f for f in range(6) if counts[f]), key=lambda f: (-counts[f], f))

    def candidates():  # (faces at fault, fault, the cube with the fault undone)
        for f in touched:
            name = (FACE_NAMES[f],)
            for k, fault in _ROTATIONS.items():
                yield name, fault, _with_face(small, f, np.rot90(small[f], k))
            yield name, "mirrored left-right", _with_face(small, f, small[f][:, ::-1])
            yield name, "mirrored top-bottom", _with_face(small, f, small[f][::-1])
        for a in touched:
            for b in range(6):
                if b != a and (not counts[b] or touched.index(b) > touched.index(a)):
                    swapped = small.copy()
                    swapped[[a, b]] = small[[b, a]]
                    yield (FACE_NAMES[a], FACE_NAMES[b]), f"swapped with {FACE_NAMES[b]}", swapped

    best = None
    for names, fault, trial in candidates():
        score, ok = _max_edge(trial, t, ct, alpha_channel)
        key = (not ok, score)
        if best is None or key < best[0]:
            best = (key, names, fault, ok, score)
        if ok:
            break  # every edge passes: this fault explains the failure
    (_, names, fault, ok, score) = best
    if not ok and score > before * 2 / 3:
        return None
    return SeamDiagnosis(tuple(names), fault, bool(ok), float(before), float(score))


@rule(
    "cube.seams",
    figure="largest seam ratio over the 12 edges (corners: the 'cube.seams.corner' threshold)",
    threshold=DEFAULT_SEAM_THRESHOLD,
)
def rule_cube_seams(
    faces: np.ndarray,
    *,
    threshold: float = DEFAULT_SEAM_THRESHOLD,
    corner_threshold: float = DEFAULT_CORNER_THRESHOLD,
    alpha_channel: int | None = None,
) -> RuleResult:
    """Every edge and corner continues across (envtool.core.cube.seams).

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``, float, linear, finite

    Notes
    -----
    The figure is the largest edge score. On failure the message names the
    fault found by :func:`diagnose_seams` (the face and how it is rotated,
    mirrored or swapped), else the faces with the most failed edges. The
    result's ``details`` hold the whole seam report and the diagnosis.
    """
    report = check_cube_seams(
        faces, threshold=threshold, corner_threshold=corner_threshold, alpha_channel=alpha_channel
    )
    details = report.as_dict()
    worst = report.worst_edge
    figure = worst.score
    if not report.conclusive:
        msg = (
            f"worst edge {worst.edge.name} ratio {figure:.3g}; faces of {report.size} texels "
            f"are below {MIN_CONCLUSIVE_SIZE}, too small for a conclusive seam check"
        )
        return result(
            "cube.seams", True, figure, threshold, msg, severity="warning", details=details
        )
    if report.passed:
        msg = f"worst edge {worst.edge.name} ratio {figure:.3g} <= {threshold:g}"
        return result("cube.seams", True, figure, threshold, msg, details=details)
    diagnosis = diagnose_seams(faces, report, alpha_channel=alpha_channel)
    failed = [e for e in report.edges if not e.passed]
    bad_corners = [c for c in report.corners if not c.passed]
    if diagnosis is not None:
        details["suspect_faces"] = list(diagnosis.faces)
        details["diagnosis"] = diagnosis.as_dict()
        cause = f"{diagnosis.text}" + (
            "" if diagnosis.explains else " (undoing it repairs most, not all, failed edges)"
        )
    else:
        details["diagnosis"] = None
        suspects = report.suspect_faces or report.failed_faces
        cause = (
            f"faces {' '.join(suspects)} (no single rotation, mirror or swap explains it)"
            if suspects
            else "corners only"
        )
    parts = []
    if failed:
        parts.append(
            f"{len(failed)} edge(s) fail (worst {worst.edge.name} ratio {figure:.3g} > "
            f"{threshold:g})"
        )
    if bad_corners:
        wc = max(bad_corners, key=lambda c: c.score)
        parts.append(
            f"{len(bad_corners)} corner(s) fail (worst {wc.corner.name} {wc.score:.3g} > "
            f"{corner_threshold:g})"
        )
    msg = "; ".join(parts) + f": likely {cause}"
    return result("cube.seams", False, figure, threshold, msg, details=details)


def cube_rules(
    faces: np.ndarray,
    *,
    face_shapes=None,
    alpha_channel: int | None = None,
    power_of_two: bool = False,
    sizes=None,
    max_size=None,
    thresholds: dict | None = None,
    skip=(),
) -> list[RuleResult]:
    """All cube rules on one cube map, in registry order.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``, float32, linear
    face_shapes : sequence of (int, int), optional
        Face shapes as stored, for ``cube.faces_square``; default: those of ``faces``.
    power_of_two : bool
        Run ``cube.power_of_two``.
    sizes, max_size : optional
        Run ``cube.size`` when either is given.
    thresholds : dict, optional
        Rule name -> threshold, overriding the defaults.
    skip : collection of str
        Rule names not to run.

    Notes
    -----
    The seam check needs finite texels: when ``cube.finite`` fails, the seam
    check runs on the faces with non-finite samples set to 0.
    """
    f = np.asarray(faces)
    out = []
    shapes = face_shapes if face_shapes is not None else [fc.shape[:2] for fc in f]
    if "cube.faces_square" not in skip:
        out.append(rule_cube_faces_square(shapes))
    n = int(f.shape[1])
    if power_of_two and "cube.power_of_two" not in skip:
        out.append(rule_cube_power_of_two(n))
    if (sizes or max_size is not None) and "cube.size" not in skip:
        out.append(rule_cube_size(n, sizes=sizes, max_size=max_size))
    finite = rule_cube_finite(f)
    if "cube.finite" not in skip:
        out.append(finite)
    if "cube.non_negative" not in skip:
        out.append(rule_cube_non_negative(f, alpha_channel=alpha_channel))
    if "cube.seams" not in skip:
        g = f if finite.passed else np.where(np.isfinite(f), f, 0).astype(f.dtype)
        out.append(
            rule_cube_seams(
                g,
                threshold=threshold_of(thresholds, "cube.seams"),
                corner_threshold=threshold_of(thresholds, "cube.seams.corner"),
                alpha_channel=alpha_channel,
            )
        )
    return out
