"""The rules of ``envtool check``: one pure function per rule, numpy only.

Every rule takes arrays (or plain numbers describing a file) and returns a
:class:`RuleResult`: the rule's name, whether it passed, its severity, the one
number it measured (the *figure*), the threshold that number was held
against, and a sentence for the report. Nothing here reads files; the I/O
layer (:mod:`envtool.io.assets`) reads them and calls these.

Rule names are ``<kind>.<rule>`` (``cube.seams``, ``normal.convention``, ...);
a configuration can skip any of them by name, and change any threshold by
name (see ``docs/check-ci.md``). :data:`RULES` lists every rule with its figure,
default threshold and severity.

Severity: an ``"error"`` that does not pass fails the asset; a ``"warning"``
that does not pass is reported but the asset still passes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np

from envtool.core._shared.arrays import unit_vectors
from envtool.core.cube.seams import (
    DEFAULT_CORNER_THRESHOLD,
    DEFAULT_SEAM_THRESHOLD,
    MIN_CONCLUSIVE_SIZE,
    SEAM_FLOOR,
    check_cube_seams,
    perceptual,
)
from envtool.core.normals.height import DEFAULT_CONVENTION, NORMAL_MAP_CONVENTIONS

__all__ = [
    "RuleResult",
    "RuleInfo",
    "RULES",
    "DEFAULT_THRESHOLDS",
    "rule_finite",
    "rule_non_negative",
    "rule_power_of_two",
    "rule_allowed_size",
    "rule_cube_faces_square",
    "rule_cube_seams",
    "rule_latlong_aspect",
    "rule_latlong_seam",
    "rule_latlong_poles",
    "latlong_seam_ratio",
    "latlong_pole_spread",
    "rule_normal_length",
    "rule_normal_z",
    "rule_normal_convention",
    "rule_normal_no_colour_tag",
    "curl_energy",
    "detect_normal_convention",
    "ConventionEstimate",
    "rule_tangent_present",
    "rule_tangent_unit",
    "rule_tangent_orthogonal",
    "rule_tangent_w",
    "rule_tangent_w_per_triangle",
    "rule_tangent_mikktspace",
    "cube_rules",
    "latlong_rules",
    "normal_map_rules",
    "mesh_rules",
]

Severity = Literal["error", "warning"]


@dataclass(frozen=True)
class RuleResult:
    """The outcome of one rule on one asset.

    Attributes
    ----------
    rule : str
        ``<kind>.<rule>``, e.g. ``"cube.seams"``.
    passed : bool
    severity : {"error", "warning"}
        What a failure means: an error fails the asset, a warning does not.
    figure : float
        The number the rule measured (NaN when there was nothing to measure).
    threshold : float
        The limit the figure was compared with (see :data:`RULES` for which
        side passes).
    message : str
        One sentence for the report, naming the figure and the threshold.
    """

    rule: str
    passed: bool
    severity: Severity
    figure: float
    threshold: float
    message: str

    def as_dict(self) -> dict:
        d = asdict(self)
        # JSON has no NaN/inf: report them as None
        for key in ("figure", "threshold"):
            if not math.isfinite(d[key]):
                d[key] = None
        return d


@dataclass(frozen=True)
class RuleInfo:
    """What a rule measures: the figure, its default threshold, its severity."""

    name: str
    figure: str
    threshold: float
    severity: Severity


#: Every rule, in the order it runs within its kind.
RULES: dict[str, RuleInfo] = {
    r.name: r
    for r in (
        RuleInfo(
            "cube.faces_square", "number of faces not N x N (or not all the same N)", 0, "error"
        ),
        RuleInfo(
            "cube.power_of_two",
            "face size N (passes when N is a power of two; only when configured)",
            0,
            "error",
        ),
        RuleInfo(
            "cube.size", "face size N (passes when allowed by the configured sizes)", 0, "error"
        ),
        RuleInfo("cube.finite", "number of NaN or infinite samples", 0, "error"),
        RuleInfo("cube.non_negative", "number of negative colour samples", 0, "warning"),
        RuleInfo(
            "cube.seams",
            "largest seam ratio over the 12 edges (corners: 'corner' threshold)",
            DEFAULT_SEAM_THRESHOLD,
            "error",
        ),
        RuleInfo("latlong.aspect", "width / height - 2", 0, "error"),
        RuleInfo(
            "latlong.size", "height (passes when allowed by the configured sizes)", 0, "error"
        ),
        RuleInfo("latlong.finite", "number of NaN or infinite samples", 0, "error"),
        RuleInfo("latlong.non_negative", "number of negative colour samples", 0, "warning"),
        RuleInfo(
            "latlong.seam",
            "u-seam ratio: mean |first - last column| / (mean |column j - column j+1| + 1e-3)",
            3.0,
            "error",
        ),
        RuleInfo("latlong.poles", "worst pole-row spread / image spread", 0.5, "warning"),
        RuleInfo(
            "normal.power_of_two",
            "width and height (passes when powers of two; only when configured)",
            0,
            "error",
        ),
        RuleInfo("latlong.power_of_two", "height (only when configured)", 0, "error"),
        RuleInfo(
            "normal.size", "largest edge (passes when allowed by the configured sizes)", 0, "error"
        ),
        RuleInfo(
            "normal.length",
            "fraction of texels with | |2c - 1| - 1 | above the quantisation budget",
            0.01,
            "error",
        ),
        RuleInfo(
            "normal.z",
            "fraction of texels with decoded z below -(quantisation step)",
            0.001,
            "error",
        ),
        RuleInfo(
            "normal.convention",
            "curl energy of the expected convention / that of the "
            "other (< 1: expected is integrable)",
            1.25,
            "error",
        ),
        RuleInfo(
            "normal.colour_tag",
            "number of colour tags in the file (sRGB, gAMA, iCCP, ...)",
            0,
            "error",
        ),
        RuleInfo("mesh.tangent_present", "1 if the mesh has TANGENT, else 0", 1, "error"),
        RuleInfo("mesh.tangent_unit", "max | |T.xyz| - 1 |", 1e-3, "error"),
        RuleInfo("mesh.tangent_orthogonal", "max |T.xyz . N| (unit vectors)", 1e-2, "error"),
        RuleInfo("mesh.tangent_w", "max | |w| - 1 |", 1e-3, "error"),
        RuleInfo(
            "mesh.tangent_w_per_triangle", "triangles whose corners disagree on sign(w)", 0, "error"
        ),
        RuleInfo(
            "mesh.tangent_mikktspace",
            "fraction of corners whose tangent is more than "
            "the angle tolerance (5 deg) from MikkTSpace's, or whose w differs",
            0.01,
            "error",
        ),
    )
}

#: rule name -> default threshold (a configuration overrides them by name).
DEFAULT_THRESHOLDS: dict[str, float] = {name: r.threshold for name, r in RULES.items()}
DEFAULT_THRESHOLDS["cube.seams.corner"] = DEFAULT_CORNER_THRESHOLD
DEFAULT_THRESHOLDS["normal.convention.undetermined"] = 0.8
DEFAULT_THRESHOLDS["mesh.tangent_mikktspace.angle_deg"] = 5.0


def _result(
    rule: str, passed: bool, figure, threshold, message: str, severity: Severity | None = None
) -> RuleResult:
    return RuleResult(
        rule,
        bool(passed),
        severity or RULES[rule].severity,
        float(figure),
        float(threshold),
        message,
    )


def _threshold(thresholds: dict | None, name: str) -> float:
    if thresholds and name in thresholds:
        return float(thresholds[name])
    return float(DEFAULT_THRESHOLDS[name])


# ------------------------------------------------------------------ image basics


def rule_finite(kind: str, pixels: np.ndarray) -> RuleResult:
    """``<kind>.finite``: no NaN or infinite sample.

    Parameters
    ----------
    kind : str
        ``"cube"`` or ``"latlong"`` (the prefix of the rule name).
    pixels : ndarray, any shape, float
    """
    bad = int(np.count_nonzero(~np.isfinite(pixels)))
    return _result(
        f"{kind}.finite",
        bad == 0,
        bad,
        0,
        f"{bad} NaN or infinite sample(s)" if bad else "all samples finite",
    )


def rule_non_negative(
    kind: str, pixels: np.ndarray, *, alpha_channel: int | None = None
) -> RuleResult:
    """``<kind>.non_negative`` (warning): no negative colour sample.

    Lossy float EXR (DWAA/DWAB) often holds small negatives; a renderer clamps
    them, so this is a warning.

    Parameters
    ----------
    pixels : ndarray, shape ``(..., C)``, float, linear
    alpha_channel : int, optional
        Left out of the count.
    """
    x = np.asarray(pixels)
    keep = [c for c in range(x.shape[-1]) if c != alpha_channel]
    x = x[..., keep] if len(keep) != x.shape[-1] else x
    with np.errstate(invalid="ignore"):
        neg = x < 0
    count = int(np.count_nonzero(neg))
    lowest = float(np.min(x[neg])) if count else 0.0
    return _result(
        f"{kind}.non_negative",
        count == 0,
        count,
        0,
        f"{count} negative sample(s), lowest {lowest:.3g}" if count else "no negative samples",
    )


def _is_power_of_two(n: int) -> bool:
    return n > 0 and n & (n - 1) == 0


def rule_power_of_two(kind: str, size: int) -> RuleResult:
    """``<kind>.power_of_two``: the size is 1, 2, 4, 8, ... (mip chains down to 1x1)."""
    ok = _is_power_of_two(int(size))
    return _result(
        f"{kind}.power_of_two", ok, size, 0, f"size {size} is {'' if ok else 'not '}a power of two"
    )


def rule_allowed_size(kind: str, size: int, *, sizes=None, max_size=None) -> RuleResult:
    """``<kind>.size``: the size is one of ``sizes`` (if given) and at most ``max_size``."""
    size = int(size)
    ok = True
    why = []
    if sizes:
        allowed = sorted(int(s) for s in sizes)
        if size not in allowed:
            ok = False
            why.append(f"not one of {allowed}")
    if max_size is not None and size > int(max_size):
        ok = False
        why.append(f"above the largest allowed {int(max_size)}")
    limit = float(max_size) if max_size is not None else float("nan")
    return _result(
        f"{kind}.size", ok, size, limit, f"size {size} " + (" and ".join(why) if why else "allowed")
    )


# ---------------------------------------------------------------------------- cube


def rule_cube_faces_square(face_shapes) -> RuleResult:
    """``cube.faces_square``: six faces, each ``N x N``, all the same ``N``.

    Parameters
    ----------
    face_shapes : sequence of (int, int)
        ``(height, width)`` of each face as stored (six of them).
    """
    shapes = [tuple(int(v) for v in s[:2]) for s in face_shapes]
    if len(shapes) != 6:
        return _result(
            "cube.faces_square", False, abs(6 - len(shapes)), 0, f"{len(shapes)} faces instead of 6"
        )
    sizes = [h for h, w in shapes if h == w]
    common = max(set(sizes), key=sizes.count) if sizes else None
    bad = [i for i, (h, w) in enumerate(shapes) if h != w or h != common]
    if not bad:
        return _result("cube.faces_square", True, 0, 0, f"6 faces of {common} x {common}")
    from envtool.core.conventions import FACE_NAMES

    listed = ", ".join(f"{FACE_NAMES[i]} {shapes[i][1]}x{shapes[i][0]}" for i in bad)
    return _result(
        "cube.faces_square",
        False,
        len(bad),
        0,
        f"{len(bad)} face(s) not square or not {common} x {common}: {listed}",
    )


def rule_cube_seams(
    faces: np.ndarray,
    *,
    threshold: float = DEFAULT_SEAM_THRESHOLD,
    corner_threshold: float = DEFAULT_CORNER_THRESHOLD,
    alpha_channel: int | None = None,
) -> RuleResult:
    """``cube.seams``: every edge and corner continues across (see :mod:`envtool.core.cube.seams`).

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``, float, linear, finite

    Notes
    -----
    The figure is the largest edge score of
    :func:`envtool.core.cube.seams.check_cube_seams`; the message names the worst
    edge, the faces beside failed edges and any failed corner.
    """
    report = check_cube_seams(
        faces, threshold=threshold, corner_threshold=corner_threshold, alpha_channel=alpha_channel
    )
    worst = report.worst_edge
    figure = worst.score
    if not report.conclusive:
        msg = (
            f"worst edge {worst.edge.name} ratio {figure:.3g}; faces of {report.size} texels "
            f"are below {MIN_CONCLUSIVE_SIZE}, too small for a conclusive seam check"
        )
        return _result("cube.seams", True, figure, threshold, msg, severity="warning")
    if report.passed:
        msg = f"worst edge {worst.edge.name} ratio {figure:.3g} <= {threshold:g}"
    else:
        bad_corners = [c for c in report.corners if not c.passed]
        parts = []
        if report.failed_faces:
            parts.append(
                f"edges beside faces {' '.join(report.failed_faces)} fail "
                f"(worst {worst.edge.name} ratio {figure:.3g} > {threshold:g})"
            )
        if bad_corners:
            wc = max(bad_corners, key=lambda c: c.score)
            parts.append(
                f"{len(bad_corners)} corner(s) fail (worst {wc.corner.name} "
                f"{wc.score:.3g} > {corner_threshold:g})"
            )
        msg = "; ".join(parts) + ": a face rotated, mirrored or swapped?"
    return _result("cube.seams", report.passed, figure, threshold, msg)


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
    """All cube rules on one cube map, in :data:`RULES` order.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``, float32, linear
    face_shapes : sequence of (int, int), optional
        Face shapes as stored, for ``cube.faces_square``; default: those of
        ``faces``.
    power_of_two : bool
        Run ``cube.power_of_two``.
    sizes, max_size : optional
        Run ``cube.size`` when either is given.
    thresholds : dict, optional
        Rule name -> threshold, overriding :data:`DEFAULT_THRESHOLDS`.
    skip : collection of str
        Rule names not to run.

    The seam check needs finite texels: when ``cube.finite`` fails, the
    seam check runs on the faces with non-finite samples set to 0.
    """
    f = np.asarray(faces)
    out = []
    shapes = face_shapes if face_shapes is not None else [fc.shape[:2] for fc in f]
    if "cube.faces_square" not in skip:
        out.append(rule_cube_faces_square(shapes))
    n = int(f.shape[1])
    if power_of_two and "cube.power_of_two" not in skip:
        out.append(rule_power_of_two("cube", n))
    if (sizes or max_size is not None) and "cube.size" not in skip:
        out.append(rule_allowed_size("cube", n, sizes=sizes, max_size=max_size))
    finite = rule_finite("cube", f)
    if "cube.finite" not in skip:
        out.append(finite)
    if "cube.non_negative" not in skip:
        out.append(rule_non_negative("cube", f, alpha_channel=alpha_channel))
    if "cube.seams" not in skip:
        g = f if finite.passed else np.where(np.isfinite(f), f, 0).astype(f.dtype)
        out.append(
            rule_cube_seams(
                g,
                threshold=_threshold(thresholds, "cube.seams"),
                corner_threshold=_threshold(thresholds, "cube.seams.corner"),
                alpha_channel=alpha_channel,
            )
        )
    return out


# ------------------------------------------------------------------------ lat-long


def rule_latlong_aspect(height: int, width: int) -> RuleResult:
    """``latlong.aspect``: width is exactly twice the height (360 x 180 degrees)."""
    h, w = int(height), int(width)
    dev = w / h - 2.0 if h > 0 else float("inf")
    ok = h > 0 and w == 2 * h
    return _result("latlong.aspect", ok, dev, 0, f"{w} x {h} is {'' if ok else 'not '}2:1")


def latlong_seam_ratio(pixels: np.ndarray, *, alpha_channel: int | None = None) -> float:
    """Jump across the u seam relative to the jumps between neighbouring columns.

    Parameters
    ----------
    pixels : ndarray, shape ``(H, W, C)``, float, linear, finite, ``W >= 3``

    Returns
    -------
    float
        ``mean |p[:, 0] - p[:, W-1]| / (mean |p[:, j] - p[:, j+1]| + 1e-3)``
        (means over rows, channels and ``j = 0 .. W-2``), in the perceptual
        domain of the seam check (:func:`envtool.core.cube.seams.perceptual`).
        About 1 for a full 360 degree panorama, far above 1 when the two
        ends do not meet (a cropped or shifted-by-part panorama).
    """
    p = perceptual(np.asarray(pixels), alpha_channel=alpha_channel)
    cross = float(np.mean(np.abs(p[:, 0] - p[:, -1])))
    inner = float(np.mean(np.abs(np.diff(p, axis=1))))
    return cross / (inner + SEAM_FLOOR)


def latlong_pole_spread(pixels: np.ndarray, *, alpha_channel: int | None = None) -> float:
    """How far the top and bottom rows are from constant, relative to the image.

    Parameters
    ----------
    pixels : ndarray, shape ``(H, W, C)``, float, linear, finite

    Returns
    -------
    float
        ``max(s_top, s_bottom) / (s_image + 1e-3)`` with ``s`` the standard
        deviation (over texels, averaged over channels) in the perceptual
        domain. Every texel of a pole row sees (nearly) the same direction, so
        this is near 0 for a lat-long map and near 1 for an image that is not
        one (a photograph that happens to be 2:1).
    """
    p = perceptual(np.asarray(pixels), alpha_channel=alpha_channel)
    s_img = float(np.mean(np.std(p.reshape(-1, p.shape[-1]), axis=0)))
    s_top = float(np.mean(np.std(p[0], axis=0)))
    s_bot = float(np.mean(np.std(p[-1], axis=0)))
    return max(s_top, s_bot) / (s_img + SEAM_FLOOR)


def rule_latlong_seam(
    pixels: np.ndarray, *, threshold: float | None = None, alpha_channel: int | None = None
) -> RuleResult:
    """``latlong.seam``: the first and last columns meet (see :func:`latlong_seam_ratio`)."""
    t = DEFAULT_THRESHOLDS["latlong.seam"] if threshold is None else float(threshold)
    if pixels.shape[1] < 3:
        return _result("latlong.seam", True, float("nan"), t, "too narrow to measure")
    r = latlong_seam_ratio(pixels, alpha_channel=alpha_channel)
    ok = r <= t
    return _result(
        "latlong.seam",
        ok,
        r,
        t,
        f"u-seam ratio {r:.3g} {'<=' if ok else '>'} {t:g}"
        + ("" if ok else ": the left and right edges do not meet"),
    )


def rule_latlong_poles(
    pixels: np.ndarray, *, threshold: float | None = None, alpha_channel: int | None = None
) -> RuleResult:
    """``latlong.poles`` (warning): pole rows nearly constant (:func:`latlong_pole_spread`)."""
    t = DEFAULT_THRESHOLDS["latlong.poles"] if threshold is None else float(threshold)
    s = latlong_pole_spread(pixels, alpha_channel=alpha_channel)
    ok = s <= t
    return _result(
        "latlong.poles",
        ok,
        s,
        t,
        f"pole-row spread {s:.3g} of the image's {'<=' if ok else '>'} {t:g}"
        + ("" if ok else ": is this really a lat-long map?"),
    )


def latlong_rules(
    pixels: np.ndarray,
    *,
    alpha_channel: int | None = None,
    sizes=None,
    max_size=None,
    thresholds: dict | None = None,
    skip=(),
) -> list[RuleResult]:
    """All lat-long rules on one image ``(H, W, C)`` float32 linear, in :data:`RULES` order.

    The seam and pole rules run on the image with non-finite samples set to 0.
    """
    x = np.asarray(pixels)
    h, w = x.shape[:2]
    out = []
    if "latlong.aspect" not in skip:
        out.append(rule_latlong_aspect(h, w))
    if (sizes or max_size is not None) and "latlong.size" not in skip:
        out.append(rule_allowed_size("latlong", h, sizes=sizes, max_size=max_size))
    finite = rule_finite("latlong", x)
    if "latlong.finite" not in skip:
        out.append(finite)
    if "latlong.non_negative" not in skip:
        out.append(rule_non_negative("latlong", x, alpha_channel=alpha_channel))
    if not finite.passed:
        x = np.where(np.isfinite(x), x, 0).astype(x.dtype)
    if "latlong.seam" not in skip:
        out.append(
            rule_latlong_seam(
                x, threshold=_threshold(thresholds, "latlong.seam"), alpha_channel=alpha_channel
            )
        )
    if "latlong.poles" not in skip:
        out.append(
            rule_latlong_poles(
                x, threshold=_threshold(thresholds, "latlong.poles"), alpha_channel=alpha_channel
            )
        )
    return out


# ---------------------------------------------------------------------- normal maps


def _decoded(encoded: np.ndarray) -> np.ndarray:
    return 2.0 * np.asarray(encoded, dtype=np.float32)[..., :3] - 1.0


def _length_budget(bits: int) -> float:
    # One code of quantisation per component moves the decoded vector by at
    # most 1/(2^b - 1) per axis: |delta n| <= sqrt(3)/(2^b - 1). Lossy
    # compression (JPEG, BC) adds a few codes, so the budget is 4 codes.
    q = 1.0 / (2.0 ** min(int(bits), 16) - 1.0)
    return 4.0 * math.sqrt(3.0) * q


def rule_normal_length(
    encoded: np.ndarray, *, bits: int = 8, threshold: float | None = None
) -> RuleResult:
    """``normal.length``: decoded vectors have unit length within quantisation.

    Parameters
    ----------
    encoded : ndarray, shape ``(H, W, >=3)``, float in ``[0, 1]``, as stored (data)
    bits : int
        Bits per sample of the file (8, 16; 32 for float files).

    Notes
    -----
    ``n = 2 c - 1``; a texel is off when ``| |n| - 1 | > 4 sqrt(3) / (2^b - 1)``
    (four codes of quantisation on every axis: 0.027 for 8 bits). The figure
    is the fraction of texels off; the rule fails above ``threshold`` (1 %).
    """
    t = DEFAULT_THRESHOLDS["normal.length"] if threshold is None else float(threshold)
    n = _decoded(encoded)
    length = np.sqrt(np.einsum("...k,...k->...", n, n))
    budget = _length_budget(bits)
    with np.errstate(invalid="ignore"):
        off = ~(np.abs(length - 1.0) <= budget)
    frac = float(np.count_nonzero(off)) / max(1, off.size)
    ok = frac <= t
    return _result(
        "normal.length",
        ok,
        frac,
        t,
        f"{100 * frac:.3g}% of texels have | |n| - 1 | > {budget:.3g} "
        f"({'<=' if ok else '>'} {100 * t:g}%)"
        + ("" if ok else ": not a unit normal map (sRGB-decoded? renormalised?)"),
    )


def rule_normal_z(
    encoded: np.ndarray, *, bits: int = 8, threshold: float | None = None
) -> RuleResult:
    """``normal.z``: decoded ``z >= 0`` (the normal faces out of the surface).

    A texel counts as negative when ``z < -1/(2^b - 1)`` (one code below 0.5);
    the figure is the fraction of such texels, failing above ``threshold`` (0.1 %).
    """
    t = DEFAULT_THRESHOLDS["normal.z"] if threshold is None else float(threshold)
    z = _decoded(encoded)[..., 2]
    step = 1.0 / (2.0 ** min(int(bits), 16) - 1.0)
    with np.errstate(invalid="ignore"):
        frac = float(np.count_nonzero(z < -step)) / max(1, z.size)
    ok = frac <= t
    return _result(
        "normal.z",
        ok,
        frac,
        t,
        f"{100 * frac:.3g}% of texels point into the surface (z < 0) "
        f"({'<=' if ok else '>'} {100 * t:g}%)",
    )


def curl_energy(encoded: np.ndarray, *, y_sign: float = 1.0) -> float:
    """Relative curl of the slope field a normal map implies, for one sign of y.

    Parameters
    ----------
    encoded : ndarray, shape ``(H, W, >=3)``, float in ``[0, 1]`` (data, as stored)
    y_sign : {+1, -1}
        +1 reads green as y up the image (OpenGL), -1 as y down (DirectX).

    Returns
    -------
    float
        ``mean |d(gx)/dy - d(gy)/dx| / mean(|d(gx)/dx| + |d(gy)/dy| + |d(gx)/dy| +
        |d(gy)/dx|)`` over interior texels; NaN when the map is flat.

    Notes
    -----
    With ``n = 2 c - 1``, the slopes are ``gx = -nx / nz``, ``gy = -s ny / nz``
    (``nz`` clamped to at least 1e-3), x to the right and y up the image (y =
    -row), derivatives by central differences. A height field's slopes are a
    gradient, ``(gx, gy) = grad h``, whose curl ``d(gx)/dy - d(gy)/dx`` is zero;
    read with the wrong sign of y, the curl becomes ``2 d2h/dxdy``, as large
    as the other second derivatives. The ratio is scale-free (strength does
    not matter).
    """
    n = _decoded(encoded)
    nz = np.maximum(n[..., 2], np.float32(1e-3))
    gx = -n[..., 0] / nz
    gy = (-float(y_sign)) * n[..., 1] / nz
    if gx.shape[0] < 3 or gx.shape[1] < 3:
        return float("nan")
    # y up the image: d/dy = -d/drow
    dgx_dy = (gx[:-2, 1:-1] - gx[2:, 1:-1]) * 0.5
    dgy_dx = (gy[1:-1, 2:] - gy[1:-1, :-2]) * 0.5
    dgx_dx = (gx[1:-1, 2:] - gx[1:-1, :-2]) * 0.5
    dgy_dy = (gy[:-2, 1:-1] - gy[2:, 1:-1]) * 0.5
    curl = float(np.mean(np.abs(dgx_dy - dgy_dx), dtype=np.float64))
    scale = float(
        np.mean(np.abs(dgx_dx), dtype=np.float64)
        + np.mean(np.abs(dgy_dy), dtype=np.float64)
        + np.mean(np.abs(dgx_dy), dtype=np.float64)
        + np.mean(np.abs(dgy_dx), dtype=np.float64)
    )
    if not scale > 0 or not math.isfinite(scale):
        return float("nan")
    return curl / scale


@dataclass(frozen=True)
class ConventionEstimate:
    """Which sign of green makes a normal map integrable.

    Attributes
    ----------
    convention : str or None
        ``"opengl"``, ``"directx"``, or None when the data cannot tell (a flat
        map, or a height with no mixed derivative, e.g. stripes along x or y).
    curl : dict of str to float
        :func:`curl_energy` for each convention.
    ratio : float
        ``curl[other] / curl[detected]`` (>= 1); NaN when undetermined.
    """

    convention: str | None
    curl: dict
    ratio: float


def detect_normal_convention(encoded: np.ndarray, *, margin: float = 1.25) -> ConventionEstimate:
    """The normal-map convention detected from the data (:func:`curl_energy`).

    The convention whose curl energy is smaller by at least the factor
    ``margin`` wins; otherwise the result is undetermined (None).
    Measured on the ambientCG NormalGL/NormalDX pairs (1K JPEG): the right
    sign has 0.38-0.42 of the wrong sign's curl; on cc0textures Metal08
    (DirectX) 0.58.
    """
    curls = {name: curl_energy(encoded, y_sign=s) for name, s in NORMAL_MAP_CONVENTIONS.items()}
    gl, dx = curls["opengl"], curls["directx"]
    if not (math.isfinite(gl) and math.isfinite(dx)):
        return ConventionEstimate(None, curls, float("nan"))
    lo, hi = sorted((gl, dx))
    if hi <= margin * lo or hi < 1e-6:
        return ConventionEstimate(None, curls, float("nan"))
    best = "opengl" if gl < dx else "directx"
    return ConventionEstimate(best, curls, hi / lo if lo > 0 else float("inf"))


def rule_normal_convention(
    encoded: np.ndarray,
    *,
    expected: str = DEFAULT_CONVENTION,
    threshold: float | None = None,
    undetermined: float | None = None,
) -> RuleResult:
    """``normal.convention``: the green channel follows the expected convention.

    Parameters
    ----------
    encoded : ndarray, shape ``(H, W, >=3)``, float in ``[0, 1]`` (data)
    expected : {"opengl", "directx"}
    threshold : float
        Fail when ``figure = curl(expected) / curl(other)`` is above this (1.25).
    undetermined : float
        Between this (0.8) and ``threshold`` the data cannot tell: a warning.

    Notes
    -----
    The figure is below 1 when the expected sign of y gives the more
    integrable slope field (see :func:`curl_energy`).
    """
    if expected not in NORMAL_MAP_CONVENTIONS:
        raise ValueError(f"unknown normal-map convention {expected!r}")
    t = DEFAULT_THRESHOLDS["normal.convention"] if threshold is None else float(threshold)
    u = (
        DEFAULT_THRESHOLDS["normal.convention.undetermined"]
        if undetermined is None
        else float(undetermined)
    )
    other = "directx" if expected == "opengl" else "opengl"
    ce = curl_energy(encoded, y_sign=NORMAL_MAP_CONVENTIONS[expected])
    co = curl_energy(encoded, y_sign=NORMAL_MAP_CONVENTIONS[other])
    if not (math.isfinite(ce) and math.isfinite(co)) or (ce < 1e-6 and co < 1e-6):
        return _result(
            "normal.convention",
            True,
            float("nan"),
            t,
            f"flat map: the convention cannot be told (expected {expected})",
            severity="warning",
        )
    fig = ce / co if co > 0 else float("inf")
    if fig > t:
        return _result(
            "normal.convention",
            False,
            fig,
            t,
            f"looks {other}, expected {expected}: curl ratio {fig:.3g} > {t:g} "
            "(flip the green channel)",
        )
    if fig > u:
        return _result(
            "normal.convention",
            False,
            fig,
            t,
            f"undetermined: curl ratio {fig:.3g} between {u:g} and {t:g} "
            f"(expected {expected}; no mixed slopes to tell by)",
            severity="warning",
        )
    return _result(
        "normal.convention", True, fig, t, f"{expected} as expected: curl ratio {fig:.3g} <= {u:g}"
    )


def rule_normal_no_colour_tag(tags) -> RuleResult:
    """``normal.colour_tag``: the file carries no colour tag a loader would decode by.

    Parameters
    ----------
    tags : sequence of str
        The colour tags found (e.g. ``["sRGB", "gAMA"]`` for a PNG); empty when none.
    """
    tags = list(tags)
    ok = not tags
    return _result(
        "normal.colour_tag",
        ok,
        len(tags),
        0,
        "no colour tag"
        if ok
        else f"colour tag(s) {', '.join(tags)}: an engine may sRGB-decode this normal "
        "map; write it as data (envtool bake-normals does)",
    )


def normal_map_rules(
    encoded: np.ndarray,
    *,
    bits: int = 8,
    colour_tags=(),
    expected: str = DEFAULT_CONVENTION,
    sizes=None,
    max_size=None,
    power_of_two: bool = False,
    thresholds: dict | None = None,
    skip=(),
) -> list[RuleResult]:
    """All normal-map rules on one map ``(H, W, >=3)`` (data in ``[0, 1]``)."""
    x = np.asarray(encoded)
    out = []
    size = max(x.shape[:2])
    if power_of_two and "normal.power_of_two" not in skip:
        h, w = (int(v) for v in x.shape[:2])
        ok = _is_power_of_two(h) and _is_power_of_two(w)
        bad_edge = w if not _is_power_of_two(w) else h
        out.append(
            _result(
                "normal.power_of_two",
                ok,
                w if ok else bad_edge,
                0,
                f"{w} x {h} is {'' if ok else 'not '}a power of two on both edges",
            )
        )
    if (sizes or max_size is not None) and "normal.size" not in skip:
        out.append(rule_allowed_size("normal", size, sizes=sizes, max_size=max_size))
    if "normal.length" not in skip:
        out.append(
            rule_normal_length(x, bits=bits, threshold=_threshold(thresholds, "normal.length"))
        )
    if "normal.z" not in skip:
        out.append(rule_normal_z(x, bits=bits, threshold=_threshold(thresholds, "normal.z")))
    if "normal.convention" not in skip:
        out.append(
            rule_normal_convention(
                x,
                expected=expected,
                threshold=_threshold(thresholds, "normal.convention"),
                undetermined=_threshold(thresholds, "normal.convention.undetermined"),
            )
        )
    if "normal.colour_tag" not in skip:
        out.append(rule_normal_no_colour_tag(colour_tags))
    return out


# --------------------------------------------------------------------------- meshes


def rule_tangent_present(tangents) -> RuleResult:
    """``mesh.tangent_present``: the mesh has a TANGENT attribute."""
    ok = tangents is not None
    return _result(
        "mesh.tangent_present",
        ok,
        1 if ok else 0,
        1,
        "TANGENT present"
        if ok
        else "no TANGENT attribute: compute MikkTSpace tangents (envtool tangents)",
    )


def rule_tangent_unit(tangents: np.ndarray, *, threshold: float | None = None) -> RuleResult:
    """``mesh.tangent_unit``: ``max | |T.xyz| - 1 | <= threshold`` (1e-3).

    Parameters
    ----------
    tangents : ndarray, shape ``(V, 4)``, float
    """
    t = DEFAULT_THRESHOLDS["mesh.tangent_unit"] if threshold is None else float(threshold)
    length = np.linalg.norm(np.asarray(tangents, dtype=np.float64)[:, :3], axis=1)
    dev = np.abs(length - 1.0)
    fig = float(np.max(dev)) if dev.size else 0.0
    fig = fig if np.all(np.isfinite(dev)) else float("inf")
    ok = fig <= t
    bad = int(np.count_nonzero(~(dev <= t)))
    return _result(
        "mesh.tangent_unit",
        ok,
        fig,
        t,
        f"max | |T| - 1 | = {fig:.3g} {'<=' if ok else '>'} {t:g}"
        + ("" if ok else f" ({bad} of {len(dev)} vertices)"),
    )


def rule_tangent_orthogonal(
    tangents: np.ndarray, normals: np.ndarray, *, threshold: float | None = None
) -> RuleResult:
    """``mesh.tangent_orthogonal``: ``max |T . N| <= threshold`` (0.01, 0.6 deg) on unit vectors.

    Parameters
    ----------
    tangents : ndarray, shape ``(V, 4)``; normals : ndarray, shape ``(V, 3)``
    """
    t = DEFAULT_THRESHOLDS["mesh.tangent_orthogonal"] if threshold is None else float(threshold)
    tv = unit_vectors(np.asarray(tangents, dtype=np.float64)[:, :3])
    nv = unit_vectors(np.asarray(normals, dtype=np.float64))
    dots = np.abs(np.einsum("ij,ij->i", tv, nv))
    fig = float(np.max(dots)) if dots.size else 0.0
    ok = fig <= t
    bad = int(np.count_nonzero(~(dots <= t)))
    return _result(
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


def rule_tangent_w(tangents: np.ndarray, *, threshold: float | None = None) -> RuleResult:
    """``mesh.tangent_w``: the handedness ``w`` is +1 or -1 (``max | |w| - 1 | <= 1e-3``)."""
    t = DEFAULT_THRESHOLDS["mesh.tangent_w"] if threshold is None else float(threshold)
    w = np.asarray(tangents, dtype=np.float64)[:, 3]
    dev = np.abs(np.abs(w) - 1.0)
    fig = float(np.max(dev)) if dev.size else 0.0
    fig = fig if np.all(np.isfinite(dev)) else float("inf")
    ok = fig <= t
    return _result(
        "mesh.tangent_w", ok, fig, t, f"max | |w| - 1 | = {fig:.3g} {'<=' if ok else '>'} {t:g}"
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
    return _result(
        "mesh.tangent_w_per_triangle",
        ok,
        mixed,
        0,
        f"{mixed} of {len(f)} triangles mix w = +1 and -1"
        + ("" if ok else ": split the vertices on the mirror seam"),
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

    t = DEFAULT_THRESHOLDS["mesh.tangent_mikktspace"] if threshold is None else float(threshold)
    a = (
        DEFAULT_THRESHOLDS["mesh.tangent_mikktspace.angle_deg"]
        if angle_deg is None
        else float(angle_deg)
    )
    f = np.asarray(faces, dtype=np.int64)
    if f.size == 0:
        return _result("mesh.tangent_mikktspace", True, 0.0, t, "no triangles")
    ref = vertex_tangents(positions, normals, uvs, f).tangents
    stored = np.asarray(tangents, dtype=np.float64)[f.reshape(-1)]
    cosang = np.einsum("ij,ij->i", unit_vectors(stored[:, :3]), unit_vectors(ref[:, :3]))
    with np.errstate(invalid="ignore"):
        bad = ~(cosang >= math.cos(math.radians(a))) | (np.sign(stored[:, 3]) != ref[:, 3])
    frac = float(np.count_nonzero(bad)) / len(bad)
    ok = frac <= t
    return _result(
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
            rule_tangent_unit(tangents, threshold=_threshold(thresholds, "mesh.tangent_unit"))
        )
    if normals is not None and "mesh.tangent_orthogonal" not in skip:
        out.append(
            rule_tangent_orthogonal(
                tangents, normals, threshold=_threshold(thresholds, "mesh.tangent_orthogonal")
            )
        )
    if "mesh.tangent_w" not in skip:
        out.append(rule_tangent_w(tangents, threshold=_threshold(thresholds, "mesh.tangent_w")))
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
                threshold=_threshold(thresholds, "mesh.tangent_mikktspace"),
                angle_deg=_threshold(thresholds, "mesh.tangent_mikktspace.angle_deg"),
            )
        )
    return out
