"""``envtool check`` below the CLI: :func:`check` is what the command and ``envtool.check`` run.

One pipeline for every input: a cube folder, a ``{face}`` template, a cross,
a file, a folder of a hundred assets or a glob. Discovery
(:mod:`envtool.io.discovery`, cube face sets by :func:`envtool.io.cube_faces.find_face_sets`),
configuration (:mod:`envtool.io.check_config`), one task per asset run by
:func:`envtool.batch.run_tasks` (serially, in processes or on Dask) through
:func:`envtool.pipelines.check_assets.check_asset`, and one report,
:class:`~envtool.pipelines.check_report.CheckReport`, whose ``as_dict()`` is
what ``--json`` prints.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence

from envtool.errors import ParameterError
from envtool.pipelines.check_report import AssetReport, CheckReport

__all__ = ["check", "CheckReport", "AssetReport", "LAYOUTS", "COLORSPACES"]

LAYOUTS = ("auto", "faces", "hcross", "vcross", "hstrip", "vstrip")
COLORSPACES = ("auto", "srgb", "linear", "data")

#: the readers and rules :func:`envtool.pipelines.check_assets.check_asset` uses:
#: imported before the workers are forked (or by their fork server), once
WORKER_MODULES = (
    "envtool.pipelines.check_assets",
    "envtool.io.images",
    "envtool.io.cubes",
    "envtool.io.headers",
    "envtool.io.meshes",
    "envtool.io.gltf.flatten",
    "envtool.core.check.kinds",
    "envtool.core.check.latlong",
    "envtool.core.check.normals",
    "envtool.core.check.cube",
    "envtool.core.check.meshes",
    "OpenImageIO",
)


def _choice(option: str, value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ParameterError(f"unknown {option} value {value!r}; use one of {', '.join(choices)}")
    return value


def _positive(option: str, value) -> float | None:
    if value is None:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if not (0 < number < math.inf):
        raise ParameterError(f"{option} must be a finite positive number, got {value!r}")
    return number


def check(
    paths: Sequence[str | os.PathLike] | str | os.PathLike,
    *,
    config: str | os.PathLike | None = None,
    use_config: bool = True,
    threshold: float | None = None,
    corner_threshold: float | None = None,
    normal_convention: str | None = None,
    layout: str = "auto",
    colorspace: str = "auto",
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    junit: str | os.PathLike | None = None,
    progress: bool = False,
) -> CheckReport:
    """Check assets (cube maps, lat-long maps, normal maps, meshes) for shipping.

    Parameters
    ----------
    paths : path or sequence of paths
        Files, folders (searched recursively), globs (``textures/**/*.png``) or
        cubes: a folder of face files, a ``{face}`` template, a cross or strip.
    config : path, optional, keyword-only
        A configuration file (default: ``envtool.toml`` or a ``pyproject.toml``
        with ``[tool.envtool.check]``, found from the current folder upward).
    use_config : bool, keyword-only
        False ignores configuration files.
    threshold, corner_threshold : float, optional, keyword-only
        Seam thresholds of ``cube.seams`` (default 1.9 and 4.0; docs/check.md).
    normal_convention : {"opengl", "directx"}, optional, keyword-only
        Expected green channel of normal maps (default: the configuration's,
        else ``"opengl"``, the convention of glTF 2.0 and MikkTSpace).
    layout : {"auto", "faces", "hcross", "vcross", "hstrip", "vstrip"}, keyword-only
        How one cube PATH is stored (only with a single path).
    colorspace : {"auto", "srgb", "linear", "data"}, keyword-only
        How to decode the 8/16-bit files of one cube PATH (only with a single path).
    jobs, executor, scheduler : keyword-only
        As :func:`envtool.batch.run_tasks`: ``jobs`` local processes (never more
        than the assets or the CPU cores), or Dask.
    junit : path, optional, keyword-only
        Also write a JUnit XML report there (refused when it is a checked file).
    progress : bool, keyword-only
        Draw a progress bar on stderr (when it is a terminal).

    Returns
    -------
    CheckReport
        ``passed``, ``summary`` and one :class:`AssetReport` per asset;
        ``as_dict()`` is what ``envtool check --json`` prints.

    Raises
    ------
    ParameterError
        A path that does not exist, an unknown option value, a bad configuration
        file (named), a ``--junit`` path that is a checked asset or cannot be written.

    References
    ----------
    Mikkelsen, M. (2008). *Simulation of wrinkled surfaces revisited* (MikkTSpace).
    The Khronos Group (2017). *glTF 2.0 Specification*, section 3.7.2.1 (TANGENT).

    Examples
    --------
    >>> report = envtool.check(["assets/"])              # doctest: +SKIP
    >>> report.passed, report.summary["failed"]          # doctest: +SKIP
    """
    from envtool.batch import Progress, run_tasks, start_workers
    from envtool.io.check_config import find_config, load_config
    from envtool.io.discovery import find_assets
    from envtool.pipelines.check_assets import check_asset

    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = [os.fspath(p) for p in paths]
    if not paths:
        raise ParameterError("no PATH to check was given")
    layout = _choice("--layout", layout, LAYOUTS)
    colorspace = _choice("--colorspace", colorspace, COLORSPACES)
    threshold = _positive("--threshold", threshold)
    corner_threshold = _positive("--corner-threshold", corner_threshold)
    if normal_convention is not None:
        normal_convention = _choice("--normal-convention", normal_convention, ("opengl", "directx"))
    single_cube = layout != "auto" or colorspace != "auto"
    if single_cube:
        if len(paths) != 1:
            option = "--layout" if layout != "auto" else "--colorspace"
            raise ParameterError(
                f"{option} applies to one cube PATH only; configure kinds per path "
                "pattern in the configuration instead"
            )
        spec = paths[0]
        is_faces = "{face}" in spec or os.path.isdir(spec)
        if layout not in ("auto", "faces") and is_faces:
            what = "{face} template" if "{face}" in spec else "folder"
            raise ParameterError(
                f"{spec}: --layout {layout} names a single image, but this is a {what}"
            )
    # where the workers need a fork server, it imports the rules while this
    # process finds the assets (a process with one thread forks them later)
    start_workers(jobs, executor=executor, scheduler=scheduler, preload=WORKER_MODULES)
    if junit is not None:
        from envtool.io.atomic import check_writable

        check_writable(junit, error_class=ParameterError)
    if config is not None and not os.path.isfile(config):
        raise ParameterError(f"--config {os.fspath(config)}: no such file")
    configuration = load_config(None if not use_config else (config or find_config()))
    if single_cube and not os.path.exists(paths[0]) and "{face}" not in paths[0]:
        raise ParameterError(f"{paths[0]}: no such file or folder")
    if single_cube:
        from envtool.io.discovery import CheckTask

        absolute = os.path.abspath(paths[0])
        tasks = [CheckTask(absolute, paths[0], "cube", configuration.settings_for(absolute)[1])]
    else:
        tasks = find_assets(paths, configuration)
    overrides = {}
    if threshold is not None:
        overrides["cube.seams"] = threshold
    if corner_threshold is not None:
        overrides["cube.seams.corner"] = corner_threshold
    if overrides or normal_convention or single_cube:
        changed = []
        for t in tasks:
            settings = dict(t.settings)
            settings["thresholds"] = {**settings.get("thresholds", {}), **overrides}
            if normal_convention:
                settings["normal_convention"] = normal_convention
            if single_cube:
                settings["layout"], settings["colorspace"] = layout, colorspace
            changed.append(dataclasses.replace(t, settings=settings))
        tasks = changed
    if junit is not None and not _is_envtool_junit(junit):
        from envtool.io.atomic import refuse_overwriting_inputs

        # every file found, skipped ones too (a LICENSE is not to be replaced
        # either); a previous report of envtool check may be replaced
        refuse_overwriting_inputs([junit], _input_files(tasks))
    bar = Progress(len(tasks), enabled=None if progress else False)
    try:
        reports = run_tasks(
            check_asset,
            tasks,
            jobs=jobs,
            executor=executor,
            scheduler=scheduler,
            progress=bar,
            cost=_cost,
            preload=WORKER_MODULES,
        )
    finally:
        bar.close()
    report = CheckReport(tuple(reports))
    if junit is not None:
        report.write_junit(junit)
    return report


def _cost(task) -> int:
    # bytes to read, as a measure of the work (skipped and broken tasks cost nothing):
    # the biggest assets start first, so that none is left for the end
    if task.skip_reason or task.problem:
        return 0
    if "{face}" in task.path or os.path.isdir(task.path):
        return 6 * _size(next(iter(_input_files([task])), ""))
    return _size(task.path)


def _size(path: str) -> int:
    try:
        return os.stat(path).st_size
    except OSError:
        return 0


def _input_files(tasks) -> list[str]:
    # every file a check reads: the face files of a cube, the file itself otherwise
    from envtool.io.cubes import cube_face_paths

    files = []
    for t in tasks:
        if os.path.isdir(t.path) or "{face}" in t.path:
            try:
                files.extend(cube_face_paths(t.path))
            except ValueError:
                pass
        else:
            files.append(t.path)
    return files


def _is_envtool_junit(path) -> bool:
    # a JUnit report this command wrote before (what a re-run in CI replaces)
    try:
        with open(path, "rb") as f:
            head = f.read(200)
    except OSError:
        return False
    return head.startswith(
        b'<?xml version="1.0" encoding="UTF-8"?>\n<testsuites name="envtool check"'
    )
