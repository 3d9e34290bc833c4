"""Render the pictures of docs/conventions.md and docs/convert.md with envtool itself.

    python docs/make_figures.py

Every picture is computed by envtool's own conversions from the bundled sample
or from a direction-coded map (each pixel's colour is its direction,
``RGB = (d + 1) / 2``: +X red, +Y green, +Z blue). Writes docs/img/*.png.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envtool.core import conventions as C
from envtool.core.cube import layouts, projections
from envtool.core.render.blend import over
from envtool.core.render.scene import display_to_srgb8, tone_map
from envtool.core.render.sheet import contact_sheet
from envtool.core.render.text import text_mask
from envtool.io.images import read_image, write_image

ROOT = Path(__file__).resolve().parents[1]
IMG = ROOT / "docs" / "img"
AXES = {
    "+X": (1, 0, 0),
    "-X": (-1, 0, 0),
    "+Y": (0, 1, 0),
    "-Y": (0, -1, 0),
    "+Z": (0, 0, 1),
    "-Z": (0, 0, -1),
}


def direction_colour(d: np.ndarray) -> np.ndarray:
    """Direction-coded display colour, darkened towards the face edges for shape."""
    return (0.5 + 0.5 * d).astype(np.float32)


def stamp(image: np.ndarray, text: str, centre_xy, *, scale: int = 2) -> None:
    """Write ``text`` centred at pixel ``centre_xy`` (white on a dark box), in place."""
    mask = text_mask(text, scale=scale)
    h, w = mask.shape
    x0 = int(round(centre_xy[0] - w / 2))
    y0 = int(round(centre_xy[1] - h / 2))
    x0 = min(max(x0, 1), image.shape[1] - w - 1)
    y0 = min(max(y0, 1), image.shape[0] - h - 1)
    box = image[y0 - 1 : y0 + h + 1, x0 - 1 : x0 + w + 1]
    rgba = np.concatenate([box, np.ones(box.shape[:2] + (1,), np.float32)], -1)
    rgba = over(np.float32([0, 0, 0, 0.55]), rgba)
    ink = np.zeros(mask.shape + (4,), np.float32)
    ink[..., :3] = 1.0
    ink[..., 3] = mask
    rgba[1 : 1 + h, 1 : 1 + w] = over(ink, rgba[1 : 1 + h, 1 : 1 + w])
    box[:] = rgba[..., :3]


def save(name: str, display: np.ndarray) -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    write_image(IMG / name, display_to_srgb8(display) / np.float32(255), colorspace="linear")
    print("wrote", IMG / name)


def latlong_presets() -> None:
    panels, labels = [], []
    for name in ("cmft", "gltf", "blender", "openexr"):
        conv = C.get_latlong_convention(name)
        h, w = 160, 321 if conv.edge_inclusive else 320
        d = C.latlong_directions(h, w, name)
        img = direction_colour(d)
        for label, axis in AXES.items():
            u, v = C.directions_to_latlong(np.array([axis], float), name)
            x = u[0] * (w - 1) if conv.edge_inclusive else u[0] * w - 0.5
            y = v[0] * (h - 1) if conv.edge_inclusive else v[0] * h - 0.5
            y = min(max(y, 10), h - 10)
            stamp(img, label, (x, y))
        panels.append(img)
        labels.append(f"{name}")
    save("conventions_latlong_presets.png", contact_sheet(panels, labels, columns=2, label_scale=2))


def sphere_and_angular() -> None:
    size = 256
    panels = []
    for name, fn in (("sphere", C.sphere_directions), ("angular", C.angular_directions)):
        d, inside = fn(size)
        img = direction_colour(d) * inside[..., None]
        img += 0.12 * ~inside[..., None]
        for label, axis in AXES.items():
            a = np.array([axis], float)
            u, v = (C.directions_to_sphere if name == "sphere" else C.directions_to_angular)(a)
            x, y = u[0] * size - 0.5, v[0] * size - 0.5
            if label == ("-Z" if name == "sphere" else "+Z"):
                x, y = size / 2, size - 12  # the singular point is the whole rim
                label = f"{label} = rim"
            stamp(img, label, (x, y))
        panels.append(img)
    labels = ["SPHERE MAP: CENTRE +Z", "ANGULAR MAP: CENTRE -Z"]
    save("conventions_sphere_angular.png", contact_sheet(panels, labels, columns=2, label_scale=2))


def cube_faces() -> None:
    n = 96
    faces = direction_colour(C.face_directions(n, dtype=np.float64))
    for f in range(6):
        stamp(faces[f], f"{C.FACE_NAMES[f]} {C.FACE_TOKENS[f]}", (n / 2, n / 2 - 12))
        stamp(faces[f], "s ->", (n / 2, 10), scale=1)
        stamp(faces[f], "t", (8, n / 2 + 8), scale=1)
        stamp(faces[f], "v", (8, n / 2 + 20), scale=1)
    cross = layouts.pack_layout(faces, "hcross")
    save("conventions_cube_hcross.png", cross)
    vcross = layouts.pack_layout(faces, "vcross")
    save("conventions_cube_vcross.png", vcross)


def sample_cross() -> None:
    image = read_image(ROOT / "samples" / "venice_sunset_1k.hdr").pixels
    faces = projections.latlong_to_cube(image, 128)
    display = tone_map(faces, exposure_ev=0.0, operator="aces")
    for f in range(6):
        stamp(display[f], C.FACE_TOKENS[f], (20, 14))
    save("convert_venice_hcross.png", layouts.pack_layout(display, "hcross"))


if __name__ == "__main__":
    latlong_presets()
    sphere_and_angular()
    cube_faces()
    sample_cross()
