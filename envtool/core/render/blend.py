"""Alpha compositing: the "over" operator and back-to-front ordering.

Two forms of "over" live here, and they are not the same operator:

* :func:`over` is OpenGL's straight-alpha blend
  (``glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA)`` applied to all four
  channels with a separate alpha rule): *straight* (non-premultiplied) colour,
  ``C = a_s C_s + (1 - a_s) C_d`` and the alpha rule
  ``a = a_s a_d + (1 - a_s) a_d``, which simplifies to ``a = a_d``: the
  destination keeps its alpha. Over an opaque destination (the usual case, and
  every case in envtool's previews, whose background is opaque) this is the
  correct result.
* :func:`over_premultiplied` is Porter and Duff's "over" on *premultiplied*
  (associated) colour: ``C = C_s + (1 - a_s) C_d``, ``a = a_s + (1 - a_s) a_d``.
  It is associative and correct for any destination alpha.

Over an opaque destination (``a_d = 1``) the two agree: ``over(top, bottom)``
equals ``over_premultiplied(premultiply(top), bottom)`` in every channel. Over a
translucent destination they differ in alpha (``a_d`` versus
``a_s + (1 - a_s) a_d``) and, since straight colour is then weighted wrongly, in
colour too.

Transparent primitives must be drawn back to front: "over" is not commutative
(a red and a green box at alpha 0.75 over white give (0.25, 0.8125, 0.0625) one way and
(0.8125, 0.25, 0.0625) the other). :func:`back_to_front_order` gives the order,
:func:`composite_layers` composites whole RGBA layers in that order and
:func:`composite_fragments` composites scattered RGBA fragments (lines, points,
labels) onto an image, each pixel in its own back-to-front order.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "over",
    "over_premultiplied",
    "back_to_front_order",
    "composite_layers",
    "composite_fragments",
]


def _rgba(values, name: str) -> np.ndarray:
    array = np.asarray(values)
    if not np.issubdtype(array.dtype, np.floating):
        array = array.astype(np.float32)
    if array.ndim < 1 or array.shape[-1] != 4:
        raise ValueError(f"{name} must be RGBA with 4 channels last, got shape {array.shape}")
    return array


def over(top, bottom) -> np.ndarray:
    """Straight-alpha "over": OpenGL's blend, the destination keeping its alpha.

    Parameters
    ----------
    top : array_like, shape ``(..., 4)``, float
        Source ``(R_s, G_s, B_s, a_s)``: straight (not premultiplied) colour,
        linear light, alpha in ``[0, 1]``.
    bottom : array_like, shape ``(..., 4)``, float
        Destination ``(R_d, G_d, B_d, a_d)``, straight colour. Broadcasts
        against ``top``.

    Returns
    -------
    ndarray, shape ``broadcast(top, bottom)``, float32
        ``(a_s C_s + (1 - a_s) C_d, a_s a_d + (1 - a_s) a_d)`` per channel.

    Notes
    -----
    Colour: ``C' = a_s C_s + (1 - a_s) C_d``. Alpha:
    ``a' = a_s a_d + (1 - a_s) a_d`` (which is ``a_d``). The result is exact
    only over an opaque destination; for a translucent one use
    :func:`over_premultiplied` on premultiplied colour.

    Examples
    --------
    Worked example: red at 0.75 over white is (1, 0.25, 0.25); green at
    0.75 over that is (0.25, 0.8125, 0.0625).

    >>> red, green, white = (1, 0, 0, 0.75), (0, 1, 0, 0.75), (1, 1, 1, 1)
    >>> over(green, over(red, white)).tolist()
    [0.25, 0.8125, 0.0625, 1.0]
    """
    source = _rgba(top, "top")
    destination = _rgba(bottom, "bottom")
    dtype = np.result_type(source.dtype, destination.dtype, np.float32)
    source = source.astype(dtype, copy=False)
    destination = destination.astype(dtype, copy=False)
    a_s = source[..., 3:4]
    a_d = destination[..., 3:4]
    colour = a_s * source[..., :3] + (1 - a_s) * destination[..., :3]
    alpha = a_s * a_d + (1 - a_s) * a_d
    return np.concatenate([colour, alpha], axis=-1).astype(np.float32)


def over_premultiplied(top, bottom) -> np.ndarray:
    """Porter-Duff "over" on premultiplied (associated-alpha) colour.

    Parameters
    ----------
    top, bottom : array_like, shape ``(..., 4)``, float
        Premultiplied ``(a R, a G, a B, a)``, linear light; they broadcast.

    Returns
    -------
    ndarray, shape ``broadcast(top, bottom)``, float32
        ``top + (1 - a_s) bottom`` in all four channels.

    Notes
    -----
    ``C' = C_s + (1 - a_s) C_d`` and ``a' = a_s + (1 - a_s) a_d``. The operator
    is associative: ``A over (B over C) == (A over B) over C``.

    References
    ----------
    T. Porter, T. Duff, "Compositing digital images", SIGGRAPH 1984.
    """
    source = _rgba(top, "top")
    destination = _rgba(bottom, "bottom")
    dtype = np.result_type(source.dtype, destination.dtype, np.float32)
    source = source.astype(dtype, copy=False)
    destination = destination.astype(dtype, copy=False)
    return (source + (1 - source[..., 3:4]) * destination).astype(np.float32)


def back_to_front_order(depths) -> np.ndarray:
    """Drawing order of transparent primitives: farthest first.

    Parameters
    ----------
    depths : array_like, shape ``(n,)``, float
        Distance of each primitive from the camera (larger is farther).

    Returns
    -------
    ndarray of intp, shape ``(n,)``
        Indices into ``depths``, farthest first. Ties keep the order in which
        the primitives were given (a stable sort), so the result is the same on
        every run. NaN depths are drawn first (as if infinitely far).
    """
    d = np.asarray(depths, dtype=np.float64).reshape(-1)
    key = np.where(np.isnan(d), np.inf, d)
    return np.argsort(-key, kind="stable")


def composite_layers(layers, depths, background) -> np.ndarray:
    """Composite full-frame straight-alpha RGBA layers back to front with :func:`over`.

    Parameters
    ----------
    layers : array_like, shape ``(n, H, W, 4)``, float
        Straight-alpha RGBA layers, linear light.
    depths : array_like, shape ``(n,)``
        Distance of each layer from the camera.
    background : array_like, shape ``(H, W, 4)`` or broadcastable, float
        The destination; opaque for an exact result (see :func:`over`).

    Returns
    -------
    ndarray, shape ``(H, W, 4)``, float32
    """
    stack = _rgba(layers, "layers")
    result = np.broadcast_to(_rgba(background, "background"), stack.shape[1:]).astype(np.float32)
    for index in back_to_front_order(depths):
        result = over(stack[index], result)
    return result


def composite_fragments(image, rows, cols, colours, depths) -> np.ndarray:
    """Composite scattered straight-alpha fragments onto an image, back to front.

    Parameters
    ----------
    image : array_like, shape ``(H, W, 4)``, float
        Straight-alpha destination (opaque for an exact result).
    rows, cols : array_like of int, shape ``(n,)``
        Pixel of each fragment; fragments outside the image are dropped.
    colours : array_like, shape ``(n, 4)``, float
        Straight-alpha RGBA of each fragment.
    depths : array_like, shape ``(n,)``, float
        Distance from the camera; at each pixel the fragments are applied
        farthest first, ties in the order given.

    Returns
    -------
    ndarray, shape ``(H, W, 4)``, float32
        A new image; every pixel is the exact sequence of :func:`over`
        operations of its fragments in back-to-front order.

    Notes
    -----
    Fragments are sorted by (pixel, depth descending, submission order); the
    k-th fragment of every pixel is applied in pass k, so each pass touches
    each pixel at most once and the result equals a sequential loop.
    """
    result = np.array(_rgba(image, "image"), dtype=np.float32, copy=True)
    height, width = result.shape[:2]
    r = np.asarray(rows, dtype=np.int64).reshape(-1)
    c = np.asarray(cols, dtype=np.int64).reshape(-1)
    rgba = _rgba(colours, "colours").reshape(-1, 4).astype(np.float32)
    d = np.asarray(depths, dtype=np.float64).reshape(-1)
    if not (r.size == c.size == rgba.shape[0] == d.size):
        raise ValueError("rows, cols, colours and depths must have the same length")
    keep = (r >= 0) & (r < height) & (c >= 0) & (c < width)
    r, c, rgba, d = r[keep], c[keep], rgba[keep], d[keep]
    if r.size == 0:
        return result
    pixel = r * width + c
    d = np.where(np.isnan(d), np.inf, d)
    order = np.lexsort((np.arange(pixel.size), -d, pixel))
    pixel, rgba = pixel[order], rgba[order]
    starts = np.flatnonzero(np.r_[True, pixel[1:] != pixel[:-1]])
    group_start = np.repeat(starts, np.diff(np.r_[starts, pixel.size]))
    rank = np.arange(pixel.size) - group_start
    flat = result.reshape(-1, 4)
    for k in range(int(rank.max()) + 1):
        sel = rank == k
        flat[pixel[sel]] = over(rgba[sel], flat[pixel[sel]])
    return result
