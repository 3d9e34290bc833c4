"""``convert``: lat-long, sphere and angular maps to cube maps, and back.

:func:`convert` is what ``envtool convert`` runs and what ``envtool.convert``
is: decide the projections and the size, refuse what cannot work (before any
pixel is read where it can), read, fix or refuse non-finite pixels, resample
(:mod:`envtool.core.cube.projections`, :mod:`envtool.core.cube.resize`), apply
the exposure and tone curve, write atomically, check the seams of what was
written, and return a :class:`ConvertReport`. See ``docs/convert.md``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from envtool.core import conventions
from envtool.errors import EnvtoolError
from envtool.pipelines import _convert_plan as plan
from envtool.pipelines._convert_plan import CUBE_LAYOUTS, SOURCES, TARGETS

__all__ = ["CUBE_LAYOUTS", "SOURCES", "TARGETS", "ConvertOptions", "ConvertReport", "convert"]

#: clipped texels above this fraction of an 8/16-bit output draw a warning
CLIP_WARNING_FRACTION = 0.001


@dataclass(frozen=True)
class ConvertOptions:
    """Everything ``convert`` needs besides the paths (picklable, for ``jobs``)."""

    source: str = "auto"
    target: str | None = None
    size: int | None = None
    filter: str = "auto"
    latlong_convention: str = conventions.DEFAULT_LATLONG_CONVENTION
    colorspace: str = "auto"
    bits: int | None = None
    float_type: str = "half"
    compression: str | None = None
    exposure: float = 0.0
    tonemap: str | None = None
    fix_nonfinite: bool = False
    check: bool = True
    mips: bool = False


@dataclass
class ConvertResult:
    """What one input became (``error`` set instead when it failed in a batch)."""

    input: str
    output: str
    inputs: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    input_format: str = ""
    source: str = ""
    target: str = ""
    width: int = 0
    height: int = 0
    channels: int = 0
    filter: str = "auto"
    filter_used: str = ""
    mip_levels: int = 1
    latlong_convention: str = ""
    exposure: float = 0.0
    tonemap: str | None = None
    clipped_fraction: float | None = None
    nonfinite_fixed: int = 0
    seconds: float = 0.0
    seam_check: dict | None = None
    input_seam_check: str | None = None
    warnings: list[str] = field(default_factory=list)
    error: str | None = None

    def as_dict(self) -> dict[str, Any]:
        if self.error is not None:
            return {"input": self.input, "output": self.output, "error": self.error}
        d = asdict(self)
        del d["error"]
        d["from"] = d.pop("source")
        d["to"] = d.pop("target")
        return d


@dataclass
class ConvertReport:
    """The report of a ``convert`` run: one entry per input, in input order.

    ``as_dict()`` is what ``envtool convert --json`` prints, for one input or a
    batch alike: ``{"results": [...], "failed": n}``. A result holds ``input``,
    ``output``, ``inputs`` and ``outputs`` (the files read and written),
    ``input_format``, ``from``, ``to``, ``width`` and ``height`` (of a face for
    a cube, else of the image), ``channels``, ``filter`` (asked) and
    ``filter_used`` (what ran; ``"area then bilinear"`` when a conversion goes
    through a cube), ``mip_levels`` (1 unless ``--mips`` into a .ktx2/.dds file),
    ``latlong_convention``, ``exposure``, ``tonemap``,
    ``clipped_fraction`` (8/16-bit outputs: texels above 1 before the tone
    curve, else null), ``nonfinite_fixed``, ``seconds``, ``seam_check``
    (``SeamReport.as_dict()`` or null), ``input_seam_check`` (a failed input
    cube's seam message, naming the likely fault, or null) and ``warnings``; a
    failed input only ``input``, ``output`` and ``error``.
    """

    results: list[ConvertResult]

    @property
    def failed(self) -> int:
        return sum(r.error is not None for r in self.results)

    def as_dict(self) -> dict[str, Any]:
        return {"results": [r.as_dict() for r in self.results], "failed": self.failed}


def convert(
    inputs: str | os.PathLike | Sequence[str | os.PathLike],
    output: str | os.PathLike,
    *,
    source: str = "auto",
    target: str | None = None,
    size: int | None = None,
    filter: str = "auto",
    latlong_convention: str = conventions.DEFAULT_LATLONG_CONVENTION,
    colorspace: str = "auto",
    bits: int | None = None,
    float_type: str = "half",
    compression: str | None = None,
    exposure: float = 0.0,
    tonemap: str | None = None,
    fix_nonfinite: bool = False,
    check: bool = True,
    mips: bool = False,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    progress: bool = False,
) -> ConvertReport:
    """Convert environment maps between lat-long, sphere, angular and cube layouts.

    The options are those of ``envtool convert`` (``--from`` is ``source``,
    ``--to`` ``target``, ``--float`` ``float_type``, ``--no-check``
    ``check=False``), with the same defaults.

    Parameters
    ----------
    inputs : path, or sequence of paths and glob patterns
        Lat-long, sphere or angular images, cross/strip images, folders of six
        faces or ``{face}`` templates.
    output : path
        The output file; ``{face}`` for six face files (without it, ``_{face}``
        goes before the extension); ``{stem}`` and ``{ext}`` (the input's name
        and extension) for several inputs. Missing folders are created.
    source : {"auto", "latlong", "sphere", "angular", "faces", "hcross", "vcross", ...}
    target : same as ``source`` without "auto", optional
        Default: faces for a panorama, latlong for a cube.
    size : int, optional
        Face size (lat-long: the height; sphere and angular: the width).
        Default: the largest power of two not above the source's angular
        resolution (a cube resized to a cube keeps its size).
    filter : {"auto", "nearest", "bilinear", "bicubic", "area"}
    latlong_convention : str
        A preset of :data:`envtool.core.conventions.LATLONG_CONVENTIONS`. A
        Z-up preset (``blender``) is refused for a cube output.
    colorspace, bits, float_type, compression
        As :func:`envtool.io.images.write_image`.
    exposure : float
        Stops: the output is multiplied by ``2 ** exposure`` (every format).
    tonemap : {"clip", "reinhard", "aces", "agx"}, optional
        For 8/16-bit outputs (:func:`envtool.core.colour.tonemap`). Without it,
        an output that clips more than 0.1% of its texels gets a warning.
    fix_nonfinite : bool
        Replace NaN/Inf pixels (:func:`envtool.core._shared.arrays.fix_nonfinite`)
        instead of refusing the input.
    check : bool
        Check the seams of a cube output (and warn about an input cube's).
    mips : bool
        For a ``.ktx2`` or ``.dds`` output (one file holding the cube, half or
        float RGBA): a full mip chain, each level the area-filtered half of the
        one above (``resize_cube``), seamless across face edges.
    jobs, executor, scheduler
        A batch's workers (:func:`envtool.batch.run_tasks`).
    progress : bool
        Draw a progress bar on stderr when it is a terminal and the job takes
        over a second.

    Returns
    -------
    ConvertReport

    Raises
    ------
    ParameterError
        A bad option (before any file is read).
    InvalidInputError, ImageIOError
        With one input, what is wrong with it or its output. With several, a
        failed input is reported in its result instead, and the rest go on.

    References
    ----------
    Greene 1986, "Environment mapping and other applications of world
    projections"; the face table of the OpenGL specification (cube map
    texture selection); cmft (Dario Manesku) and Filament's cmgen for the
    lat-long orientation of the default preset.
    """
    from envtool.batch import Progress, batch_outputs, expand_inputs, output_for, run_tasks

    options = ConvertOptions(
        source=source,
        target=target,
        size=None if size is None else size,
        filter=filter,
        latlong_convention=latlong_convention,
        colorspace=colorspace,
        bits=None if bits is None else int(bits),
        float_type=float_type,
        compression=compression,
        exposure=exposure,
        tonemap=tonemap,
        fix_nonfinite=fix_nonfinite,
        check=check,
        mips=bool(mips),
    )
    plan.check_options(
        source=source,
        target=target,
        size=size,
        filter=filter,
        latlong_convention=latlong_convention,
        exposure=exposure,
        tonemap=tonemap,
    )
    if size is not None:
        options = ConvertOptions(**{**asdict(options), "size": int(size)})
        target_guess = target or "faces"
        plan.check_memory(target_guess, int(size), 1)
    items = [inputs] if isinstance(inputs, (str, os.PathLike)) else list(inputs)
    paths = expand_inputs([os.fspath(p) for p in items])
    output = os.fspath(output)
    if len(paths) == 1:
        pairs = [(paths[0], output_for(output, paths[0]))]
    else:
        pairs = batch_outputs(paths, output)
    if len(pairs) == 1 and executor == "local" and not scheduler:
        bar = Progress(1000, label="convert", delay=1.0, enabled=None if progress else False)
        try:
            result = convert_one(pairs[0][0], pairs[0][1], options, progress=bar)
        finally:
            bar.close()
        return ConvertReport([result])
    bar = Progress(len(pairs), label="convert", delay=1.0, enabled=None if progress else False)
    tasks = [(inp, out, options) for inp, out in pairs]
    try:
        results = run_tasks(
            _convert_task, tasks, jobs=jobs, executor=executor, scheduler=scheduler, progress=bar
        )
    finally:
        bar.close()
    return ConvertReport(results)


def _convert_task(args) -> ConvertResult:
    """One batch item, in whatever process runs it; an error is kept as text."""
    input, output, options = args
    try:
        return convert_one(input, output, options)
    except EnvtoolError as exc:
        return ConvertResult(input=input, output=output, error=str(exc))


def convert_one(input: str, output: str, options: ConvertOptions, progress=None) -> ConvertResult:
    """Convert one file (or face set) to ``output``; raises for bad input, writing nothing."""
    from envtool.pipelines._convert_run import run

    started = time.perf_counter()
    result = run(input, output, options, progress)
    result.seconds = round(time.perf_counter() - started, 4)
    return result
