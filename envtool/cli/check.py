"""``envtool check``: is an asset fit to ship?

Today it checks cube maps (the seam check of :mod:`envtool.core.seams`); the
rules are looked up per asset kind in :data:`RULES`, so other kinds (normal
maps, meshes) slot in beside ``cube`` without touching the command.

Exit codes: 0 the check passed, 1 it failed (or the input is unusable),
2 usage error.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import click

from ..errors import UsageError

LAYOUT_CHOICES = ("auto", "faces", "hcross", "vcross", "hstrip", "vstrip")
COLORSPACE_CHOICES = ("auto", "srgb", "linear", "data")


def _choice(option: str, value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise UsageError(f"unknown {option} value {value!r}; use one of {', '.join(choices)}")
    return value


def _threshold(option: str, value: str | None) -> float | None:
    # Parsed here, not by click, so that a bad value is one line on stderr.
    if value is None:
        return None
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if not (0 < number < float("inf")):
        raise UsageError(f"{option} must be a finite positive number, got {value!r}")
    return number


@dataclass
class CheckResult:
    """What one rule set found: ``passed``, a JSON-ready ``report`` and text lines."""

    kind: str
    passed: bool
    report: dict
    lines: list[str] = field(default_factory=list)
    problem: str = ""


def asset_kind(path: str, options: dict) -> str:
    """Which rule set applies to ``path`` (only cube maps so far)."""
    return "cube"


def check_cube(path: str, options: dict) -> CheckResult:
    """Read a cube map (folder, ``{face}`` template, cross or strip) and check its seams."""
    from ..core.seams import check_cube_seams
    from ..io.cubes import read_cube

    layout = options.get("layout")
    cube = read_cube(
        path,
        colorspace=options.get("colorspace", "auto"),
        layout=None if layout in (None, "auto") else layout,
    )
    kwargs = {"alpha_channel": cube.alpha_channel}
    for name in ("threshold", "corner_threshold"):
        if options.get(name) is not None:
            kwargs[name] = options[name]
    seam = check_cube_seams(cube.faces, **kwargs)
    report = {
        "path": path,
        "kind": "cube",
        "layout": cube.layout,
        "files": [str(p) for p in cube.paths],
        "size": cube.size,
        "channels": int(cube.faces.shape[3]),
        "bits": cube.bits,
        "is_float": cube.is_float,
        **seam.as_dict(),
    }
    depth = f"{cube.bits}-bit {'float' if cube.is_float else 'integer'}"
    lines = [
        f"cube: {path} ({cube.layout}, {cube.size}x{cube.size} faces, {depth})",
        f"{'edge':<22} {'cross':>8} {'inner':>8} {'score':>7}  result",
    ]
    for r in seam.edges:
        lines.append(
            f"{r.edge.name:<22} {r.cross:8.4f} {r.inner:8.4f} {r.score:7.2f}  "
            f"{'ok' if r.passed else 'FAIL'}"
        )
    worst_corner = max(seam.corners, key=lambda c: c.score)
    bad_corners = [c for c in seam.corners if not c.passed]
    lines.append(
        f"corners: worst {worst_corner.corner.name} score {worst_corner.score:.2f} "
        f"(threshold {seam.corner_threshold:g}), "
        + (f"{len(bad_corners)} failed" if bad_corners else "all ok")
    )
    worst = seam.worst_edge
    verdict = "passed" if seam.passed else "FAILED"
    lines.append(
        f"seam check: {verdict} (worst edge {worst.edge.name} score {worst.score:.2f}, "
        f"threshold {seam.threshold:g})"
    )
    problem = ""
    if not seam.passed:
        faces = ", ".join(seam.failed_faces) or "(corners only)"
        problem = (
            f"seam check failed beside faces {faces}: a face may be rotated, mirrored or "
            "swapped; see the per-edge table"
        )
    return CheckResult("cube", seam.passed, report, lines, problem)


#: asset kind -> the function that checks it: ``(path, options) -> CheckResult``
RULES: dict[str, Callable[[str, dict], CheckResult]] = {"cube": check_cube}


@click.command("check")
@click.argument("path", type=click.Path(path_type=str))
@click.option(
    "--layout",
    default="auto",
    show_default=True,
    metavar="[" + "|".join(LAYOUT_CHOICES) + "]",
    help="How the cube is stored: six face files, or one cross/strip image "
    "(auto: by the path and the aspect ratio).",
)
@click.option(
    "--threshold",
    default=None,
    metavar="X",
    help="Largest seam ratio an edge may have and pass (default 1.9; see docs/check.md).",
)
@click.option(
    "--corner-threshold",
    default=None,
    metavar="Y",
    help="Largest seam ratio a corner may have and pass (default 4.0).",
)
@click.option(
    "--colorspace",
    default="auto",
    show_default=True,
    metavar="[" + "|".join(COLORSPACE_CHOICES) + "]",
    help="How to read 8/16-bit files (auto: sRGB colour).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the report as one JSON object.")
def check(path, layout, threshold, corner_threshold, colorspace, as_json):
    """Check an asset; today: the seams of a cube map.

    PATH is a folder with six face files (px nx py ny pz nz or posx ... negz),
    a path template with {face} (sky/{face}.exr), or a cross or strip image
    (hcross 4:3, vcross 3:4, hstrip 6:1, vstrip 1:6).

    For each of the 12 cube edges the jump across the edge is compared with
    the variation inside the two faces beside it (the seam ratio); a rotated,
    mirrored or swapped face makes it large. Exit codes: 0 passed, 1 failed or
    unusable input, 2 usage error.
    """
    layout = _choice("--layout", layout, LAYOUT_CHOICES)
    colorspace = _choice("--colorspace", colorspace, COLORSPACE_CHOICES)
    threshold = _threshold("--threshold", threshold)
    corner_threshold = _threshold("--corner-threshold", corner_threshold)
    if "{face}" not in path and not os.path.exists(path):
        raise UsageError(f"{path}: no such file or folder")
    options = {
        "layout": layout,
        "threshold": threshold,
        "corner_threshold": corner_threshold,
        "colorspace": colorspace,
    }
    kind = asset_kind(path, options)
    result = RULES[kind](path, options)
    if as_json:
        click.echo(json.dumps(result.report, indent=2))
    else:
        for line in result.lines:
            click.echo(line)
    if not result.passed:
        click.echo(f"envtool: check failed: {path}: {result.problem}", err=True)
        raise SystemExit(1)
