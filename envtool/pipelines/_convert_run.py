"""One ``convert`` job from a path to files written: read, resample, tone, write, check."""

from __future__ import annotations

import contextlib

import numpy as np

from envtool.core._shared.arrays import FLOAT32_MAX, count_nonfinite, fix_nonfinite
from envtool.core.cube import projections
from envtool.errors import InvalidInputError, ParameterError
from envtool.pipelines import _convert_plan as plan
from envtool.pipelines._convert_plan import CUBE_LAYOUTS

#: pixels toned per block (bounds the temporaries whatever the output size)
_TONE_BLOCK = 1 << 18
#: output extensions that keep 16 bits from a 16-bit integer input
_SIXTEEN_BIT = (".png", ".tif", ".tiff")


def run(input: str, output: str, o, progress=None):
    """Convert ``input`` to ``output`` with the options ``o``; see ``convert``."""
    # an image still decoding stops when the conversion fails or is interrupted,
    # then the faces being written early are dropped
    with contextlib.ExitStack() as writing, contextlib.ExitStack() as open_streams:
        return _run(input, output, o, progress, open_streams, writing)


def _run(
    input: str,
    output: str,
    o,
    progress,
    open_streams: contextlib.ExitStack,
    writing: contextlib.ExitStack,
):
    from envtool.core.cube.seams import check_cube_seams
    from envtool.io import cubes, images
    from envtool.io.atomic import check_writable, refuse_overwriting_inputs
    from envtool.pipelines.convert import CLIP_WARNING_FRACTION, ConvertResult

    container = plan.is_container(output)
    if o.target is not None:
        plan.check_output_template(output, o.target)
    if container:
        plan.check_container_options(output, o)
    else:
        if o.mips:
            raise ParameterError(
                f"-o {output}: --mips needs a .ktx2 or .dds output (a cube map container)"
            )
        images.check_write_options(
            output,
            bits=o.bits,
            float_type=o.float_type,
            compression=o.compression,
            colorspace=o.colorspace,
        )
    check_writable(output)

    # ---- read
    source = o.source
    if source == "auto" and plan.is_face_spec(input):
        source = "faces"
    stream = None  # an image file still decoding, for lat-long sources
    if source in CUBE_LAYOUTS:
        layout = None if source == "faces" else source
        cube = cubes.read_cube(input, colorspace=o.colorspace, layout=layout)
        pixels, alpha = cube.faces, cube.alpha_channel
        in_bits, in_float = cube.bits, cube.is_float
        input_paths = [str(p) for p in cube.paths]
        sample = "float" if cube.bits == 32 else "half-float" if in_float else f"{in_bits}-bit"
        input_format = f"{sample} cube ({cube.layout}), {pixels.shape[-1]} channel(s)"
        always_finite = not in_float
        del cube
    else:
        # a Radiance file may still be decoding: the rows are waited for where used
        stream = open_streams.enter_context(images.stream_image(input, colorspace=o.colorspace))
        image = stream.image
        if source == "auto":
            source = plan.detect_source(input, image.pixels.shape[:2])
        if source in CUBE_LAYOUTS:
            from envtool.core.cube import layouts

            pixels = layouts.unpack_layout(stream.finish().pixels, source)
            stream = None  # the layout image goes, its faces stay
            open_streams.pop_all()  # (it is read: nothing to stop)
        else:
            plan.check_aspect(input, source, image.pixels.shape[:2])
            pixels = image.pixels
        alpha = image.alpha_channel
        in_bits, in_float = image.bits, image.is_float
        input_paths = [input]
        input_format = image.file_format
        always_finite = image.always_finite
        del image  # the pixels live on in ``pixels`` only, and go once resampled
    is_cube_in = source in CUBE_LAYOUTS
    shape = tuple(pixels.shape[1:3] if is_cube_in else pixels.shape[:2])
    channels = int(pixels.shape[-1])
    fixed = 0
    if stream is not None and not always_finite:
        stream.finish()
    if not always_finite and count_nonfinite(pixels):
        fixed = int(np.count_nonzero((~np.isfinite(pixels)).any(axis=-1)))
        if not o.fix_nonfinite:
            raise InvalidInputError(
                f"{fixed} pixel(s) are NaN or infinite; pass --fix-nonfinite to replace them "
                "(NaN by the channel's mean, +-inf by its largest or smallest finite value)",
                path=input,
            )
        pixels = fix_nonfinite(pixels)

    # ---- everything about the output, before any resampling
    target = "faces" if container else o.target or ("latlong" if is_cube_in else "faces")
    plan.check_output_template(output, target)
    if target in CUBE_LAYOUTS:
        plan.check_cube_convention(o.latlong_convention)
    out_paths = [output] if container else None
    if out_paths is None:
        out_paths = cubes.face_spec_paths(output) if target == "faces" else [output]
    write_options = dict(
        bits=_output_bits(o.bits, output, in_bits, in_float),
        float_type=o.float_type,
        compression=o.compression,
        colorspace=o.colorspace,
    )
    if container:
        plan.check_container_channels(output, channels)
        kind, out_bits = "container", 32
    for out in [] if container else out_paths:
        check_writable(out)
        kind, out_bits, _ = images.check_write_options(
            out, **write_options, channels=channels, has_alpha=alpha is not None
        )
    low_dynamic_range = kind in ("png", "jpeg") or (kind == "tiff" and out_bits != 32)
    if o.tonemap is not None and not low_dynamic_range:
        raise ParameterError(
            f"--tonemap {o.tonemap} is for 8/16-bit outputs; {output} stores float, which "
            "keeps the HDR values (use --exposure alone to scale them)",
        )
    refuse_overwriting_inputs(out_paths, input_paths)
    size = o.size or plan.default_size(shape, source, target)
    plan.check_memory(target, size, channels, input_bytes=pixels.nbytes)

    warnings: list[str] = []
    input_seam = None
    if is_cube_in and o.check:
        from envtool.core.check.cube import rule_cube_seams

        verdict = rule_cube_seams(pixels, alpha_channel=alpha)  # finite: fixed above
        if not verdict.passed:
            # the conversion carries a misnamed or rotated face into its output
            input_seam = verdict.message
            warnings.append(f"{input}: the input cube fails its seam check: {input_seam}")

    # ---- resample
    callback = None
    if progress is not None:

        def callback(fraction: float) -> None:
            progress.advance(int(fraction * progress.total) - progress.done)

    rows_ready = None if stream is None else stream.wait_rows
    # Six face files from a source still decoding, stored as computed (no
    # exposure, no tone curve): each face is encoded as soon as it is done, on
    # the core the decoder leaves once it is done, beside the lookups.
    early_writer = None
    stored_as_computed = not (o.exposure or low_dynamic_range)
    if stream is not None and target == "faces" and not container and stored_as_computed:
        early_writer = writing.enter_context(
            cubes.face_writer(
                output,
                threads=1,
                start_after=stream.decoded.wait,
                alpha_channel=alpha,
                **write_options,
            )
        )
    face_done = None if early_writer is None else early_writer.write
    result, filter_used = _resample(
        pixels, source, target, size, o, callback, rows_ready, face_done
    )
    if stream is not None:
        stream.finish()  # every row was read: a truncated file fails here, before writing
        open_streams.pop_all()
    del pixels, stream, rows_ready  # the source goes before the output is written

    # ---- exposure and tone curve
    clipped = _tone(result, alpha, o.exposure, o.tonemap, measure=low_dynamic_range)
    if clipped is not None and o.tonemap is None and clipped > CLIP_WARNING_FRACTION:
        warnings.append(
            f"{output}: {100 * clipped:.1f}% of the texels are above 1 and clip to white in "
            f"this {out_bits}-bit output; lower --exposure, or pass --tonemap reinhard, aces "
            "or agx (or --tonemap clip to accept the clipping)"
        )

    # ---- write, and check what is written meanwhile (the encoders release the GIL)
    from concurrent.futures import ThreadPoolExecutor

    levels = 1
    with ThreadPoolExecutor(max_workers=1) as checker:
        pending_seam = None
        if target in CUBE_LAYOUTS and o.check:
            pending_seam = checker.submit(check_cube_seams, result, alpha_channel=alpha)
        if early_writer is not None:
            writing.close()  # the last faces are encoded, and the six renamed
            written = early_writer.paths
        elif container:
            levels = _write_container(output, result, o)
            written = [output]
        elif target in CUBE_LAYOUTS:
            written = cubes.write_cube(
                output, result, layout=target, alpha_channel=alpha, **write_options
            )
        else:
            images.write_image(output, result, alpha_channel=alpha, **write_options)
            written = [output]
        seam = None if pending_seam is None else pending_seam.result().as_dict()
    if seam is not None and not seam["passed"]:
        warnings.append(f"{output}: seam check failed{_blame(seam)}: {seam_summary(seam)}")
    is_cube_out = target in CUBE_LAYOUTS
    return ConvertResult(
        input=input,
        output=output,
        inputs=input_paths,
        outputs=[str(p) for p in written],
        input_format=input_format,
        source=source,
        target=target,
        width=int(result.shape[2] if is_cube_out else result.shape[1]),
        height=int(result.shape[1] if is_cube_out else result.shape[0]),
        channels=int(result.shape[-1]),
        filter=o.filter,
        filter_used=filter_used,
        mip_levels=levels,
        latlong_convention=o.latlong_convention,
        exposure=float(o.exposure),
        tonemap=o.tonemap,
        clipped_fraction=None if clipped is None else round(float(clipped), 6),
        nonfinite_fixed=int(fixed),
        seam_check=seam,
        input_seam_check=input_seam,
        warnings=warnings,
    )


def _write_container(output: str, faces: np.ndarray, o) -> int:
    """A .ktx2 or .dds cube map, with a full mip chain for ``--mips``; the level count.

    Each level is the one above it at half the size through ``resize_cube``
    with the area filter: every texel the solid-angle-weighted mean of the 2x2
    texels above it (exact for even sizes), lookups crossing face edges, so
    the chain has no seams.
    """
    from envtool.core.cube.resize import resize_cube

    chain = [faces]
    while o.mips and chain[-1].shape[1] > 1:
        chain.append(resize_cube(chain[-1], max(1, chain[-1].shape[1] // 2), filter="area"))
    float32 = o.float_type == "float" or o.bits == 32
    if output.lower().endswith(".ktx2"):
        from envtool.io.ktx2 import write_ktx2

        write_ktx2(output, chain, float32=float32)
    else:
        from envtool.io.dds import write_dds

        write_dds(output, chain, float32=float32)
    return len(chain)


def _resample(
    pixels, source: str, target: str, size: int, o, callback, rows_ready=None, face_done=None
):
    """The resampled array and the name of the filter that ran (each stage's).

    ``rows_ready``: for a lat-long, sphere or angular ``pixels`` still being
    decoded, :meth:`envtool.io.images.ImageStream.wait_rows`. ``face_done``:
    called with each face of a cube output once it is final
    (:func:`envtool.core.cube.projections.projection_to_cube`).
    """
    from envtool.core.cube.resize import resize_cube

    conv, filter_ = o.latlong_convention, o.filter
    if source in CUBE_LAYOUTS and target in CUBE_LAYOUTS:
        n = pixels.shape[1]
        if size == n:
            return pixels, "none"
        used = projections.choose_filter(filter_, n / size)[0]
        return resize_cube(pixels, size, filter=filter_), used
    if source in CUBE_LAYOUTS:
        n = pixels.shape[1]
        ratio = projections.source_ratio((n, n), "cube", target, size)
        out = projections.cube_to_projection(
            pixels, target, size, filter=filter_, convention=conv, progress=callback
        )
        return out, projections.choose_filter(filter_, ratio)[0]
    shape = pixels.shape[:2]
    if target in CUBE_LAYOUTS:
        ratio = projections.source_ratio(shape, source, "cube", size)
        out = projections.projection_to_cube(
            pixels,
            source,
            size,
            filter=filter_,
            convention=conv,
            progress=callback,
            rows_ready=rows_ready,
            face_done=face_done,
        )
        return out, projections.choose_filter(filter_, ratio)[0]
    if rows_ready is not None:
        rows_ready(shape[0])
    n = projections.default_cube_size(shape, source)
    first = projections.choose_filter(filter_, projections.source_ratio(shape, source, "cube", n))
    faces = projections.projection_to_cube(pixels, source, n, filter=filter_, convention=conv)
    second = projections.choose_filter(
        filter_, projections.source_ratio((n, n), "cube", target, size)
    )
    out = projections.cube_to_projection(
        faces, target, size, filter=filter_, convention=conv, progress=callback
    )
    return out, f"{first[0]} then {second[0]}"


def _tone(result: np.ndarray, alpha, exposure: float, curve, *, measure: bool):
    """Apply the exposure and tone curve in place; the clipped fraction, or None.

    Colour is toned straight (divided by alpha, multiplied back); alpha is
    left alone. The clipped fraction counts texels with a colour channel above 1
    after the exposure, of an 8/16-bit output (``measure``).
    """
    if not measure and not exposure:
        return None
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _tone_blocks(result, alpha, exposure, curve, measure=measure)


def _tone_blocks(result: np.ndarray, alpha, exposure: float, curve, *, measure: bool):
    from envtool.core.colour import tonemap

    flat = result.reshape(-1, result.shape[-1])
    colour = [c for c in range(flat.shape[1]) if c != alpha]
    scale = np.float32(2.0**exposure)
    above = 0
    for start in range(0, flat.shape[0], _TONE_BLOCK):
        block = flat[start : start + _TONE_BLOCK]
        values = block[:, colour]
        if alpha is not None:
            a = block[:, alpha : alpha + 1]
            values = np.where(a > 0, values / np.where(a > 0, a, 1), 0)
        if exposure:
            values = values * scale
            # an exposure never makes a finite texel infinite: it saturates at the float32 range
            np.clip(values, -FLOAT32_MAX, FLOAT32_MAX, out=values)
        if measure:
            above += int(np.count_nonzero((values > 1).any(axis=1)))
            if curve is not None:
                values = tonemap(values, curve=curve)
        if alpha is not None:
            values = values * block[:, alpha : alpha + 1]
        block[:, colour] = values
    return above / max(1, flat.shape[0]) if measure else None


def _output_bits(bits: int | None, output: str, in_bits: int, in_float: bool) -> int | None:
    """``bits``, or else a 16-bit integer input keeps 16 bits in PNG and TIFF output."""
    import os

    if bits is not None:
        return bits
    if not in_float and in_bits == 16 and os.path.splitext(output)[1].lower() in _SIXTEEN_BIT:
        return 16
    return None


def _blame(seam: dict) -> str:
    suspects = seam.get("suspect_faces") or []
    return f" (suspect faces {', '.join(suspects)})" if suspects else ""


def seam_summary(seam: dict) -> str:
    """One line from ``SeamReport.as_dict()``: the worst edge against the threshold."""
    from envtool.core.cube.seams import MIN_CONCLUSIVE_SIZE

    worst = max(seam["edges"], key=lambda e: e["score"])
    text = (
        f"worst edge {worst['name']} score {worst['score']:.2f}, "
        f"threshold {seam['threshold']:g}, 12 edges, 8 corners"
    )
    if not seam["conclusive"]:
        text += f"; faces under {MIN_CONCLUSIVE_SIZE} texels are measured, not judged"
    return text
