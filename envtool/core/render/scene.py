"""A small deterministic software renderer: camera, mirror sphere, tone mapping.

Pure numpy (no GPU, no threads, no random numbers), so the same input gives
the same bytes on every run. The pieces:

* :class:`Camera` and :func:`camera_rays`: a pinhole camera built with
  :func:`look_at`, one ray through the centre of every pixel (pixel centres at
  +1/2, row 0 at the top, as in :mod:`envtool.core.conventions`).
* :func:`intersect_sphere`, :func:`reflect` and :func:`render_mirror_sphere`:
  a skybox (one environment direction per pixel) and an analytic mirror sphere
  (ray-sphere intersection per pixel, reflection ``r = 2 (n . v) n - v``
  looked up in the same environment): environment mapping (Blinn and Newell 1976).
* :func:`tone_map` and :func:`display_to_srgb8`: exposure in EV, clipping (or an
  ACES fit) to display-linear ``[0, 1]``, then the sRGB curve for 8-bit output.
* :func:`psnr_db`: peak signal-to-noise ratio of two display images.
* :data:`PREVIEW_VIEWS`: the view directions the ``preview cube`` command uses,
  chosen to look straight at cube-map faces, edges and corners (where a seam or
  a mirrored face shows).

The environment is passed in as a *lookup* function ``directions (..., 3) ->
radiance (..., C)``, for instance ``lambda d: sample_cube(faces, d)``, so this
module does not depend on how the environment is stored.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from envtool.core._shared.arrays import unit_vectors
from envtool.core.colour import linear_to_srgb

__all__ = [
    "Camera",
    "look_at",
    "camera_rays",
    "intersect_sphere",
    "reflect",
    "MirrorSphereRender",
    "render_mirror_sphere",
    "tone_map",
    "display_to_srgb8",
    "psnr_db",
    "PreviewView",
    "PREVIEW_VIEWS",
    "view_camera",
]

Lookup = Callable[[np.ndarray], np.ndarray]


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """Camera-to-world rotation of a camera at ``eye`` looking at ``target``.

    Parameters
    ----------
    eye, target : array_like, shape ``(3,)``
        Camera position and the point it looks at (world units).
    up : array_like, shape ``(3,)``
        Approximate up direction. When it is parallel to the viewing direction
        (looking straight up or down), world -Z (looking up) or +Z (looking
        down) is used instead, so that the basis is always defined.

    Returns
    -------
    ndarray, shape ``(3, 3)``, float64
        Columns ``right, up, back``: an orthonormal, right-handed basis with
        the camera looking along ``-back`` (the OpenGL camera convention).

    Raises
    ------
    ValueError
        When ``eye == target``.
    """
    eye = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - eye
    length = np.linalg.norm(forward)
    if not length > 0:
        raise ValueError("look_at: eye and target are the same point")
    forward /= length
    up_hint = np.asarray(up, dtype=np.float64)
    right = np.cross(forward, up_hint)
    if np.linalg.norm(right) < 1e-9 * max(float(np.linalg.norm(up_hint)), 1e-300):
        up_hint = np.array([0.0, 0.0, -1.0 if forward[1] > 0 else 1.0])
        right = np.cross(forward, up_hint)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    return np.stack([right, true_up, -forward], axis=1)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera.

    Attributes
    ----------
    eye, target, up : tuple of 3 floats
        Position, looked-at point, approximate up (see :func:`look_at`).
    vertical_fov : float
        Full vertical field of view in radians, in ``(0, pi)``.
    width, height : int
        Image size in pixels.
    """

    eye: tuple[float, float, float]
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    vertical_fov: float = np.radians(75.0)
    width: int = 512
    height: int = 512

    @property
    def rotation(self) -> np.ndarray:
        """``(3, 3)`` camera-to-world rotation, columns right, up, back."""
        return look_at(self.eye, self.target, self.up)


def camera_rays(camera: Camera) -> np.ndarray:
    """Unit world direction of the ray through the centre of every pixel.

    Returns
    -------
    ndarray, shape ``(height, width, 3)``, float32, read-only
        Cached per camera (the last few cameras of up to a megapixel are kept).

    Notes
    -----
    With ``h = tan(fov / 2)`` and aspect ``a = width / height``, pixel
    ``(i, j)`` has camera-space direction
    ``(a h (2 (j + 1/2) / width - 1), h (1 - 2 (i + 1/2) / height), -1)``,
    normalised and rotated by :attr:`Camera.rotation`.
    """
    if camera.width * camera.height > _CACHED_RAY_PIXELS:
        return _camera_rays(camera)  # a large view's rays are not kept after it is drawn
    try:
        return _cached_camera_rays(camera)
    except TypeError:  # a camera built with lists is not hashable: no caching
        return _camera_rays(camera)


#: pixels per band of rows in :func:`render_mirror_sphere`
_BAND_PIXELS = 1 << 18

#: cameras with more pixels than this are not cached (8 cached 4096-pixel views
#: would hold 1.6 GB of rays)
_CACHED_RAY_PIXELS = 1 << 20


@functools.lru_cache(maxsize=8)
def _cached_camera_rays(camera: Camera) -> np.ndarray:
    return _camera_rays(camera)


def _camera_rays(camera: Camera) -> np.ndarray:
    if not (camera.width >= 1 and camera.height >= 1):
        raise ValueError(f"camera size must be at least 1x1, got {camera.width}x{camera.height}")
    if not 0 < camera.vertical_fov < np.pi:
        raise ValueError(f"vertical_fov must be in (0, pi) radians, got {camera.vertical_fov}")
    h = np.tan(camera.vertical_fov / 2)
    aspect = camera.width / camera.height
    x = ((np.arange(camera.width) + 0.5) * (2.0 / camera.width) - 1.0) * (aspect * h)
    y = (1.0 - (np.arange(camera.height) + 0.5) * (2.0 / camera.height)) * h
    rot = camera.rotation
    d = x[None, :, None] * rot[:, 0] + y[:, None, None] * rot[:, 1] - rot[:, 2][None, None, :]
    rays = unit_vectors(d).astype(np.float32)
    rays.setflags(write=False)
    return rays


def intersect_sphere(origin, directions, centre, radius) -> tuple[np.ndarray, np.ndarray]:
    """Nearest forward intersection of rays with a sphere.

    Parameters
    ----------
    origin : array_like, shape ``(3,)``
        Common origin of the rays.
    directions : array_like, shape ``(..., 3)``
        Unit ray directions.
    centre : array_like, shape ``(3,)``
    radius : float, > 0

    Returns
    -------
    distance : ndarray, shape ``(...)``, float64
        Ray parameter ``t`` of the hit (``inf`` where there is none).
    hit : ndarray of bool, shape ``(...)``

    Notes
    -----
    With ``o' = origin - centre`` and ``b = o' . d``, ``c = |o'|^2 - r^2``:
    ``t = -b - sqrt(b^2 - c)`` (or ``-b + sqrt(b^2 - c)`` from inside), a hit
    where ``b^2 - c >= 0`` and ``t > 0``.
    """
    d = np.asarray(directions, dtype=np.float64)
    oc = np.asarray(origin, dtype=np.float64) - np.asarray(centre, dtype=np.float64)
    b = d @ oc
    c = float(oc @ oc) - float(radius) ** 2
    disc = b * b - c
    root = np.sqrt(np.maximum(disc, 0.0))
    t = np.where(-b - root > 0, -b - root, -b + root)
    hit = (disc >= 0) & (t > 0)
    return np.where(hit, t, np.inf), hit


def reflect(incident, normal) -> np.ndarray:
    """Mirror reflection of an incident direction about a normal.

    Parameters
    ----------
    incident : array_like, shape ``(..., 3)``
        Direction of travel of the ray (from the eye towards the surface).
    normal : array_like, shape ``(..., 3)``
        Unit surface normal.

    Returns
    -------
    ndarray, shape ``(..., 3)``, float64
        ``r = 2 (n . v) n - v`` with ``v = -incident`` (towards the eye), the
        mirror-reflection formula (GLSL ``reflect(incident, n) = i - 2 (n . i) n``).
    """
    i = np.asarray(incident, dtype=np.float64)
    n = np.asarray(normal, dtype=np.float64)
    v = -i
    return 2.0 * np.sum(n * v, axis=-1, keepdims=True) * n - v


class MirrorSphereRender(NamedTuple):
    """Result of :func:`render_mirror_sphere`.

    Attributes
    ----------
    radiance : ndarray, shape ``(H, W, C)``, float32
        Linear HDR radiance of every pixel.
    sphere_mask : ndarray of bool, shape ``(H, W)``
        Pixels whose centre sees the sphere.
    directions : ndarray, shape ``(H, W, 3)``, float32
        The environment direction looked up at every pixel (the view ray on
        the skybox, the reflection vector on the sphere).
    """

    radiance: np.ndarray
    sphere_mask: np.ndarray
    directions: np.ndarray


def render_mirror_sphere(
    lookup: Lookup, camera: Camera, *, centre=(0.0, 0.0, 0.0), radius: float = 1.0
) -> MirrorSphereRender:
    """Render a skybox with a perfect mirror sphere reflecting it.

    Parameters
    ----------
    lookup : callable
        ``lookup(directions)`` with directions ``(..., 3)`` float32 unit
        vectors returns radiance ``(..., C)`` (linear, any float dtype), e.g.
        ``lambda d: sample_cube(faces, d)``. Called once per render.
    camera : Camera
    centre : array_like, shape ``(3,)``
    radius : float
        Sphere radius in world units.

    Returns
    -------
    MirrorSphereRender

    Notes
    -----
    The environment is at infinity: the skybox shows ``env(d)`` for the view
    ray ``d``; on the sphere, at the hit point ``p`` with normal
    ``n = (p - centre) / radius``, the pixel shows ``env(r)`` with
    ``r = 2 (n . v) n - v``, ``v = -d``. The sphere reflects no other object.
    """
    dirs = camera_rays(camera)
    height, width = dirs.shape[:2]
    env_dirs = np.array(dirs, dtype=np.float32)
    hit = np.zeros((height, width), dtype=bool)
    radiance = None
    rows = max(1, _BAND_PIXELS // max(width, 1))
    for start in range(0, height, rows):
        band = slice(start, start + rows)
        t, band_hit = intersect_sphere(camera.eye, dirs[band], centre, radius)
        hit[band] = band_hit
        if band_hit.any():
            # only the pixels on the sphere need the reflection (in float64)
            d = dirs[band][band_hit].astype(np.float64)
            points = np.asarray(camera.eye, dtype=np.float64) + t[band_hit][:, None] * d
            normals = unit_vectors(points - np.asarray(centre, dtype=np.float64))
            env_dirs[band][band_hit] = unit_vectors(reflect(d, normals))
        values = np.asarray(lookup(env_dirs[band]), dtype=np.float32)
        if radiance is None:
            radiance = np.empty((height, width, values.shape[-1]), dtype=np.float32)
        radiance[band] = values
    return MirrorSphereRender(radiance, hit, env_dirs)


def tone_map(
    radiance, *, exposure_ev: float = 0.0, operator: Literal["clip", "aces"] = "clip"
) -> np.ndarray:
    """Map linear HDR radiance to display-linear values in ``[0, 1]``.

    Parameters
    ----------
    radiance : array_like, shape ``(..., C)``, float
        Linear scene radiance.
    exposure_ev : float
        Exposure in stops: values are multiplied by ``2 ** exposure_ev``.
    operator : {"clip", "aces"}
        ``"clip"`` clips to ``[0, 1]`` (errors stay visible at their size);
        ``"aces"`` applies Narkowicz's ACES filmic fit first (a gentle
        highlight roll-off for looking at bright HDRIs).

    Returns
    -------
    ndarray, same shape, float32, in ``[0, 1]``
        Display-linear values (encode with :func:`display_to_srgb8`). NaN
        becomes 0; ``+inf`` becomes 1 and ``-inf`` 0.

    Notes
    -----
    ``x = 2^EV L``; clip: ``min(max(x, 0), 1)``; ACES fit:
    ``x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)``, then clipped.

    References
    ----------
    K. Narkowicz, "ACES Filmic Tone Mapping Curve", 2016.
    """
    x = np.asarray(radiance, dtype=np.float32) * np.float32(2.0 ** float(exposure_ev))
    x = np.nan_to_num(x, nan=0.0, posinf=1.0, neginf=0.0)
    x = np.clip(x, 0.0, None)
    if operator == "aces":
        x = np.minimum(x, 1e4)  # the fit tends to 1.03; avoid inf / inf
        x = x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14)
    elif operator != "clip":
        raise ValueError(f"unknown tone-mapping operator {operator!r}; use 'clip' or 'aces'")
    return np.clip(x, 0.0, 1.0).astype(np.float32)


def display_to_srgb8(display) -> np.ndarray:
    """Encode display-linear values with the sRGB curve to 8 bits.

    Parameters
    ----------
    display : array_like, any shape, float, in ``[0, 1]``
        Display-linear values (out-of-range values are clipped, NaN is 0).

    Returns
    -------
    ndarray of uint8, same shape
        ``round(255 srgb(x))`` with :func:`envtool.core.colour.linear_to_srgb`.
    """
    x = np.clip(np.nan_to_num(np.asarray(display, dtype=np.float32), nan=0.0), 0.0, 1.0)
    return np.clip(np.rint(linear_to_srgb(x) * 255.0), 0, 255).astype(np.uint8)


def psnr_db(reference, test, *, peak: float = 1.0) -> float:
    """Peak signal-to-noise ratio of two images, in decibels.

    Parameters
    ----------
    reference, test : array_like, same shape, float
        Usually display-linear values in ``[0, 1]``.
    peak : float
        The largest possible value.

    Returns
    -------
    float
        ``10 log10(peak^2 / MSE)``; ``inf`` when the images are equal.
    """
    a, b = np.asarray(reference), np.asarray(test)
    if a.shape != b.shape:
        raise ValueError(f"psnr_db: shapes differ, {a.shape} and {b.shape}")
    # the float64 difference straight from the inputs, squared in place (no float64 copies)
    difference = np.subtract(a, b, dtype=np.float64)
    mse = float(np.mean(np.square(difference, out=difference))) if a.size else 0.0
    if mse == 0.0:
        return float("inf")
    return 10.0 * float(np.log10(peak * peak / mse))


class PreviewView(NamedTuple):
    """One standard view of the ``preview cube`` sheet.

    Attributes
    ----------
    name : str
        Label, e.g. ``"edge +X/+Z"``.
    forward : tuple of 3 floats
        Viewing direction (not necessarily unit); the centre of the image
        shows the environment in exactly this direction.
    """

    name: str
    forward: tuple[float, float, float]


#: Views that look straight at a face centre, at cube edges and at corners;
#: together the backgrounds and the spheres show every face and every seam.
PREVIEW_VIEWS: tuple[PreviewView, ...] = (
    PreviewView("face +Z", (0.0, 0.0, 1.0)),
    PreviewView("edge +X/+Z", (1.0, 0.0, 1.0)),
    PreviewView("corner +X+Y+Z", (1.0, 1.0, 1.0)),
    PreviewView("edge +Y/-Z", (0.0, 1.0, -1.0)),
    PreviewView("corner -X-Y+Z", (-1.0, -1.0, 1.0)),
    PreviewView("edge -X/-Z", (-1.0, 0.0, -1.0)),
)


def view_camera(
    view: PreviewView, *, size: int = 512, distance: float = 3.0, vertical_fov_deg: float = 75.0
) -> Camera:
    """The camera of a standard view: looking along ``view.forward`` at the unit sphere.

    Parameters
    ----------
    view : PreviewView
    size : int
        Width and height in pixels.
    distance : float
        Distance of the eye from the sphere centre (the origin), in sphere radii.
    vertical_fov_deg : float
        Full vertical field of view in degrees.

    Returns
    -------
    Camera
        ``eye = -distance * forward / |forward|``, ``target = (0, 0, 0)``.
    """
    f = np.asarray(view.forward, dtype=np.float64)
    f = f / np.linalg.norm(f)
    ex, ey, ez = (float(v) for v in -distance * f)
    return Camera(
        eye=(ex, ey, ez), vertical_fov=np.radians(vertical_fov_deg), width=size, height=size
    )
