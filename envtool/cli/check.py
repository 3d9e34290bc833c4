"""``envtool check``: is an asset fit to ship?

One cube PATH gets the detailed seam report of :mod:`envtool.core.cube.seams`
(:func:`check_cube`, as the command first did). Several paths, folders, globs
or any other asset go through :mod:`envtool.io.assets` (finding, kinds,
configuration), :mod:`envtool.core.check.rules` (the rules per kind),
:mod:`envtool.batch` (serial, ``--jobs N`` processes or Dask) and
:mod:`envtool.cli.report` (table, ``--json``, ``--junit``).

Exit codes: 0 the check passed, 1 it failed (or the input is unusable),
2 usage error.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import click

from envtool.errors import ParameterError

LAYOUT_CHOICES = ("auto", "faces", "hcross", "vcross", "hstrip", "vstrip")
COLORSPACE_CHOICES = ("auto", "srgb", "linear", "data")


def _choice(option: str, value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ParameterError(f"unknown {option} value {value!r}; use one of {', '.join(choices)}")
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
        raise ParameterError(f"{option} must be a finite positive number, got {value!r}")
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
    from envtool.core.cube.seams import MIN_CONCLUSIVE_SIZE, check_cube_seams
    from envtool.io.cubes import read_cube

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
    # the other cube rules (envtool.core.check.rules), with the configuration's settings
    from envtool.core.check.rules import cube_rules

    settings = options.get("settings") or {}
    skip = {"cube.seams", "cube.finite", *settings.get("skip_rules", ())}
    others = cube_rules(
        cube.faces,
        alpha_channel=cube.alpha_channel,
        power_of_two=bool(settings.get("power_of_two")),
        sizes=settings.get("sizes"),
        max_size=settings.get("max_size"),
        skip=skip,
    )
    report["rules"] = [r.as_dict() for r in others]
    for r in others:
        mark = "ok" if r.passed else ("FAIL" if r.severity == "error" else "warn")
        lines.append(f"{r.rule}: {mark} ({r.message})")
    failed_rules = [r for r in others if not r.passed and r.severity == "error"]
    passed = seam.passed and not failed_rules
    report["passed"] = passed
    worst = seam.worst_edge
    verdict = (
        "FAILED"
        if not seam.passed
        else "passed"
        if seam.conclusive
        else (f"not judged (faces under {MIN_CONCLUSIVE_SIZE} texels are measured, not failed)")
    )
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
    if failed_rules:
        problem = "; ".join(
            filter(None, [problem, *(f"{r.rule}: {r.message}" for r in failed_rules)])
        )
    return CheckResult("cube", passed, report, lines, problem)


#: asset kind -> the function that checks it: ``(path, options) -> CheckResult``
RULES: dict[str, Callable[[str, dict], CheckResult]] = {"cube": check_cube}


def _is_single_cube(path: str, layout: str) -> bool:
    """Whether one PATH is a cube spec, checked with the detailed per-edge report."""
    if "{face}" in path or layout != "auto":
        return True
    if os.path.isdir(path):
        from envtool.core.conventions import FACE_TOKEN_ALIASES
        from envtool.io.cubes import IMAGE_EXTENSIONS

        for entry in os.listdir(path):
            stem, ext = os.path.splitext(entry)
            if ext.lower() in IMAGE_EXTENSIONS and stem.lower() in FACE_TOKEN_ALIASES:
                return True
        return False
    from envtool.core.cube.layouts import layout_from_shape

    shape = _image_shape(path)
    return shape is not None and layout_from_shape(*shape) is not None


def _image_shape(path: str):
    # (height, width) from the file header, or None if it is no readable image.
    from envtool.io.cubes import IMAGE_EXTENSIONS

    if os.path.splitext(path)[1].lower() not in IMAGE_EXTENSIONS or not os.path.isfile(path):
        return None
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(path)
    if inp is None:
        oiio.geterror()
        return None
    try:
        spec = inp.spec()
        return spec.height, spec.width
    finally:
        inp.close()


def _jobs(value: str) -> int:
    try:
        jobs = int(value)
    except (TypeError, ValueError):
        jobs = 0
    if jobs < 1:
        raise ParameterError(f"--jobs must be a whole number >= 1, got {value!r}")
    return jobs


@click.command("check")
@click.argument("paths", metavar="PATH...", nargs=-1, required=True, type=click.Path(path_type=str))
@click.option(
    "--layout",
    default="auto",
    show_default=True,
    metavar="[" + "|".join(LAYOUT_CHOICES) + "]",
    help="How a single cube PATH is stored: six face files, or one cross/strip image "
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
    help="How to read the 8/16-bit files of a single cube PATH (auto: sRGB colour).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the report as one JSON object.")
@click.option(
    "--junit",
    "junit_path",
    default=None,
    metavar="FILE",
    help="Also write a JUnit XML report (one test case per asset and rule).",
)
@click.option(
    "-j",
    "--jobs",
    default="1",
    metavar="N",
    help="Check assets in N parallel processes (or N local Dask workers).",
)
@click.option(
    "--executor",
    default="local",
    show_default=True,
    metavar="[local|dask]",
    help="Where tasks run: local processes, or Dask (a local cluster unless --scheduler is given).",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run on this Dask scheduler (tcp://host:8786); assets must be on storage "
    "the workers see under the same paths.",
)
@click.option(
    "--config",
    "config_path",
    default=None,
    metavar="FILE",
    help="Configuration file (default: envtool.toml or pyproject.toml "
    "[tool.envtool.check], found from the current folder upward).",
)
@click.option("--no-config", is_flag=True, help="Ignore configuration files.")
@click.option(
    "--normal-convention",
    default=None,
    metavar="[opengl|directx]",
    help="Expected normal-map convention (default: the configuration's, else opengl).",
)
@click.option("-v", "--verbose", is_flag=True, help="List every rule, not only failures.")
def check(
    paths,
    layout,
    threshold,
    corner_threshold,
    colorspace,
    as_json,
    junit_path,
    jobs,
    executor,
    scheduler,
    config_path,
    no_config,
    normal_convention,
    verbose,
):
    """Check assets: cube maps, lat-long maps, normal maps and meshes.

    PATH is a file, a folder (searched recursively), a glob ('textures/**/*.png')
    or a cube: a folder with six face files (px nx py ny pz nz or posx ...
    negz), a template with {face} (sky/{face}.exr), or a cross or strip image
    (hcross 4:3, vcross 3:4, hstrip 6:1, vstrip 1:6). Each asset's kind comes
    from the file (layout, 2:1, normal-map content, mesh extension) or from the
    configuration; files that are no asset (a glTF's .bin, licence texts) are
    skipped. Rules, figures and thresholds: docs/check-ci.md.

    One cube PATH prints the per-edge seam table (as before); anything else a
    table with one line per asset and one per failed rule.

    Exit codes: 0 everything passed, 1 anything failed (or an input is
    unusable), 2 usage error.
    """
    layout = _choice("--layout", layout, LAYOUT_CHOICES)
    colorspace = _choice("--colorspace", colorspace, COLORSPACE_CHOICES)
    threshold = _threshold("--threshold", threshold)
    corner_threshold = _threshold("--corner-threshold", corner_threshold)
    jobs = _jobs(jobs)
    executor = _choice("--executor", executor, ("local", "dask"))
    if normal_convention is not None:
        normal_convention = _choice("--normal-convention", normal_convention, ("opengl", "directx"))
    for path in paths:
        if "{face}" not in path and not os.path.exists(path) and not any(c in path for c in "*?["):
            raise ParameterError(f"{path}: no such file or folder")
    batch_options = junit_path or jobs > 1 or executor != "local" or scheduler
    if len(paths) == 1 and not batch_options and _is_single_cube(paths[0], layout):
        _check_single_cube(
            paths[0],
            layout,
            threshold,
            corner_threshold,
            colorspace,
            as_json,
            config_path,
            no_config,
        )
        return
    if layout != "auto" or colorspace != "auto":
        option = "--layout" if layout != "auto" else "--colorspace"
        raise ParameterError(
            f"{option} applies to one cube PATH only; configure kinds per path "
            "pattern in the configuration instead"
        )
    _check_many(
        paths,
        threshold,
        corner_threshold,
        as_json,
        junit_path,
        jobs,
        executor,
        scheduler,
        config_path,
        no_config,
        normal_convention,
        verbose,
    )


def _check_single_cube(
    path,
    layout,
    threshold,
    corner_threshold,
    colorspace,
    as_json,
    config_path=None,
    no_config=False,
):
    from envtool.io.assets import find_config, load_config

    if config_path is not None and not os.path.isfile(config_path):
        raise ParameterError(f"--config {config_path}: no such file")
    config = load_config(None if no_config else (config_path or find_config()))
    settings = config.settings_for(os.path.abspath(path))[1]
    if threshold is None and "cube.seams" in settings["thresholds"]:
        threshold = float(settings["thresholds"]["cube.seams"])
    if corner_threshold is None and "cube.seams.corner" in settings["thresholds"]:
        corner_threshold = float(settings["thresholds"]["cube.seams.corner"])
    options = {
        "settings": settings,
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


def _check_many(
    paths,
    threshold,
    corner_threshold,
    as_json,
    junit_path,
    jobs,
    executor,
    scheduler,
    config_path,
    no_config,
    normal_convention,
    verbose,
):
    from envtool.batch import Progress, run_tasks
    from envtool.cli import report
    from envtool.errors import EnvtoolError
    from envtool.io.assets import CheckTask, check_asset, find_assets, find_config, load_config

    if config_path is not None and not os.path.isfile(config_path):
        raise ParameterError(f"--config {config_path}: no such file")
    config = load_config(None if no_config else (config_path or find_config()))
    tasks = find_assets(paths, config)
    overrides = {}
    if threshold is not None:
        overrides["cube.seams"] = threshold
    if corner_threshold is not None:
        overrides["cube.seams.corner"] = corner_threshold
    if overrides or normal_convention:
        changed = []
        for t in tasks:
            settings = dict(t.settings)
            settings["thresholds"] = {**settings.get("thresholds", {}), **overrides}
            if normal_convention:
                settings["normal_convention"] = normal_convention
            changed.append(CheckTask(t.path, t.display, t.kind, settings, t.skip_reason))
        tasks = changed
    progress = Progress(len(tasks))
    try:
        reports = run_tasks(
            check_asset, tasks, jobs=jobs, executor=executor, scheduler=scheduler, progress=progress
        )
    finally:
        progress.close()
    checked = [r for r in reports if r.status != "skipped"]
    if len(paths) == 1 and len(reports) == 1 and reports[0].status == "error":
        # one unusable input file: an input error, one line on stderr
        raise EnvtoolError(reports[0].message, path=reports[0].path)
    if junit_path:
        report.write_junit(junit_path, reports)
    click.echo(
        report.format_json(reports) if as_json else report.format_table(reports, verbose=verbose)
    )
    s = report.summary(reports)
    if not checked:
        click.echo(
            "envtool: warning: no asset to check was found (everything was skipped)", err=True
        )
    if not s["ok"]:
        bad = [r.path for r in reports if r.status in ("failed", "error")]
        names = ", ".join(bad[:3]) + (f" and {len(bad) - 3} more" if len(bad) > 3 else "")
        click.echo(
            f"envtool: check failed: {len(bad)} of {len(reports)} asset(s): {names}", err=True
        )
        raise SystemExit(1)
