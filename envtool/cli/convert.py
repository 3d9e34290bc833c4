"""``envtool convert``: lat-long, sphere and angular maps to cube maps, and back.

A thin layer: decide the projections, read, refuse or fix non-finite pixels,
call ``envtool.core.cube.projections``, write atomically, check the seams of what
was written, report. See ``docs/convert.md``.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass

import click

from envtool.batch import batch_outputs, expand_inputs, run_tasks
from envtool.core import conventions
from envtool.core.cube import projections
from envtool.core.cube.seams import MIN_CONCLUSIVE_SIZE
from envtool.errors import EnvtoolError, InvalidInputError, ParameterError

CUBE_LAYOUTS = ("faces", "hcross", "vcross", "hstrip", "vstrip")
SOURCES = ("auto", "latlong", "sphere", "angular", *CUBE_LAYOUTS)
TARGETS = (*CUBE_LAYOUTS, "latlong", "sphere", "angular")
#: aspect ratio (width / height) -> projection, for --from auto
_ASPECTS = {2.0: "latlong", 4 / 3: "hcross", 3 / 4: "vcross", 6.0: "hstrip", 1 / 6: "vstrip"}


def is_face_spec(path: str) -> bool:
    """A ``{face}`` template or a folder of six face files."""
    return "{face}" in path or os.path.isdir(path)


def detect_source(path: str, shape: tuple[int, int]) -> str:
    """The input projection of a single image for ``--from auto``, by aspect ratio."""
    height, width = shape
    if height == width:
        raise ParameterError(
            f"{path}: a square image ({width}x{height}) may be a sphere map or an angular map; "
            "say which with --from sphere or --from angular"
        )
    for aspect, name in _ASPECTS.items():
        if abs(width / height - aspect) < 1e-9:
            return name
    raise InvalidInputError(
        f"aspect ratio {width}x{height} matches no projection (lat-long 2:1, cross 4:3 or 3:4, "
        "strip 6:1 or 1:6); pass --from to say what it is",
        path=path,
    )


def check_aspect(path: str, source: str, shape: tuple[int, int]) -> None:
    height, width = shape
    if source == "latlong" and width != 2 * height:
        raise InvalidInputError(
            f"a lat-long map must be 2:1 (width = 2 x height), got {width}x{height}", path=path
        )
    if source in ("sphere", "angular") and width != height:
        raise InvalidInputError(f"a {source} map must be square, got {width}x{height}", path=path)


def fix_nonfinite(pixels, path: str, fix: bool):
    """Refuse NaN/Inf pixels with a count, or replace them with 0 (``--fix-nonfinite``)."""
    import numpy as np

    # one float64 sum is finite exactly when every sample is (no float32 sum overflows it)
    if np.isfinite(pixels.sum(dtype=np.float64)):
        return pixels, 0
    bad = ~np.isfinite(pixels)
    count = int(bad.any(axis=-1).sum())
    if count == 0:
        return pixels, 0
    if not fix:
        raise InvalidInputError(
            f"{count} pixel(s) are NaN or infinite; pass --fix-nonfinite to replace them with 0",
            path=path,
        )
    pixels = pixels.copy()
    pixels[bad] = 0.0
    return pixels, count


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


class _Progress:
    """A click progress bar on stderr, only when stderr is a terminal."""

    def __init__(self, label: str):
        self.bar = None
        if sys.stderr.isatty():
            self.bar = click.progressbar(length=1000, label=label, file=sys.stderr)
            self.bar.__enter__()
        self.done = 0

    def __call__(self, fraction: float) -> None:
        if self.bar is not None:
            step = int(fraction * 1000) - self.done
            if step > 0:
                self.bar.update(step)
                self.done += step

    def close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)


@dataclass(frozen=True)
class ConvertOptions:
    """Everything ``convert`` needs besides the paths (picklable, for ``--jobs``)."""

    source: str = "auto"
    target: str | None = None
    size: int | None = None
    filter: str = "auto"
    latlong_convention: str = conventions.DEFAULT_LATLONG_CONVENTION
    colorspace: str = "auto"
    bits: int | None = None
    float_type: str = "half"
    compression: str | None = None
    fix_nonfinite: bool = False
    check: bool = True


def convert_file(input: str, output: str, options: ConvertOptions, progress=None) -> dict:
    """Convert one file (or face set); returns the summary that ``--json`` prints.

    Raises ``EnvtoolError`` subclasses for bad input; writes nothing then.
    """
    from envtool.io import cubes, images
    from envtool.io.atomic import check_writable

    o = options
    started = time.perf_counter()
    source = o.source
    # ---- read
    if source == "auto" and is_face_spec(input):
        source = "faces"
    if source in CUBE_LAYOUTS:
        layout = None if source == "faces" else source
        cube = cubes.read_cube(input, colorspace=o.colorspace, layout=layout)
        pixels, alpha = cube.faces, cube.alpha_channel
        in_bits, in_float = cube.bits, cube.is_float
        input_paths = [str(p) for p in cube.paths]
    else:
        image = images.read_image(input, colorspace=o.colorspace)
        if source == "auto":
            source = detect_source(input, image.pixels.shape[:2])
        if source in CUBE_LAYOUTS:
            from envtool.core.cube import layouts

            pixels = layouts.unpack_layout(image.pixels, source)
        else:
            check_aspect(input, source, image.pixels.shape[:2])
            pixels = image.pixels
        alpha = image.alpha_channel
        in_bits, in_float = image.bits, image.is_float
        input_paths = [input]
    is_cube_in = source in CUBE_LAYOUTS
    shape = pixels.shape[1:3] if is_cube_in else pixels.shape[:2]
    pixels, fixed = fix_nonfinite(pixels, input, o.fix_nonfinite)

    target = o.target or ("latlong" if is_cube_in else "faces")
    is_cube_out = target in CUBE_LAYOUTS
    out_paths = cubes.face_spec_paths(output) if target == "faces" else [output]
    write_options = dict(
        bits=_output_bits(o.bits, output, in_bits, in_float),
        float_type=o.float_type,
        compression=o.compression,
        colorspace=o.colorspace,
    )
    for out in out_paths:  # fail now, not after the resampling
        check_writable(out)
        images.check_write_options(out, **write_options)
    for out in out_paths:
        for inp in input_paths:
            if os.path.exists(out) and _same_file(out, inp):
                raise ParameterError(
                    f"{out}: the output would overwrite the input; choose another path"
                )

    # ---- convert
    size, filter_, conv = o.size, o.filter, o.latlong_convention
    if is_cube_in and is_cube_out:
        result = (
            pixels
            if size is None or size == pixels.shape[1]
            else _resize_cube(pixels, size, filter_)
        )
    elif is_cube_in:
        result = projections.cube_to_projection(
            pixels, target, size, filter=filter_, convention=conv, progress=progress
        )
    elif is_cube_out:
        result = projections.projection_to_cube(
            pixels, source, size, filter=filter_, convention=conv, progress=progress
        )
    else:
        faces = projections.projection_to_cube(
            pixels, source, None, filter=filter_, convention=conv
        )
        result = projections.cube_to_projection(
            faces, target, size, filter=filter_, convention=conv, progress=progress
        )
    compute_seconds = time.perf_counter() - started

    # ---- write
    if is_cube_out:
        written = cubes.write_cube(
            output, result, layout=target, alpha_channel=alpha, **write_options
        )
    else:
        images.write_image(output, result, alpha_channel=alpha, **write_options)
        written = [output]

    # ---- check what was written, and a cube that was read
    seam = None
    if is_cube_out and o.check:
        from envtool.core.cube.seams import check_cube_seams

        seam = check_cube_seams(result, alpha_channel=alpha)
    input_seam = None
    if is_cube_in and o.check:
        from envtool.core.check.cube import rule_cube_seams

        verdict = rule_cube_seams(pixels, alpha_channel=alpha)  # finite: fix_nonfinite ran
        input_seam = None if verdict.passed else verdict.message
    return {
        "input": input,
        "inputs": input_paths,
        "outputs": [str(p) for p in written],
        "from": source,
        "to": target,
        "size": int(result.shape[1] if is_cube_out else result.shape[0]),
        "shape": list(result.shape),
        "filter": filter_,
        "filter_used": _filter_used(filter_, source, target, shape, result),
        "latlong_convention": conv,
        "nonfinite_fixed": fixed,
        "seconds": round(time.perf_counter() - started, 4),
        "compute_seconds": round(compute_seconds, 4),
        "seam_check": None if seam is None else seam.as_dict(),
        "input_seam_check": input_seam,
    }


@click.command("convert")
@click.argument("inputs", nargs=-1, required=True, type=str, metavar="INPUT...")
@click.option(
    "-o",
    "--output",
    required=True,
    help="Output file, a path with {face} for faces; with several inputs, {stem} too.",
)
@click.option(
    "--from",
    "source",
    type=click.Choice(SOURCES),
    default="auto",
    show_default=True,
    help="Input projection; auto decides by layout and aspect ratio.",
)
@click.option(
    "--to",
    "target",
    type=click.Choice(TARGETS),
    default=None,
    help="Output projection [default: faces for a panorama, latlong for a cube].",
)
@click.option(
    "--size",
    type=int,
    default=None,
    help="Face size N (lat-long: the height). Default keeps the source's resolution.",
)
@click.option(
    "--filter",
    "filter_",
    type=click.Choice(projections.RESAMPLE_FILTERS),
    default="auto",
    show_default=True,
    help="Resampling filter; auto = area when downsampling, else bilinear.",
)
@click.option(
    "--latlong-convention",
    type=click.Choice(sorted(conventions.LATLONG_CONVENTIONS)),
    default=conventions.DEFAULT_LATLONG_CONVENTION,
    show_default=True,
    help="How the lat-long map (input or output) maps to directions.",
)
@click.option(
    "--colorspace",
    type=click.Choice(["auto", "srgb", "linear"]),
    default="auto",
    show_default=True,
    help="8/16-bit files are sRGB unless told otherwise; float is linear.",
)
@click.option(
    "--bits",
    type=click.Choice(["8", "16", "32"]),
    default=None,
    help="Bits per sample of the output (default: by format; EXR half).",
)
@click.option(
    "--float",
    "float_type",
    type=click.Choice(["half", "float"]),
    default="half",
    show_default=True,
    help="EXR sample type.",
)
@click.option("--compression", default=None, help="EXR compression (zip, piz, dwab, none, ...).")
@click.option(
    "--fix-nonfinite", is_flag=True, help="Replace NaN/Inf pixels with 0 instead of refusing."
)
@click.option("--no-check", is_flag=True, help="Skip the seam check of a cube output.")
@click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Inputs converted in parallel processes (several inputs only).",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object with the figures.")
def convert(
    inputs,
    output,
    source,
    target,
    size,
    filter_,
    latlong_convention,
    colorspace,
    bits,
    float_type,
    compression,
    fix_nonfinite,
    no_check,
    jobs,
    as_json,
):
    """Convert INPUT (lat-long, sphere, angular map or cube) to OUTPUT.

    Cube faces follow the OpenGL face table (px nx py ny pz nz); see
    docs/conventions.md. Examples:

      envtool convert studio.hdr -o cube/{face}.exr --size 512

      envtool convert cube/{face}.exr -o studio_latlong.exr

      envtool convert 'hdri/*.hdr' -o 'cubes/{stem}_{face}.exr' --jobs 2
    """
    if size is not None and size < 1:
        raise ParameterError(f"--size must be a positive integer, got {size}")
    options = ConvertOptions(
        source=source,
        target=target,
        size=size,
        filter=filter_,
        latlong_convention=latlong_convention,
        colorspace=colorspace,
        bits=None if bits is None else int(bits),
        float_type=float_type,
        compression=compression,
        fix_nonfinite=fix_nonfinite,
        check=not no_check,
    )
    paths = expand_inputs(inputs)
    if len(paths) == 1 and "{stem}" not in output:
        progress = _Progress("converting")
        try:
            summary = convert_file(paths[0], output, options, progress=progress)
        finally:
            progress.close()
        _report(summary, output, as_json)
        return
    jobs_list = batch_outputs(paths, output)
    tasks = [(inp, out, options) for inp, out in jobs_list]
    results = run_tasks(_convert_task, tasks, jobs=jobs)
    failed = 0
    summaries = []
    for (inp, out), (summary, error) in zip(jobs_list, results, strict=True):
        if error is not None:
            failed += 1
            click.echo(f"envtool: error: {error}", err=True)
            summaries.append({"input": inp, "error": str(error)})
        else:
            summaries.append(summary)
            if not as_json:
                _report(summary, out, False)
    if as_json:
        click.echo(json.dumps({"results": summaries, "failed": failed}, indent=2))
    if failed:
        click.get_current_context().exit(1)


def _convert_task(args):
    """One batch item in a worker process: (summary without objects, error)."""
    input, output, options = args
    try:
        return convert_file(input, output, options), None
    except EnvtoolError as exc:
        return None, str(exc)  # a string pickles across processes with its file name


def _report(summary: dict, output: str, as_json: bool) -> None:
    if summary.get("input_seam_check"):
        click.echo(
            f"envtool: warning: {summary['input']}: the input cube fails its seam check: "
            f"{summary['input_seam_check']}",
            err=True,
        )
    seam = summary["seam_check"]
    if seam is not None and not seam["passed"]:
        suspects = seam["suspect_faces"]
        blame = f" (suspect faces {', '.join(suspects)})" if suspects else ""
        click.echo(
            f"envtool: warning: {output}: seam check failed{blame}: {_seam_summary(seam)}",
            err=True,
        )
    if as_json:
        click.echo(json.dumps(summary, indent=2))
        return
    shape_text = "x".join(str(s) for s in summary["shape"][:-1])
    click.echo(
        f"{summary['input']} ({summary['from']}) -> {output} "
        f"({summary['to']}, {shape_text}, {summary['filter_used']})"
    )
    if seam is not None:
        verdict = ("passed" if seam["conclusive"] else "not judged") if seam["passed"] else "FAILED"
        click.echo(f"seam check: {verdict} ({_seam_summary(seam)})")


def _output_bits(bits: int | None, output: str, in_bits: int, in_float: bool) -> int | None:
    """``--bits``, or else a 16-bit integer input keeps 16 bits in PNG and TIFF output."""
    if bits is not None:
        return bits
    if not in_float and in_bits == 16 and os.path.splitext(output)[1].lower() in _SIXTEEN_BIT:
        return 16
    return None


_SIXTEEN_BIT = (".png", ".tif", ".tiff")


def _seam_summary(seam: dict) -> str:
    """One line from ``SeamReport.as_dict()``: the worst edge against the threshold."""
    worst = max(seam["edges"], key=lambda e: e["score"])
    text = (
        f"worst edge {worst['name']} score {worst['score']:.2f}, "
        f"threshold {seam['threshold']:g}, 12 edges, 8 corners"
    )
    if not seam["conclusive"]:
        text += f"; faces under {MIN_CONCLUSIVE_SIZE} texels are measured, not judged"
    return text


def _filter_used(filter_: str, source: str, target: str, shape, result) -> str:
    if source in CUBE_LAYOUTS and target in CUBE_LAYOUTS:
        return filter_ if result.shape[1] != shape[0] else "none"
    if target in CUBE_LAYOUTS:
        ratio = projections.source_ratio(tuple(shape), source, "cube", result.shape[1])
    elif source in CUBE_LAYOUTS:
        ratio = projections.source_ratio(tuple(shape), "cube", target, result.shape[0])
    else:
        return filter_
    return projections.choose_filter(filter_, ratio)[0]


def _resize_cube(faces, size: int, filter_: str):
    """A cube at another face size: each new texel looked up (or averaged) in the old cube."""
    import numpy as np

    from envtool.core.cube import sampling

    method, k = projections.choose_filter(filter_, faces.shape[1] / size)
    tap = "bilinear" if method == "area" else method
    fine = size * k
    dirs = conventions.face_directions(fine)
    padded = sampling.pad_cube(faces, 2)
    out = sampling.sample_cube(faces, dirs, filter=tap, padded=padded)
    if k > 1:
        w = projections._area_weights(size, k)
        out = np.einsum("faibjc,aibj->fabc", out.reshape(6, size, k, size, k, -1), w)
    return out
