"""Cube maps in files: six face files, or one cross or strip image.

A cube on disk is one of

- six face files in one folder named ``{prefix}{sep}{face}`` or ``{face}`` with
  any naming of :data:`envtool.core.conventions.FACE_NAMINGS` (``px``, ``posx``,
  ``pos_x``, ``+x``, ``right ... back``, ``rt ... bk``) and any extension the image
  I/O reads; :func:`envtool.io.cube_faces.find_face_sets` is the one place that
  finds them (``check``'s discovery and :func:`read_cube` of a folder both use it);
- a path template containing ``{face}`` (``sky/{face}.exr``), filled with each
  naming's tokens in turn;
- one image in a layout of :mod:`envtool.core.cube.layouts` (``hcross``, ``vcross``,
  ``hstrip``, ``vstrip``), named explicitly or recognised by its aspect ratio.

In memory it is a float32 ``(6, N, N, C)`` array in face order.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from envtool.core.conventions import FACE_TOKENS
from envtool.core.cube import layouts as _layouts
from envtool.errors import InvalidInputError, ParameterError
from envtool.io import images
from envtool.io.atomic import atomic_path
from envtool.io.cube_faces import (
    IMAGE_EXTENSIONS,
    FaceSet,
    cube_face_paths,
    face_spec_paths,
    find_face_sets,
)

__all__ = [
    "CubeImage",
    "FaceSet",
    "IMAGE_EXTENSIONS",
    "cube_face_paths",
    "face_spec_paths",
    "find_face_sets",
    "read_cube",
    "write_cube",
    "FaceWriter",
    "face_writer",
]

#: ``"faces"`` (six files) or one of the single-image layouts.
CUBE_LAYOUTS = ("faces", *_layouts.LAYOUTS)


@dataclass
class CubeImage:
    """A cube map read from files.

    Attributes
    ----------
    faces : numpy.ndarray, shape (6, N, N, C), float32
        Faces in face order (px nx py ny pz nz), oriented by the face table;
        colour decoded as :func:`envtool.io.images.read_image` does.
    channel_names : tuple of str
    alpha_channel : int or None
    bits : int
        Bits per sample of the files (the largest, if the faces differ).
    is_float : bool
        True if any face file is a float file.
    paths : tuple of str
        The files read, in face order (one entry for a single-image layout).
    layout : str
        ``"faces"`` or the layout of the single image.
    colorspace : str
        What was decoded (``"srgb"``, ``"linear"`` or ``"data"``), of the first file.
    """

    faces: np.ndarray
    channel_names: tuple
    alpha_channel: int | None
    bits: int
    is_float: bool
    paths: tuple
    layout: str
    colorspace: str

    @property
    def size(self) -> int:
        return int(self.faces.shape[1])


def _check_layout(layout: str | None) -> None:
    if layout is not None and layout not in CUBE_LAYOUTS:
        raise ParameterError(
            f"unknown cube layout {layout!r}; use one of {', '.join(CUBE_LAYOUTS)}"
        )


def read_cube(
    spec: str | os.PathLike,
    *,
    colorspace: images.Colorspace = "auto",
    layout: str | None = None,
) -> CubeImage:
    """Read a cube map from a folder, a ``{face}`` template or one layout image.

    Parameters
    ----------
    spec : str or os.PathLike
        A folder with six face files, a path containing ``{face}``, or one
        image file in a cross or strip layout.
    colorspace : {"auto", "srgb", "linear", "data"}, keyword-only
        Passed to :func:`envtool.io.images.read_image` for every file.
    layout : {None, "faces", "hcross", "vcross", "hstrip", "vstrip"}, keyword-only
        For a single image: its layout (None: by aspect ratio). ``"faces"``
        insists on six files.

    Returns
    -------
    CubeImage

    Raises
    ------
    InvalidInputError
        Missing faces (named), more than one file for a face, faces of
        different sizes or channel counts, non-square faces, or an image whose
        aspect ratio matches no layout (or not the one asked for).
    ImageIOError
        A file cannot be read (missing, corrupt, truncated, empty).
    ParameterError
        Unknown ``layout`` or ``colorspace``.
    """
    _check_layout(layout)
    text = os.fspath(spec)
    if "{face}" in text or os.path.isdir(text):
        if layout not in (None, "faces"):
            raise ParameterError(
                f"{text}: --layout {layout} names a single image, but this is a "
                + ("{face} template" if "{face}" in text else "folder")
            )
        return _read_faces(cube_face_paths(text), colorspace)
    if layout == "faces":
        raise InvalidInputError(
            "six face files were asked for (layout 'faces'), but this is one file; give a "
            "folder or a {face} template",
            path=text,
        )
    image = images.read_image(text, colorspace=colorspace)
    h, w = image.pixels.shape[:2]
    chosen = layout or _layouts.layout_from_shape(h, w)
    if chosen is None:
        raise InvalidInputError(
            f"the image is {w}x{h}, an aspect ratio that matches no cube layout "
            "(hcross 4:3, vcross 3:4, hstrip 6:1, vstrip 1:6); give six face files instead",
            path=text,
        )
    try:
        faces = _layouts.unpack_layout(image.pixels, chosen)
    except InvalidInputError as exc:
        raise InvalidInputError(exc.message, path=text) from None
    return CubeImage(
        np.ascontiguousarray(faces, dtype=np.float32),
        tuple(image.channel_names),
        image.alpha_channel,
        int(image.bits),
        bool(image.is_float),
        (text,),
        chosen,
        image.colorspace,
    )


def _read_faces(paths: list[str], colorspace: str) -> CubeImage:
    first = None
    faces = None
    bits, is_float = 0, False
    for f, path in enumerate(paths):
        image = images.read_image(path, colorspace=colorspace)
        h, w, c = image.pixels.shape
        if h != w:
            raise InvalidInputError(
                f"a cube face must be square; this {FACE_TOKENS[f]} face is {w}x{h}", path=path
            )
        if first is None:
            first = image
            faces = np.empty((6, h, w, c), dtype=np.float32)
        elif h != faces.shape[1] or c != faces.shape[3]:
            mine, theirs = (
                (f"{w}x{h}", f"{faces.shape[1]}x{faces.shape[1]}")
                if h != faces.shape[1]
                else (f"{c} channels", f"{faces.shape[3]} channels")
            )
            raise InvalidInputError(
                f"cube faces differ: this {FACE_TOKENS[f]} face is {mine}, but "
                f"{Path(first.path).name} is {theirs}; all six must match",
                path=path,
            )
        faces[f] = image.pixels
        bits = max(bits, int(image.bits))
        is_float = is_float or bool(image.is_float)
    return CubeImage(
        faces,
        tuple(first.channel_names),
        first.alpha_channel,
        bits,
        is_float,
        tuple(paths),
        "faces",
        first.colorspace,
    )


def write_cube(
    spec: str | os.PathLike,
    faces: np.ndarray,
    *,
    layout: str = "faces",
    bits: int | None = None,
    float_type: str = "half",
    compression: str | None = None,
    colorspace: images.Colorspace = "auto",
    alpha_channel: int | None = None,
) -> list[str]:
    """Write a cube map as six face files or as one image in a layout.

    Parameters
    ----------
    spec : str or os.PathLike
        For ``layout="faces"``: a path with ``{face}`` (replaced by ``px`` ...
        ``nz``); without ``{face}``, ``_{face}`` goes before the extension.
        Otherwise the one image file.
    faces : array_like, shape ``(6, N, N, C)``
        Faces in face order, float (linear colour or data).
    layout : {"faces", "hcross", "vcross", "hstrip", "vstrip"}, keyword-only
    bits, float_type, compression, colorspace, alpha_channel : keyword-only
        Passed to :func:`envtool.io.images.write_image` for every file.

    Returns
    -------
    list of str
        The files written, in face order (one entry for a layout image).

    Raises
    ------
    InvalidInputError
        ``faces`` is not ``(6, N, N, C)``.
    ImageIOError, ParameterError
        As :func:`envtool.io.images.write_image`; then no file of this call is
        left behind.

    Notes
    -----
    The six faces are written to temporary files beside their targets and
    renamed into place only when all six are written: if one fails, nothing is
    renamed, the temporary files are removed, and files already at the target
    paths are left as they were.
    """
    _check_layout(layout)
    f = np.asarray(faces)
    if f.ndim != 4 or f.shape[0] != 6 or f.shape[1] != f.shape[2] or f.shape[1] < 1:
        raise InvalidInputError(f"cube faces must have shape (6, N, N, C); got {tuple(f.shape)}")
    options = dict(
        bits=bits,
        float_type=float_type,
        compression=compression,
        colorspace=colorspace,
        alpha_channel=alpha_channel,
    )
    if layout != "faces":
        target = os.fspath(spec)
        images.write_image(target, _layouts.pack_layout(f, layout), **options)
        return [target]
    with face_writer(spec, **options) as writer:
        for face in range(6):
            writer.write(face, f[face])
    return writer.paths


class FaceWriter:
    """The six faces of :func:`face_writer`, each encoded on a thread once handed over."""

    def __init__(self, paths, temporaries, options, pool, start_after):
        self.paths = paths
        self._temporaries = temporaries
        self._options = options
        self._pool = pool
        self._start_after = start_after
        self._futures: dict[int, object] = {}
        self._lock = threading.Lock()

    def write(self, face: int, pixels: np.ndarray) -> None:
        """Encode face ``face`` (0-5, face order) from ``pixels`` ``(N, N, C)``.

        Safe to call from any thread; ``pixels`` must not change until the
        writer's block ends.
        """
        with self._lock:
            if face in self._futures:
                raise ParameterError(f"face {face} of {self.paths[face]} was handed over twice")
            self._futures[face] = self._pool.submit(self._encode, face, pixels)

    def _encode(self, face: int, pixels: np.ndarray) -> None:
        if self._start_after is not None:
            self._start_after()
        images.write_image(self._temporaries[face], pixels, **self._options)

    def _wait(self) -> None:
        # every face's outcome, the first failure raised (in face order)
        for face in sorted(self._futures):
            self._futures[face].result()


@contextlib.contextmanager
def face_writer(
    spec: str | os.PathLike,
    *,
    threads: int | None = None,
    start_after: Callable[[], None] | None = None,
    **options,
) -> Iterator[FaceWriter]:
    """Write six face files as the faces become ready: all six, or none.

    Parameters
    ----------
    spec : str or os.PathLike
        As :func:`write_cube` with ``layout="faces"``.
    threads : int, optional
        Encoder threads (default: :func:`envtool.core._shared.parallel.worker_count`,
        at most 6). The encoders (OpenImageIO, zlib) release the GIL.
    start_after : callable, optional
        Called on an encoder thread before each face is encoded: a conversion
        whose source is still decoding passes a wait for the decoding to end,
        so that the encoders take the core the decoder leaves, not one the
        lookups need.
    **options
        Passed to :func:`envtool.io.images.write_image` for every face.

    Yields
    ------
    FaceWriter
        ``writer.write(face, pixels)`` hands a face over; ``writer.paths``
        are the six files, in face order.

    Notes
    -----
    Each face goes to a temporary file beside its target. When the block ends
    without an error and every face has been written, the six are renamed into
    place. If the block raises, a face fails to encode, or a face was never
    handed over, the faces not yet started are dropped, nothing is renamed,
    the temporary files are removed, and files already at the target paths
    are left as they were.
    """
    from concurrent.futures import ThreadPoolExecutor

    from envtool.core._shared.parallel import worker_count

    paths = face_spec_paths(spec)
    workers = max(1, min(6, threads if threads is not None else worker_count()))
    with contextlib.ExitStack() as stack:
        temporaries = [stack.enter_context(atomic_path(path)) for path in paths]
        pool = stack.enter_context(ThreadPoolExecutor(max_workers=workers))
        writer = FaceWriter(paths, temporaries, options, pool, start_after)
        try:
            yield writer
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
        writer._wait()
        missing = [paths[face] for face in range(6) if face not in writer._futures]
        if missing:
            raise ParameterError(f"no pixels were handed over for {', '.join(missing)}")
