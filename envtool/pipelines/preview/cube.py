"""``preview cube``: a skybox and a mirror sphere of a cube map from six views, and a verdict."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envtool.errors import InvalidInputError, ParameterError
from envtool.pipelines.preview import common
from envtool.pipelines.report import json_number

__all__ = ["PreviewCubeReport", "preview_cube"]

#: source projections ``--source-projection`` takes
SOURCE_PROJECTIONS = ("auto", "latlong", "sphere", "angular")

#: bytes per view pixel while a view is rendered and compared (measured peak of one
#: 2048-pixel view with a source, rounded up: rays, reflections, radiance, the
#: tone-mapped pair and OpenImageIO's FLIP planes)
_BYTES_PER_VIEW_PIXEL = 160


@dataclass
class PreviewCubeReport:
    """What ``envtool preview cube`` found; ``as_dict()`` is its ``--json``.

    Attributes
    ----------
    cube, against : str or None
        The cube and the source it was compared with.
    size : int
        Width and height of each view.
    exposure_ev : float
        The exposure used, in stops.
    exposure_rule : {"auto", "given"}
        ``"auto"``: from the cube's median luminance (:func:`common.auto_exposure_ev`).
    tonemap : str
    clipped_fraction : float
        Share of the cube views' pixels whose brightest channel the tone curve
        takes to display white (1.0): what the sheet shows as flat white (with
        ``clip`` every value from 1 up, with ``aces`` from 7.24 up).
    views : list of dict
        Per view: name, forward, and with a source ``psnr_db``, ``flip_mean``, ``flip_max``.
    worst_flip_mean : float or None
    max_flip : float or None
    passed : bool
    sheet : str or None
        Where the contact sheet was written.
    sheet_pixels : ndarray or None
        The sheet, ``(H, W, 3)`` uint8 sRGB (not in ``as_dict()``).
    """

    cube: str
    against: str | None
    size: int
    exposure_ev: float
    exposure_rule: str
    tonemap: str
    clipped_fraction: float
    views: list[dict[str, Any]]
    worst_flip_mean: float | None
    max_flip: float | None
    passed: bool
    sheet: str | None
    sheet_pixels: np.ndarray | None = field(default=None, repr=False)

    def as_dict(self) -> dict[str, Any]:
        return {
            "cube": self.cube,
            "against": self.against,
            "size": self.size,
            "exposure_ev": self.exposure_ev,
            "exposure_rule": self.exposure_rule,
            "tonemap": self.tonemap,
            "clipped_fraction": self.clipped_fraction,
            "views": self.views,
            "worst_flip_mean": self.worst_flip_mean,
            "max_flip": self.max_flip,
            "passed": self.passed,
            "sheet": self.sheet,
        }


def _source_projection(shape, projection: str, path: str) -> str:
    height, width = shape[:2]
    if projection not in SOURCE_PROJECTIONS:
        raise ParameterError(
            f"--source-projection {projection!r}: choose one of {', '.join(SOURCE_PROJECTIONS)}"
        )
    if projection != "auto":
        if projection in ("sphere", "angular") and height != width:
            raise InvalidInputError(
                f"a {projection} map must be square, this one is {width}x{height}", path=path
            )
        return projection
    if width == 2 * height:
        return "latlong"
    if width == height:
        raise ParameterError(
            f"--against {path}: a square image may be a sphere map or an angular map; "
            "pass --source-projection sphere or --source-projection angular"
        )
    raise InvalidInputError(
        f"cannot tell the projection of a {width}x{height} image (a lat-long map is 2:1); "
        "pass --source-projection",
        path=path,
    )


def preview_cube(
    cube: str | os.PathLike,
    *,
    against: str | os.PathLike | None = None,
    source_projection: str = "auto",
    latlong_convention: str = "cmft",
    max_flip: float | None = None,
    exposure: float | str | None = "auto",
    tonemap: str = "clip",
    size: int = 512,
    output: str | os.PathLike | None = None,
    make_sheet: bool | None = None,
    progress: common.Progress | None = None,
) -> PreviewCubeReport:
    """Render a cube map as a skybox and a mirror sphere from six views, maybe against its source.

    Parameters
    ----------
    cube : str or os.PathLike
        Anything :func:`envtool.io.cubes.read_cube` reads: a folder, a ``{face}``
        template or one layout image.
    against : str or os.PathLike, optional
        The lat-long, sphere or angular map the cube was made from: the same views
        are rendered straight from it and compared (PSNR of display values, FLIP).
    source_projection : {"auto", "latlong", "sphere", "angular"}
        Projection of ``against`` (auto: a 2:1 image is lat-long).
    latlong_convention : str
        Orientation of a lat-long ``against`` (``envtool.core.conventions``).
    max_flip : float, optional
        A gate: ``passed`` is False when the mean FLIP of any view is above it.
    exposure : float, "auto" or None
        Stops before tone mapping; "auto" (or None) exposes the cube's median
        luminance to middle grey (:func:`envtool.pipelines.preview.common.auto_exposure_ev`).
    tonemap : {"clip", "reinhard", "aces", "agx"}
        Display curve, the one ``envtool convert`` uses
        (:func:`envtool.core.colour.tonemap`): clip, Reinhard et al. 2002,
        Narkowicz's ACES fit, or Sobotka's AgX.
    size : int
        Width and height of each view, 16 to 4096.
    output : str or os.PathLike, optional
        Write the contact sheet here (PNG); refused when it is one of the inputs.
    make_sheet : bool, optional
        Compose the sheet (into ``report.sheet_pixels``) without writing it;
        default: when ``output`` is given.
    progress : callable, optional
        ``progress(done, total)`` after each view.

    Returns
    -------
    PreviewCubeReport

    Notes
    -----
    The cube is sampled bilinearly with the seamless filtering of GPU cube maps
    (``pad_cube(..., mode="gpu")``: texels of the adjacent face across edges, the
    mean of three at corners). Each view is rendered, compared and placed in the
    sheet before the next, so memory grows with one view, not six.
    """
    from envtool.core.colour import tonemap as tone_curve
    from envtool.core.conventions import get_latlong_convention
    from envtool.core.cube.sampling import pad_cube, sample_cube, sample_projection
    from envtool.core.render import scene as render
    from envtool.io.cubes import read_cube
    from envtool.io.sheets import SheetCanvas, flip_error

    cube_name = os.fspath(cube)
    source_name = None if against is None else os.fspath(against)
    size = common.check_size(size)
    given_ev = common.check_exposure(exposure)
    tonemap = common.check_tonemap(tonemap)
    if max_flip is not None and not 0 <= float(max_flip) <= 1:
        raise ParameterError(f"--max-flip {max_flip}: give a FLIP value between 0 and 1")
    if max_flip is not None and against is None:
        raise ParameterError("--max-flip needs --against SOURCE (there is nothing to compare with)")
    compare = against is not None
    per_view = 3 if compare else 1
    views_shown = render.PREVIEW_VIEWS
    if make_sheet is None:
        make_sheet = output is not None
    sheet_bytes = SheetCanvas.estimate_bytes(len(views_shown) * per_view, size, size)
    common.check_memory(
        size * size * _BYTES_PER_VIEW_PIXEL + (sheet_bytes if make_sheet else 0),
        f"preview cube --size {size}",
    )
    cube_inputs = _cube_files(cube_name)
    common.check_output(output, [*cube_inputs, source_name])

    faces = common.as_rgb(np.asarray(read_cube(cube).faces, dtype=np.float32))
    padded = pad_cube(faces, 2, mode="gpu")
    exposure_ev = common.auto_exposure_ev(faces) if given_ev is None else given_ev

    def cube_lookup(d):
        return sample_cube(faces, d, padded=padded)

    source_lookup = None
    if compare:
        from envtool.io.images import read_image

        image = common.as_rgb(read_image(against).pixels)
        projection = _source_projection(image.shape, source_projection, source_name)
        convention = get_latlong_convention(latlong_convention)

        def source_lookup(d):
            return sample_projection(image, projection, d, convention=convention)

    canvas = None
    if make_sheet:
        title = f"envtool preview cube {cube_name}" + (
            f" --against {source_name}" if compare else ""
        )
        title += f"  (exposure {exposure_ev:+.2f} EV, {tonemap})"
        canvas = SheetCanvas(
            len(views_shown) * per_view,
            size,
            size,
            columns=len(views_shown) if compare else 3,
            title=title,
        )

    views = []
    clipped = 0
    for index, view in enumerate(views_shown):
        camera = render.view_camera(view, size=size)
        shown = tone_curve(
            render.render_mirror_sphere(cube_lookup, camera).radiance,
            curve=tonemap,
            exposure_ev=exposure_ev,
        )
        brightest = np.maximum(np.maximum(shown[..., 0], shown[..., 1]), shown[..., 2])
        clipped += int(np.count_nonzero(brightest >= 1.0))
        record: dict[str, Any] = {"view": view.name, "forward": list(view.forward)}
        if canvas is not None:
            canvas.place(index, shown, f"{view.name}: cube")
        if source_lookup is not None:
            reference = tone_curve(
                render.render_mirror_sphere(source_lookup, camera).radiance,
                curve=tonemap,
                exposure_ev=exposure_ev,
            )
            flip_mean, flip_max, flip_map = flip_error(reference, shown)
            psnr = render.psnr_db(reference, shown)
            record.update(
                psnr_db=json_number(round(psnr, 6)),
                flip_mean=json_number(round(flip_mean, 6)),
                flip_max=json_number(round(flip_max, 6)),
            )
            if canvas is not None:
                from envtool.io.sheets import magma

                # one column per view: cube, source, FLIP map under each other
                columns = len(views_shown)
                canvas.place(columns + index, reference, f"{view.name}: source")
                psnr_text = "inf" if not np.isfinite(psnr) else f"{psnr:.1f} dB"
                canvas.place(
                    2 * columns + index,
                    magma(flip_map),
                    f"FLIP mean {flip_mean:.4f}, max {flip_max:.3f}; PSNR {psnr_text}",
                    scale_bar=(1.0, "FLIP"),
                )
            del reference, flip_map
        del shown
        views.append(record)
        if progress is not None:
            progress(index + 1, len(views_shown))

    clipped_fraction = round(clipped / (len(views_shown) * size * size), 6)
    worst = max(v["flip_mean"] for v in views) if compare else None
    passed = max_flip is None or (worst is not None and worst <= max_flip)
    if canvas is not None and output is not None:
        canvas.write(output)
    return PreviewCubeReport(
        cube=cube_name,
        against=source_name,
        size=size,
        exposure_ev=exposure_ev,
        exposure_rule="auto" if given_ev is None else "given",
        tonemap=tonemap,
        clipped_fraction=clipped_fraction,
        views=views,
        worst_flip_mean=worst,
        max_flip=max_flip,
        passed=passed,
        sheet=None if output is None else os.fspath(output),
        sheet_pixels=None if canvas is None else canvas.pixels,
    )


def _cube_files(spec: str) -> list[str]:
    """The files a cube spec names (for refusing an output onto one of them)."""
    from envtool.core.conventions import FACE_TOKENS

    if "{face}" in spec:
        return [spec.replace("{face}", token) for token in FACE_TOKENS]
    if os.path.isdir(spec):
        return [os.path.join(spec, name) for name in sorted(os.listdir(spec))]
    return [spec]
