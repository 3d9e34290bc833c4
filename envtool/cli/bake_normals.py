"""``envtool bake-normals``: a tangent-space normal map from a height map.

A thin layer: parse the options, read the heights (as data, never
sRGB-decoded), call :func:`envtool.core.normals.height.height_to_normals`, encode and
write the normals (as data), report. See ``docs/bake-normals.md``.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import click

from envtool.batch import batch_outputs, expand_inputs, run_tasks
from envtool.errors import EnvtoolError, InvalidInputError, ParameterError

#: output extension -> (allowed bits, default bits); 32 and 16 mean float for EXR
_OUTPUT_BITS = {
    ".png": ((8, 16), 8),
    ".tif": ((8, 16, 32), 8),
    ".tiff": ((8, 16, 32), 8),
    ".jpg": ((8,), 8),
    ".jpeg": ((8,), 8),
    ".exr": ((16, 32), 32),
}
_CHANNELS = ("r", "g", "b", "a", "luma")
#: Rec. 709 luma weights, applied to the stored (data) values.
_LUMA = (0.2126, 0.7152, 0.0722)
#: warn about terracing when one quantisation step tilts a normal by more than this
TERRACE_WARNING_DEG = 1.0


def _number(text: str, option: str, *, allow_inf: bool = False) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ParameterError(f"{option} must be a number, got {text!r}") from None
    if math.isnan(value):
        raise ParameterError(f"{option} must be a number, got {text!r}")
    if math.isinf(value) and not allow_inf:
        raise ParameterError(f"{option} must be finite, got {text!r}")
    return value


def _json_number(value: float):
    return value if math.isfinite(value) else ("inf" if value > 0 else "-inf")


def _pair(text: str, option: str) -> tuple[float, float]:
    parts = text.lower().replace("*", "x").split("x")
    if len(parts) == 1:
        v = _number(parts[0], option)
        return v, v
    if len(parts) != 2:
        raise ParameterError(f"{option} must be a number or WIDTHxHEIGHT (e.g. 2x2), got {text!r}")
    return _number(parts[0], option), _number(parts[1], option)


def _strengths(strength, height_range, texel_size, surface_size, shape) -> tuple[float, float]:
    from envtool.core.normals.strength import strength_from_physical

    physical = height_range is not None or texel_size is not None or surface_size is not None
    if physical:
        if strength is not None:
            raise ParameterError("give either --strength or --height-range (with a size), not both")
        if height_range is None:
            raise ParameterError("--texel-size and --surface-size need --height-range")
        if (texel_size is None) == (surface_size is None):
            raise ParameterError(
                "--height-range needs exactly one of --texel-size and --surface-size"
            )
        hr = _number(height_range, "--height-range")
        if hr < 0:
            raise ParameterError(f"--height-range must be >= 0, got {height_range!r}")
        if texel_size is not None:
            ts = _pair(texel_size, "--texel-size")
            if min(ts) <= 0:
                raise ParameterError(f"--texel-size must be > 0, got {texel_size!r}")
            return strength_from_physical(hr, shape=shape, texel_size=ts)
        if "x" not in surface_size.lower():
            raise ParameterError(
                f"--surface-size must be WIDTHxHEIGHT (e.g. 2x2), got {surface_size!r}"
            )
        ss = _pair(surface_size, "--surface-size")
        if min(ss) <= 0:
            raise ParameterError(f"--surface-size must be > 0, got {surface_size!r}")
        return strength_from_physical(hr, shape=shape, surface_size=ss)
    k = 1.0 if strength is None else _number(strength, "--strength", allow_inf=True)
    if k < 0:
        raise ParameterError(f"--strength must be >= 0, got {strength!r}; use --invert to flip")
    return k, k


def _select_channel(image, channel: str | None, path: str):
    import numpy as np

    px = image.pixels
    nch = px.shape[2]
    alpha = image.alpha_channel
    colour = [c for c in range(nch) if c != alpha]
    if channel is None:
        channel = "luma" if len(colour) >= 3 else "r"
        if channel == "r" and colour:
            return px[:, :, colour[0]], "grey" if len(colour) == 1 else "r"
    if channel == "luma":
        if len(colour) < 3:
            return px[:, :, colour[0] if colour else 0], "grey"
        h = np.multiply(px[:, :, colour[0]], np.float32(_LUMA[0]))
        h += np.float32(_LUMA[1]) * px[:, :, colour[1]]
        h += np.float32(_LUMA[2]) * px[:, :, colour[2]]
        return h, "luma"
    if channel == "a":
        if alpha is None:
            raise InvalidInputError("--channel a: the image has no alpha channel", path=path)
        return px[:, :, alpha], "a"
    index = "rgb".index(channel)
    if index >= len(colour):
        raise InvalidInputError(
            f"--channel {channel}: the image has only {len(colour)} colour channel(s)", path=path
        )
    return px[:, :, colour[index]], channel


@click.command("bake-normals")
@click.argument("heights", nargs=-1, required=True, metavar="HEIGHT...")
@click.option(
    "-o",
    "--output",
    required=True,
    metavar="OUTPUT",
    help="Normal map to write (.png, .tif, .exr, .jpg); with several inputs a "
    "template with {stem} (the input's name).",
)
@click.option(
    "--strength",
    metavar="K",
    default=None,
    help="Height scale: 1 (default) makes a rise of 1.0 over one texel 45 degrees; inf allowed.",
)
@click.option(
    "--height-range",
    metavar="H",
    default=None,
    help="World units spanned by heights 0 -> 1 (instead of --strength).",
)
@click.option(
    "--texel-size",
    metavar="S|SXxSY",
    default=None,
    help="World units per texel (with --height-range).",
)
@click.option(
    "--surface-size",
    metavar="WxH",
    default=None,
    help="World size of the whole map (with --height-range).",
)
@click.option("--invert", is_flag=True, help="Flip the height (dents become bumps).")
@click.option(
    "--kernel",
    metavar="NAME",
    default="central",
    show_default=True,
    help="central, sobel, scharr or prewitt (all with unit ramp response).",
)
@click.option(
    "--wrap", metavar="MODE", default="repeat", show_default=True, help="repeat, clamp or mirror."
)
@click.option(
    "--convention",
    metavar="NAME",
    default="opengl",
    show_default=True,
    help="opengl (green up: glTF, Blender, Unity) or directx (Unreal, 3ds Max).",
)
@click.option(
    "--channel",
    metavar="C",
    default=None,
    help="r, g, b, a or luma (default: grey channel, or luma of a colour image).",
)
@click.option(
    "--prefilter",
    metavar="SIGMA",
    default=None,
    help="Gaussian blur of SIGMA texels before differentiation (cures 8-bit terracing).",
)
@click.option(
    "--bits",
    metavar="N",
    default=None,
    help="8 or 16 for PNG/TIFF (default 8); 16 (half) or 32 (default) for EXR.",
)
@click.option(
    "--raw", is_flag=True, help="Float outputs only: store n in [-1, 1], not (n + 1) / 2."
)
@click.option(
    "--fix-nonfinite",
    is_flag=True,
    help="Replace NaN/Inf heights (NaN by the mean, +-Inf by the max/min) instead of refusing.",
)
@click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Height maps baked in parallel processes (several inputs only).",
)
@click.option(
    "--json", "as_json", is_flag=True, help="Print one JSON object describing the result."
)
def bake_normals(
    heights,
    output,
    strength,
    height_range,
    texel_size,
    surface_size,
    invert,
    kernel,
    wrap,
    convention,
    channel,
    prefilter,
    bits,
    raw,
    fix_nonfinite,
    jobs,
    as_json,
):
    """Bake a tangent-space normal map from the height map HEIGHT.

    n = normalize(-kx dh/dx, -ky dh/dy, 1) with x to the right and y up the
    image; --convention directx negates y. Stored as (n + 1) / 2 (8-bit: flat is
    exactly 128, 128, 255). Several HEIGHTs (or globs) need an OUTPUT with
    {stem}, e.g. -o 'normals/{stem}_n.png', and run in --jobs processes.
    """

    from envtool.core.normals import height as core
    from envtool.core.normals.strength import quantisation_step_tilt

    # ---- options that need no file
    if kernel not in core.KERNELS:
        raise ParameterError(
            f"--kernel {kernel!r} is unknown; use one of {', '.join(core.KERNELS)}"
        )
    if wrap not in core.WRAP_MODES:
        raise ParameterError(f"--wrap {wrap!r} is unknown; use one of {', '.join(core.WRAP_MODES)}")
    if convention not in core.NORMAL_MAP_CONVENTIONS:
        raise ParameterError(
            f"--convention {convention!r} is unknown; use one of "
            f"{', '.join(core.NORMAL_MAP_CONVENTIONS)}"
        )
    if channel is not None and channel not in _CHANNELS:
        raise ParameterError(f"--channel {channel!r} is unknown; use one of {', '.join(_CHANNELS)}")
    sigma = None
    if prefilter is not None:
        sigma = _number(prefilter, "--prefilter")
        if sigma < 0:
            raise ParameterError(f"--prefilter must be >= 0 (texels), got {prefilter!r}")
    ext = Path(output).suffix.lower()
    if ext not in _OUTPUT_BITS:
        raise ParameterError(
            f"cannot tell the output format from {output!r}; use one of "
            f"{', '.join(sorted(_OUTPUT_BITS))}"
        )
    allowed, default_bits = _OUTPUT_BITS[ext]
    if bits is None:
        out_bits = default_bits
    else:
        try:
            out_bits = int(bits)
        except ValueError:
            raise ParameterError(f"--bits must be 8, 16 or 32, got {bits!r}") from None
        if out_bits not in allowed:
            raise ParameterError(
                f"--bits {bits} is not possible for {ext} output; use one of "
                f"{', '.join(map(str, allowed))}"
            )
    is_float_out = ext == ".exr" or out_bits == 32
    if raw and not is_float_out:
        raise ParameterError("--raw needs a float output (.exr, or .tif with --bits 32)")
    settings = BakeSettings(
        strength=strength,
        height_range=height_range,
        texel_size=texel_size,
        surface_size=surface_size,
        invert=invert,
        kernel=kernel,
        wrap=wrap,
        convention=convention,
        channel=channel,
        sigma=sigma,
        out_bits=out_bits,
        raw=raw,
        fix_nonfinite=fix_nonfinite,
    )
    paths = expand_inputs(heights)
    if len(paths) == 1 and "{stem}" not in output:
        summary = bake_file(paths[0], output, settings, on_warning=_warn)
        _report(summary, as_json)
        return
    pairs = batch_outputs(paths, output)
    results = run_tasks(_bake_task, [(h, o, settings) for h, o in pairs], jobs=jobs)
    failed = 0
    summaries = []
    for (height, _), (summary, error) in zip(pairs, results, strict=True):
        if error is not None:
            failed += 1
            click.echo(f"envtool: error: {error}", err=True)
            summaries.append({"input": height, "error": error})
            continue
        for message in summary["warnings"]:
            _warn(f"{height}: {message}")
        summaries.append(summary)
        if not as_json:
            _report(summary, False)
    if as_json:
        click.echo(json.dumps({"results": summaries, "failed": failed}))
    if failed:
        click.get_current_context().exit(1)


def _warn(message: str) -> None:
    click.echo(f"envtool: warning: {message}", err=True)


def _report(summary: dict, as_json: bool) -> None:
    if as_json:
        click.echo(json.dumps(summary))
        return
    width, height = summary["size"]
    kx, ky = (
        v if isinstance(v, str) else f"{v:g}"  # "inf" stays text in the JSON summary
        for v in (summary["strength"]["kx"], summary["strength"]["ky"])
    )
    click.echo(
        f"wrote {summary['output']}: {width}x{height} {summary['convention']} normal map "
        f"({summary['kernel']}, kx={kx}, ky={ky})"
    )


@dataclass(frozen=True)
class BakeSettings:
    """The validated options of one bake (picklable, for --jobs)."""

    strength: str | None
    height_range: str | None
    texel_size: str | None
    surface_size: str | None
    invert: bool
    kernel: str
    wrap: str
    convention: str
    channel: str | None
    sigma: float | None
    out_bits: int
    raw: bool
    fix_nonfinite: bool


def _bake_task(args):
    """One batch item in a worker process: (summary, None) or (None, error text)."""
    height, output, settings = args
    try:
        return bake_file(height, output, settings), None
    except EnvtoolError as exc:
        return None, str(exc)


def bake_file(height: str, output: str, settings: BakeSettings, on_warning=None) -> dict:
    """Bake one height map into ``output``; returns the summary ``--json`` prints.

    Warnings go to ``on_warning`` before the file is written (and into the
    summary); bad input raises ``EnvtoolError`` and writes nothing.
    """
    from envtool.core.normals import height as core
    from envtool.core.normals.strength import quantisation_step_tilt
    from envtool.io.images import read_image, write_image

    started = time.perf_counter()
    warnings: list[str] = []
    s = settings
    strength, height_range, texel_size, surface_size = (
        s.strength,
        s.height_range,
        s.texel_size,
        s.surface_size,
    )
    invert, kernel, wrap, convention, channel = s.invert, s.kernel, s.wrap, s.convention, s.channel
    sigma, out_bits, raw, fix_nonfinite = s.sigma, s.out_bits, s.raw, s.fix_nonfinite
    if not os.path.exists(height):
        raise InvalidInputError("the height map does not exist; check the path", path=height)
    if os.path.abspath(output) == os.path.abspath(height) or (
        os.path.exists(output) and os.path.samefile(output, height)
    ):
        raise ParameterError(
            f"the output {output!r} is the input; write the normal map to another file"
        )

    # ---- read
    image = read_image(height, colorspace="data")
    H, W = image.pixels.shape[:2]
    kx, ky = _strengths(strength, height_range, texel_size, surface_size, (H, W))
    if invert:
        kx, ky = -kx, -ky
    h, channel_used = _select_channel(image, channel, height)
    in_bits, in_float = image.bits, image.is_float
    del image

    bad = core.count_nonfinite(h)
    if bad:
        if not fix_nonfinite:
            raise InvalidInputError(
                f"{bad} of {h.size} heights are NaN or infinite; fix the file or pass "
                "--fix-nonfinite",
                path=height,
            )
        h = core.fix_nonfinite(h)
        warnings.append(f"replaced {bad} NaN or infinite heights (--fix-nonfinite)")

    if not in_float and in_bits in (8, 16) and sigma is None:
        tilt = math.degrees(quantisation_step_tilt(in_bits, (kx, ky), kernel))
        if tilt > TERRACE_WARNING_DEG:
            warnings.append(
                f"{in_bits}-bit heights at strength {max(abs(kx), abs(ky)):g}: one height step "
                f"tilts the normal by {tilt:.2g} degrees and will show as terraces; "
                "add --prefilter 1 (or more) to smooth them"
            )
    if sigma:
        h = core.gaussian_prefilter(h, sigma, wrap=wrap)

    # ---- compute
    t0 = time.perf_counter()
    n = core.height_to_normals(
        h, strength=(kx, ky), kernel=kernel, wrap=wrap, convention=convention
    )
    compute_seconds = time.perf_counter() - t0
    del h

    # ---- encode and write
    if not raw:
        # (n + 1) / 2 in place; the writer rounds integer outputs to nearest
        # (numpy.rint), so a flat normal is exactly (128, 128, 255) in 8 bits.
        core.encode_normals(n, out=n)
    for message in warnings if on_warning is not None else ():
        on_warning(message)
    write_image(output, n, bits=out_bits, colorspace="data")
    del n
    seconds = time.perf_counter() - started

    return {
        "input": str(height),
        "output": str(output),
        "size": [W, H],
        "kernel": kernel,
        "strength": {"kx": _json_number(kx), "ky": _json_number(ky)},
        "convention": convention,
        "wrap": wrap,
        "channel": channel_used,
        "prefilter": sigma,
        "bits": out_bits,
        "raw": raw,
        "compute_seconds": round(compute_seconds, 6),
        "seconds": round(seconds, 6),
        "warnings": warnings,
    }
