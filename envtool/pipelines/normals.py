"""``envtool normals`` below the CLI: convert normal maps between conventions and layouts.

:func:`convert_normals` reads a tangent-space normal map (as data), changes its
green convention (OpenGL <-> DirectX: ``g' = 1 - g``, exact to the code value),
optionally renormalises it, writes three channels or two (BC5-style: R and G,
blue 0) at 8/16 bits or float. A two-channel input (two channels in the file, or
blue 0 everywhere) gets its z rebuilt on reading. See ``docs/normals.md``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from envtool.errors import InvalidInputError, ParameterError
from envtool.pipelines.files import (
    FileBatchReport,
    batch_pairs,
    input_paths,
    run_file_batch,
    split_outcomes,
)

__all__ = ["convert_normals", "NormalsReport", "NormalsResult", "NormalsSettings"]

#: output extension -> (allowed bits, float bits)
_BITS = {
    ".png": (8, 16),
    ".tif": (8, 16, 32),
    ".tiff": (8, 16, 32),
    ".jpg": (8,),
    ".jpeg": (8,),
    ".exr": (16, 32),
}
CHANNEL_LAYOUTS = ("rgb", "rg")
#: texels from which one conversion shows a progress bar (on a terminal)
_PROGRESS_TEXELS = 1 << 22


@dataclass(frozen=True)
class NormalsSettings:
    """The validated options of a conversion (picklable, for batches)."""

    source: str
    target: str
    renormalize: bool
    channels: str
    bits: int | None
    compression: str | None


@dataclass(frozen=True)
class NormalsResult:
    """One normal map converted."""

    input: str
    output: str
    width: int
    height: int
    source: str
    target: str
    flipped_green: bool
    renormalized: bool
    input_channels: str
    channels: str
    bits: int
    compression: str | None
    max_length_error: float
    seconds: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "input": self.input,
            "output": self.output,
            "width": self.width,
            "height": self.height,
            "from": self.source,
            "to": self.target,
            "flipped_green": self.flipped_green,
            "renormalized": self.renormalized,
            "input_channels": self.input_channels,
            "channels": self.channels,
            "bits": self.bits,
            "compression": self.compression,
            "max_length_error": round(self.max_length_error, 6),
            "seconds": round(self.seconds, 6),
        }

    def summary(self) -> str:
        change = f"{self.source} -> {self.target}" if self.flipped_green else self.target
        extra = ", renormalized" if self.renormalized else ""
        return (
            f"wrote {self.output}: {self.width} x {self.height} {change} normal map "
            f"({self.channels}, {self.bits}-bit{extra})"
        )


class NormalsReport(FileBatchReport):
    """What :func:`convert_normals` did; ``as_dict()`` is what ``--json`` prints."""


def _validate(output, *, source, target, renormalize, channels, bits, compression):
    from envtool.core.conventions import NORMAL_MAP_CONVENTIONS
    from envtool.io.images import EXR_COMPRESSIONS
    from envtool.pipelines.bake_settings import _compression

    for option, value in (("--from", source), ("--to", target)):
        if value not in NORMAL_MAP_CONVENTIONS:
            raise ParameterError(
                f"{option} {value!r} is unknown; use one of {', '.join(NORMAL_MAP_CONVENTIONS)}"
            )
    if channels not in CHANNEL_LAYOUTS:
        raise ParameterError(f"--channels {channels!r} is unknown; use rgb or rg")
    ext = Path(os.fspath(output)).suffix.lower()
    if ext not in _BITS:
        raise ParameterError(
            f"cannot tell the output format from {os.fspath(output)!r}; use one of "
            f"{', '.join(sorted(_BITS))}"
        )
    if bits is not None:
        try:
            bits = int(bits)
        except (TypeError, ValueError):
            raise ParameterError(f"--bits must be 8, 16 or 32, got {bits!r}") from None
        if bits not in _BITS[ext]:
            raise ParameterError(
                f"--bits {bits} is not possible for {ext} output; use one of "
                f"{', '.join(map(str, _BITS[ext]))}"
            )
    return NormalsSettings(
        source=source,
        target=target,
        renormalize=bool(renormalize),
        channels=channels,
        bits=bits,
        compression=_compression(compression, ext, EXR_COMPRESSIONS),
    )


def convert_normals(
    inputs: str | os.PathLike | Sequence[str | os.PathLike],
    output: str | os.PathLike,
    *,
    source: str = "opengl",
    target: str | None = None,
    renormalize: bool = False,
    channels: str = "rgb",
    bits: int | None = None,
    compression: str | int | None = None,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    progress: bool = False,
) -> NormalsReport:
    """Convert tangent-space normal maps, as ``envtool normals`` does.

    Parameters
    ----------
    inputs : path or sequence of paths
        Normal maps stored as ``(n + 1) / 2`` (three channels, or two: R and G
        only, or blue 0 everywhere, then ``z = sqrt(1 - x^2 - y^2)``).
    output : path
        ``.png``, ``.tif``, ``.exr`` or ``.jpg``; with several inputs a template
        with ``{stem}``.
    source : {"opengl", "directx"}, keyword-only
        The inputs' green convention (CLI ``--from``).
    target : {"opengl", "directx"}, optional, keyword-only
        The output's (CLI ``--to``; default: ``source``, no flip).
    renormalize : bool, keyword-only
        Decode, scale each normal to unit length, encode again (cures maps
        that were resized or blurred as colours).
    channels : {"rgb", "rg"}, keyword-only
        ``"rg"``: R and G hold x and y, B is 0 (a two-channel PNG would be
        grey + alpha), for BC5 encoders (texconv ``BC5_UNORM``, NVTT ``bc5``).
    bits : int, optional, keyword-only
        8 or 16 (PNG, TIFF), 32 (float TIFF), 16 or 32 (EXR half/float);
        default: the input's where the format holds it.
    compression : str or int, optional, keyword-only
        PNG zlib level 0-9 (default 1), EXR method (default ``zip``).
    jobs, executor, scheduler : keyword-only
        How a batch runs (:func:`envtool.batch.run_tasks`).
    progress : bool, keyword-only
        A progress bar on stderr when it is a terminal.

    Returns
    -------
    NormalsReport

    Raises
    ------
    ParameterError
        A bad option; nothing is read or written.
    InvalidInputError, ImageIOError
        With one input: it is unusable or the output cannot be written.

    Notes
    -----
    Without ``renormalize`` and with a three-channel input and output, the
    stored values are only flipped (``g' = 1 - g``) and requantised: at the
    same bit depth every code of every channel is exact (8-bit:
    ``g' = 255 - g``), and flipping twice gives the input back.
    """

    settings = _validate(
        output,
        source=source,
        target=source if target is None else target,
        renormalize=renormalize,
        channels=channels,
        bits=bits,
        compression=compression,
    )
    paths = input_paths(inputs, "normal map")
    output = os.fspath(output)
    if len(paths) == 1 and "{stem}" not in output:
        return NormalsReport([convert_file(paths[0], output, settings, progress=progress)], [])
    pairs = batch_pairs(paths, output)
    outcomes = run_file_batch(
        _convert_one,
        pairs,
        settings,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        progress=progress,
        label="normals",
    )
    return NormalsReport(*split_outcomes(pairs, outcomes))


def _convert_one(source: str, output: str, settings: NormalsSettings) -> NormalsResult:
    """One batch item (module level, so that workers can unpickle it)."""
    return convert_file(source, output, settings)


def convert_file(
    source: str,
    output: str,
    settings: NormalsSettings,
    *,
    progress: bool = False,
) -> NormalsResult:
    """Convert one normal map with validated ``settings``; writes nothing on failure."""
    import numpy as np

    from envtool.batch import Progress
    from envtool.core.normals import encoding
    from envtool.io.atomic import check_writable, refuse_overwriting_inputs
    from envtool.io.images import read_image, write_image
    from envtool.io.probe import image_shape
    from envtool.pipelines.limits import refuse_if_too_big

    started = time.perf_counter()
    s = settings
    refuse_overwriting_inputs([output], [source])
    check_writable(output)
    shape = image_shape(source)
    bar = Progress(3, label="normals", enabled=None if progress else False)
    if shape is not None:
        rows, cols, nch = shape
        # the decoded image, a float working copy, the stored output
        refuse_if_too_big(
            rows * cols * (8 * nch + 16),
            f"converting this {cols} x {rows} map",
            path=source,
            error_class=InvalidInputError,
        )
        if rows * cols < _PROGRESS_TEXELS:
            bar.enabled = False

    image = read_image(source, colorspace="data")
    pixels = image.pixels
    H, W, nch = pixels.shape
    # two channels are x and y (BC5-style), whatever a reader took the second for
    alpha = image.alpha_channel if nch != 2 else None
    colour = [c for c in range(nch) if c != alpha]
    if len(colour) < 2:
        raise InvalidInputError(
            f"a normal map needs 2 or 3 colour channels, this image has {len(colour)}",
            path=source,
        )
    two_channel = len(colour) == 2 or not pixels[..., colour[2]].any()
    bits = s.bits if s.bits is not None else _default_bits(output, image)
    bar.advance()

    flip = encoding.convention_flip_needed(s.source, s.target)
    xy = pixels[..., colour[:2]]
    if two_channel:
        normals = encoding.reconstruct_z(xy)
        length_error = 0.0
    else:
        stored = pixels[..., colour[:3]]
        lengths = np.sqrt(np.einsum("...k,...k->...", 2 * stored - 1, 2 * stored - 1))
        length_error = float(np.abs(lengths - 1).max())
        del lengths
        normals = None
    if normals is not None or s.renormalize:
        if normals is None:
            normals = encoding.decode_normals(pixels[..., colour[:3]]).astype(np.float32)
        if flip:
            np.negative(normals[..., 1], out=normals[..., 1])
        out = encoding.encode_normals(normals, out=normals)
    else:
        out = np.array(pixels[..., colour[:3]], dtype=np.float32)
        if flip:
            encoding.flip_green(out, out=out)
    if s.channels == "rg":
        out[..., 2] = 0
    if alpha is not None and s.channels == "rgb" and not output.lower().endswith((".jpg", ".jpeg")):
        out = np.concatenate([out, pixels[..., alpha : alpha + 1]], axis=-1)
    del pixels, image
    bar.advance()
    write_image(output, out, bits=bits, colorspace="data", compression=s.compression)
    bar.advance()
    bar.close()
    return NormalsResult(
        input=str(source),
        output=str(output),
        width=W,
        height=H,
        source=s.source,
        target=s.target,
        flipped_green=flip,
        renormalized=s.renormalize,
        input_channels="rg" if two_channel else "rgb",
        channels=s.channels,
        bits=bits,
        compression=s.compression,
        max_length_error=length_error,
        seconds=time.perf_counter() - started,
    )


def _default_bits(output: str, image) -> int:
    """The input's bit depth where the output format holds it (float stays float)."""
    ext = Path(output).suffix.lower()
    if image.is_float:
        return {".exr": 16 if image.bits == 16 else 32, ".tif": 32, ".tiff": 32}.get(
            ext, max(_BITS[ext])
        )
    if image.bits in _BITS[ext] and not (ext == ".exr"):
        return image.bits
    return 32 if ext == ".exr" else max(b for b in _BITS[ext] if b <= 16)
