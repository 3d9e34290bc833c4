"""``envtool bake-normals`` below the CLI: height maps in, tangent-space normal maps out.

:func:`bake_normals` is what the command does and what ``envtool.bake_normals``
is: validate every option, read each height map as data (never sRGB-decoded),
call :func:`envtool.core.normals.height.height_to_normals`, encode
``(n + 1) / 2`` and write (as data, through ``envtool.io.atomic``). Several
inputs run through :func:`envtool.batch.run_tasks`. See ``docs/bake-normals.md``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from envtool.errors import InvalidInputError, ParameterError
from envtool.pipelines import bake_settings
from envtool.pipelines.bake_settings import DEFAULT_PNG_LEVEL, BakeSettings
from envtool.pipelines.files import (
    FileBatchReport,
    batch_pairs,
    input_paths,
    run_file_batch,
    split_outcomes,
)
from envtool.pipelines.report import json_number

__all__ = ["bake_normals", "BakeReport", "BakeResult", "BakeSettings"]

#: warn when the mean tilt of the result is under this (degrees): a nearly flat map
FLAT_WARNING_DEG = 2.0
#: texels from which a single bake shows a progress bar (on a terminal)
_PROGRESS_TEXELS = 1 << 22


class _TiltSample:
    """Mean tilt of a normal map from a regular subsample of about a million texels."""

    def __init__(self, height: int, width: int):
        self.step = max(1, int(math.sqrt(height * width / (1 << 20))))
        self.total = 0.0
        self.count = 0

    def add(self, row: int, normals) -> None:
        """Take the sampled texels of ``normals``, whose first row is ``row`` of the map."""
        from envtool.core.normals.encoding import tilt_degrees

        first = (-row) % self.step
        sample = tilt_degrees(normals[first :: self.step, :: self.step])
        self.total += float(sample.sum())
        self.count += sample.size

    def mean(self) -> float:
        return self.total / self.count if self.count else 0.0


@dataclass(frozen=True)
class BakeResult:
    """One normal map written."""

    input: str
    output: str
    width: int
    height: int
    kernel: str
    strength: tuple[float, float]
    normal_convention: str
    wrap: str
    channel: str
    prefilter: float | None
    bits: int
    raw: bool
    compression: str | None
    mean_tilt_deg: float
    match: dict[str, Any] | None
    compute_seconds: float
    seconds: float
    warnings: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "input": self.input,
            "output": self.output,
            "width": self.width,
            "height": self.height,
            "kernel": self.kernel,
            "strength": {"kx": json_number(self.strength[0]), "ky": json_number(self.strength[1])},
            "normal_convention": self.normal_convention,
            "wrap": self.wrap,
            "channel": self.channel,
            "prefilter": self.prefilter,
            "bits": self.bits,
            "raw": self.raw,
            "compression": self.compression,
            "mean_tilt_deg": round(self.mean_tilt_deg, 4),
            "match": self.match,
            "compute_seconds": round(self.compute_seconds, 6),
            "seconds": round(self.seconds, 6),
            "warnings": list(self.warnings),
        }

    def summary(self) -> str:
        """The line the command prints: sizes as ``W x H``."""
        kx, ky = (f"{k:g}" for k in self.strength)
        fit = ""
        if self.match is not None:
            fit = f"; fitted to {self.match['reference']}: {self.match['mean_error_deg']:.2f} deg"
        return (
            f"wrote {self.output}: {self.width} x {self.height} {self.normal_convention} "
            f"normal map ({self.kernel}, kx={kx}, ky={ky}, mean tilt "
            f"{self.mean_tilt_deg:.1f} deg{fit})"
        )


class BakeReport(FileBatchReport):
    """What :func:`bake_normals` did; ``as_dict()`` is what ``--json`` prints.

    One schema for one input and for a batch: ``{"results": [...], "errors":
    [...], "failed": N}``.
    """


def bake_normals(
    inputs: str | os.PathLike | Sequence[str | os.PathLike],
    output: str | os.PathLike,
    *,
    strength: float | None = None,
    height_range: float | None = None,
    texel_size: float | tuple[float, float] | None = None,
    surface_size: tuple[float, float] | None = None,
    match: str | os.PathLike | None = None,
    invert: bool = False,
    kernel: str = "central",
    wrap: str = "repeat",
    normal_convention: str = "opengl",
    channel: str | None = None,
    prefilter: float | None = None,
    bits: int | None = None,
    raw: bool = False,
    compression: str | int | None = None,
    fix_nonfinite: bool = False,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    on_warning: Callable[[str], None] | None = None,
    progress: bool = False,
) -> BakeReport:
    """Bake tangent-space normal maps from height maps, as ``envtool bake-normals`` does.

    Parameters
    ----------
    inputs : path or sequence of paths
        Height maps (any image envtool reads; globs are expanded).
    output : path
        The normal map (``.png``, ``.tif``, ``.exr``, ``.jpg``); with several
        inputs a template holding ``{stem}``.
    strength : float, optional, keyword-only
        ``k > 0`` (default 1; ``inf`` allowed): a rise of ``1 / k`` over one
        texel is 45 degrees. Exclusive with ``height_range`` and ``match``.
    height_range : float, optional, keyword-only
        World units spanned by heights 0 to 1, with exactly one of
        ``texel_size`` (world units per texel, one or ``(sx, sy)``) and
        ``surface_size`` (``(width, height)`` of the whole map).
    match : path, optional, keyword-only
        A reference normal map of the same size (in ``normal_convention``): the
        strength is fitted to it (:func:`envtool.core.normals.strength.fit_strength`)
        and reported under ``match``.
    invert : bool, keyword-only
        Negate the heights (dents become bumps).
    kernel : {"central", "sobel", "scharr", "prewitt"}, keyword-only
    wrap : {"repeat", "clamp", "mirror"}, keyword-only
    normal_convention : {"opengl", "directx"}, keyword-only
        Green up (glTF, Blender, Unity) or down (Unreal, 3ds Max).
    channel : {"r", "g", "b", "a", "luma"}, optional, keyword-only
        Default: the grey channel, or the Rec. 709 luma of a colour image.
    prefilter : float, optional, keyword-only
        Gaussian sigma in texels applied to the heights first (``0 <= sigma <=``
        the map's larger side).
    bits : int, optional, keyword-only
        8 (default) or 16 for PNG/TIFF, 16 (half) or 32 (default) for EXR.
    raw : bool, keyword-only
        Float outputs only: store ``n`` in ``[-1, 1]`` instead of ``(n + 1) / 2``.
    compression : str or int, optional, keyword-only
        PNG: a zlib level 0-9 (default 1); EXR: one of OpenEXR's methods
        (default ``zip``); see ``docs/bake-normals.md`` for the measured costs.
    fix_nonfinite : bool, keyword-only
        Replace NaN/Inf heights (:func:`envtool.core._shared.arrays.fix_nonfinite`)
        instead of refusing them.
    jobs, executor, scheduler : keyword-only
        How a batch runs (:func:`envtool.batch.run_tasks`).
    on_warning : callable, optional, keyword-only
        Called with each warning (of a single bake: before its file is written).
    progress : bool, keyword-only
        Draw a progress bar on stderr when it is a terminal.

    Returns
    -------
    BakeReport

    Raises
    ------
    ParameterError
        A bad option (also a ``ValueError``); nothing is read or written.
    InvalidInputError, ImageIOError
        With one input: the height map (or the reference) is unusable, or the
        output cannot be written. With several, failures are in
        ``BakeReport.errors`` instead.

    References
    ----------
    .. [1] J. F. Blinn, "Simulation of wrinkled surfaces", SIGGRAPH 1978.
    .. [2] M. Mikkelsen, "Simulation of wrinkled surfaces revisited", 2008.
    """

    settings = bake_settings.validate(
        output,
        strength=strength,
        height_range=height_range,
        texel_size=texel_size,
        surface_size=surface_size,
        match=match,
        invert=invert,
        kernel=kernel,
        wrap=wrap,
        normal_convention=normal_convention,
        channel=channel,
        prefilter=prefilter,
        bits=bits,
        raw=raw,
        compression=compression,
        fix_nonfinite=fix_nonfinite,
    )
    paths = input_paths(inputs, "height map")
    output = os.fspath(output)
    if len(paths) == 1 and "{stem}" not in output:
        result = bake_file(paths[0], output, settings, on_warning=on_warning, progress=progress)
        return BakeReport([result], [])
    pairs = batch_pairs(paths, output, also_inputs=[match] if match else [])
    outcomes = run_file_batch(
        _bake_one,
        pairs,
        settings,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        progress=progress,
        label="bake-normals",
    )
    results, errors = split_outcomes(pairs, outcomes)
    for result in results if on_warning is not None else ():
        for text in result.warnings:
            on_warning(f"{result.input}: {text}")
    return BakeReport(results, errors)


def _bake_one(height: str, output: str, settings: BakeSettings) -> BakeResult:
    """One batch item (module level, so that workers can unpickle it)."""
    return bake_file(height, output, settings)


def bake_file(
    height: str,
    output: str,
    settings: BakeSettings,
    *,
    on_warning: Callable[[str], None] | None = None,
    progress: bool = False,
) -> BakeResult:
    """Bake one height map into ``output`` with validated ``settings``.

    Warnings go to ``on_warning`` before the file is written (and into the
    result); bad input raises :class:`envtool.errors.EnvtoolError` and writes nothing.
    """
    from envtool.batch import Progress
    from envtool.core._shared.arrays import count_nonfinite, fix_nonfinite
    from envtool.core.normals import height as core
    from envtool.core.normals.encoding import decode_normals
    from envtool.core.normals.prefilter import gaussian_prefilter
    from envtool.core.normals.strength import fit_strength
    from envtool.io.atomic import check_writable, refuse_overwriting_inputs
    from envtool.io.images import read_image, write_image
    from envtool.io.png import write_png_rows
    from envtool.io.probe import image_shape
    from envtool.pipelines.limits import refuse_if_too_big

    started = time.perf_counter()
    s = settings
    warnings: list[str] = []
    if not os.path.exists(height):
        raise InvalidInputError("the height map does not exist; check the path", path=height)
    refuse_overwriting_inputs([output], [height] + ([s.match] if s.match else []))
    check_writable(output)
    shape = image_shape(height)
    if shape is not None:
        rows, cols, channels = shape
        # the decoded image, the heights, the float normals, a stored copy, the fit
        per_texel = 4 * channels + 4 + 12 + 6 + (40 if s.match else 0)
        refuse_if_too_big(
            rows * cols * per_texel,
            f"baking this {cols} x {rows} map",
            path=height,
            error_class=InvalidInputError,
        )
        if s.prefilter is not None and s.prefilter > max(rows, cols):
            raise ParameterError(
                f"--prefilter {s.prefilter:g} is wider than the {cols} x {rows} map; use at "
                f"most {max(rows, cols)} texels (1 to 2 smooth 8-bit terraces)",
                path=height,
            )
    bar = Progress(4, label="bake-normals", enabled=None if progress else False)
    if shape is None or shape[0] * shape[1] < _PROGRESS_TEXELS:
        bar.enabled = False

    image = read_image(height, colorspace="data")
    H, W = image.pixels.shape[:2]
    h, channel_used = bake_settings.select_channel(image, s.channel, height)
    in_bits, in_float = image.bits, image.is_float
    del image
    bad = count_nonfinite(h)
    if bad:
        if not s.fix_nonfinite:
            raise InvalidInputError(
                f"{bad} of {h.size} heights are NaN or infinite; fix the file or pass "
                "--fix-nonfinite",
                path=height,
            )
        h = fix_nonfinite(h)
        warnings.append(f"replaced {bad} NaN or infinite heights (--fix-nonfinite)")
    bar.advance()
    if s.prefilter:
        h = gaussian_prefilter(h, s.prefilter, wrap=s.wrap)

    match_report = None
    if s.match:
        reference = read_image(s.match, colorspace="data").pixels
        if reference.shape[:2] != (H, W):
            raise InvalidInputError(
                f"the reference is {reference.shape[1]} x {reference.shape[0]} but the height "
                f"map is {W} x {H}; --match needs a reference of the same size",
                path=s.match,
            )
        if reference.shape[2] < 3:
            raise InvalidInputError(
                "the reference has fewer than 3 channels; --match needs an RGB normal map",
                path=s.match,
            )
        fit = fit_strength(
            h, decode_normals(reference), kernel=s.kernel, wrap=s.wrap, convention=s.convention
        )
        del reference
        kx = ky = fit.strength
        match_report = {
            "reference": str(s.match),
            "strength": round(fit.strength, 6),
            "mean_error_deg": round(fit.mean_error_deg, 4),
            "least_squares": {
                "kx": round(fit.least_squares[0], 6),
                "ky": round(fit.least_squares[1], 6),
            },
        }
        if fit.other_convention:
            other = "directx" if s.convention == "opengl" else "opengl"
            warnings.append(
                f"the reference's green runs the other way: it looks like a {other} map; "
                f"pass --normal-convention {other}"
            )
        if fit.strength < 0:
            warnings.append("the reference's slopes run against the heights: it needs --invert")
    else:
        kx, ky = bake_settings.strengths(s, (H, W))
    if s.invert:
        kx, ky = -kx, -ky

    if not in_float and in_bits in (8, 16) and not s.prefilter:
        message = bake_settings.terrace_warning(in_bits, (kx, ky), s.kernel)
        if message:
            warnings.append(message)
    bar.advance()

    constant = float(h.max()) == float(h.min())
    options = dict(strength=(kx, ky), kernel=s.kernel, wrap=s.wrap, convention=s.convention)
    for message in warnings if on_warning is not None else ():
        on_warning(message)
    reported = len(warnings)
    tilt = _TiltSample(H, W)
    if output.lower().endswith(".png"):
        # streamed: rows are baked, encoded, quantised, filtered and deflated block
        # by block (deflate on a second thread); no full-size normal map exists
        compute = [0.0]

        def encoded_rows(heights):
            rows = core.height_to_normal_rows(heights, **options)
            while True:
                t0 = time.perf_counter()
                item = next(rows, None)
                if item is None:
                    return
                r0, block = item
                tilt.add(r0, block)
                core.encode_normals(block, out=block)
                compute[0] += time.perf_counter() - t0
                yield block

        write_png_rows(
            output,
            encoded_rows(h),
            shape=(H, W, 3),
            bits=s.bits,
            level=int(s.compression or DEFAULT_PNG_LEVEL),
        )
        compute_seconds = compute[0]
        bar.advance()
    else:
        t0 = time.perf_counter()
        n = core.height_to_normals(h, **options)
        compute_seconds = time.perf_counter() - t0
        tilt.add(0, n)
        bar.advance()
        if not s.raw:
            # (n + 1) / 2 in place; the writer rounds integer outputs to nearest
            # (numpy.rint), so a flat normal is exactly (128, 128, 255) in 8 bits.
            core.encode_normals(n, out=n)
        write_image(output, n, bits=s.bits, colorspace="data", compression=s.compression)
        del n
    del h
    mean_tilt = tilt.mean()
    if mean_tilt < FLAT_WARNING_DEG and not constant and s.match is None:
        warnings.append(
            f"the normal map is nearly flat (mean tilt {mean_tilt:.2g} degrees: at strength "
            f"{max(abs(kx), abs(ky)):g} the whole height range rises by "
            f"{max(abs(kx), abs(ky)):g} texel widths); give the real scale with --height-range "
            "and --surface-size, or fit it to a reference with --match NORMALMAP"
        )
    for message in warnings[reported:] if on_warning is not None else ():
        on_warning(message)
    bar.advance()
    bar.close()
    return BakeResult(
        input=str(height),
        output=str(output),
        width=W,
        height=H,
        kernel=s.kernel,
        strength=(float(kx), float(ky)),
        normal_convention=s.convention,
        wrap=s.wrap,
        channel=channel_used,
        prefilter=s.prefilter,
        bits=s.bits,
        raw=s.raw,
        compression=s.compression,
        mean_tilt_deg=mean_tilt,
        match=match_report,
        compute_seconds=compute_seconds,
        seconds=time.perf_counter() - started,
        warnings=warnings,
    )
