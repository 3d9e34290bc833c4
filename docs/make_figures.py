"""Render every picture of docs/img with envtool itself, from the project's own samples.

    python docs/make_figures.py

Inputs are the generated samples in ``samples/`` (``samples/make_samples.py``) and
direction-coded maps (each pixel's colour is its direction, ``RGB = (d + 1) / 2``:
+X red, +Y green, +Z blue); no third-party asset is read. The preview sheets are
made by the ``envtool preview`` commands themselves, and their JSON figures are
printed, for the tables of docs/preview.md, docs/convert.md, docs/bake-normals.md
and docs/tangents.md. The normal-map figures of bench_normals.py and the IBL
figures of docs/make_ibl_figures.py (their own generated heights and sky) are
rendered through those scripts. Writes docs/img/*.png; ``perf_convert.png``
alone is a plot of measurements, written by ``benchmarks/bench_convert.py``.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from envtool.core import conventions as C
from envtool.core.cube import layouts, projections
from envtool.core.render.blend import over
from envtool.core.render.scene import display_to_srgb8, tone_map
from envtool.io.images import read_image, write_image
from envtool.io.sheets import SheetCanvas, text_coverage

ROOT = Path(__file__).resolve().parents[1]
IMG = ROOT / "docs" / "img"
SAMPLES = ROOT / "samples"
LOCAL = Path("samples")  # the samples, as the preview sheets name them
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
    mask = text_coverage([text], 8 * scale)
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


def contact_sheet(panels, labels, *, columns: int) -> np.ndarray:
    """Labelled panels in a grid (envtool.io.sheets), as display-linear values."""
    cell_h = max(p.shape[0] for p in panels)
    cell_w = max(p.shape[1] for p in panels)
    canvas = SheetCanvas(len(panels), cell_h, cell_w, columns=columns)
    for index, (panel, label) in enumerate(zip(panels, labels, strict=True)):
        canvas.place(index, panel, label)
    return srgb8_to_display(canvas.pixels)


def srgb8_to_display(pixels: np.ndarray) -> np.ndarray:
    from envtool.core.colour import srgb_to_linear

    return srgb_to_linear(pixels.astype(np.float32) / np.float32(255))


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
    save("conventions_latlong_presets.png", contact_sheet(panels, labels, columns=2))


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
    labels = ["sphere map: centre +Z", "angular map: centre -Z"]
    save("conventions_sphere_angular.png", contact_sheet(panels, labels, columns=2))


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
    image = read_image(SAMPLES / "sky.hdr").pixels
    faces = projections.latlong_to_cube(image, 128)
    display = tone_map(faces, exposure_ev=-1.0, operator="aces")
    for f in range(6):
        stamp(display[f], C.FACE_TOKENS[f], (20, 14))
    save("convert_sky_hcross.png", layouts.pack_layout(display, "hcross"))


# ------------------------------------------------------------------ normal maps


def lambert(normals, light=(-1.0, 1.0, 0.45), albedo=0.8, ambient=0.08):
    """Lambert shading of tangent-space normals (OpenGL convention, y up the image)."""
    light = np.asarray(light) / np.linalg.norm(light)
    return ambient + albedo * np.clip(normals @ light, 0, None)


def save_grey(name: str, strip: np.ndarray) -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    write_image(IMG / name, np.clip(strip, 0, 1).astype(np.float32), bits=8, colorspace="srgb")
    print("wrote", IMG / name)


def normals_lit() -> None:
    """envtool's bake of the sample height, the exact map, and the DirectX map read as GL."""
    from envtool.core.normals.height import decode_normals, height_to_normals
    from envtool.core.samples import HEIGHT_STRENGTH, height_field_normals

    h = read_image(SAMPLES / "height.png", colorspace="data").pixels[..., 0]
    exact = decode_normals(read_image(SAMPLES / "normal_gl.png", colorspace="data").pixels)
    dx = height_field_normals(h.shape[0], convention="directx")
    ours = height_to_normals(h, strength=HEIGHT_STRENGTH)
    crop = (slice(0, 256), slice(0, 256))
    gap = np.ones((256, 6))
    panels = [lambert(ours[crop]), gap, lambert(exact[crop]), gap, lambert(dx[crop])]
    save_grey("normals_sample_lit.png", np.concatenate(panels, axis=1))


def ibl_generated() -> None:
    """ibl_levels.png and ibl_preview.png: docs/make_ibl_figures.py's generated sky."""
    import sys

    sys.path.insert(0, str(ROOT / "docs"))
    import make_ibl_figures

    make_ibl_figures.main()


def normals_generated() -> None:
    """normals_rivets_lit.png and normals_terracing.png: bench_normals.py's generated heights."""
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_normals

    bench_normals.figures()


# ------------------------------------------------------------------ preview sheets


def envtool(*args) -> dict:
    """Run an envtool command in this process; its --json report."""
    from envtool.cli.main import cli

    result = CliRunner().invoke(cli, [str(a) for a in args])
    if result.exit_code not in (0, 1):
        raise SystemExit(f"envtool {' '.join(map(str, args))} failed:\n{result.output}")
    return json.loads(result.stdout) if "--json" in args else {}


def print_report(name: str, report: dict) -> None:
    print(name, json.dumps(report, indent=None)[:2000])


def preview_cube() -> None:
    from envtool.io.cubes import read_cube, write_cube

    sky = LOCAL / "sky.hdr"
    cube = Path("sky_{face}.exr")
    envtool("convert", sky, "-o", cube, "--size", "256")
    args = ["--against", sky, "--size", "192", "--exposure", "-1", "--json"]
    print_report(
        "preview_cube_sky",
        envtool("preview", "cube", cube, *args, "-o", IMG / "preview_cube_sky.png"),
    )
    faces = read_cube(str(cube)).faces
    faces[4] = np.rot90(faces[4])
    rotated = Path("rotated_{face}.exr")
    write_cube(str(rotated), faces)
    out = IMG / "preview_cube_sky_pz_rotated.png"
    print_report(
        "preview_cube_sky_pz_rotated",
        envtool("preview", "cube", rotated, *args, "--max-flip", "0.05", "-o", out),
    )


def preview_normals() -> None:
    from envtool.core.normals.height import encode_normals
    from envtool.core.samples import height_field_normals

    height = LOCAL / "height.png"
    dx = Path("normal_dx.png")
    write_image(
        dx, encode_normals(height_field_normals(512, convention="directx")), colorspace="data"
    )
    args = ["--height", height, "--size", "192", "--json"]
    out = IMG / "preview_normals_sample.png"
    print_report(
        "preview_normals_sample",
        envtool("preview", "normals", LOCAL / "normal_gl.png", *args, "-o", out),
    )
    out = IMG / "preview_normals_sample_dx_read_as_gl.png"
    print_report(
        "preview_normals_sample_dx_read_as_gl",
        envtool("preview", "normals", dx, *args, "-o", out),
    )


def preview_tangents() -> None:
    from envtool.io.meshes import read_gltf, write_gltf

    panel = Path("panel.gltf")
    envtool("tangents", LOCAL / "panel.gltf", "-o", panel)
    args = ["--normal-map", LOCAL / "normal_gl.png", "--size", "256", "--json"]
    out = IMG / "preview_tangents_panel.png"
    print_report("preview_tangents_panel", envtool("preview", "tangents", panel, *args, "-o", out))
    (prim,) = read_gltf(panel)
    a = prim.attributes
    tangents = a["TANGENT"].copy()
    tangents[:, 3] *= -1
    uv = np.stack([a["TEXCOORD_0"][:, 0], 1 - a["TEXCOORD_0"][:, 1]], axis=1)
    flipped = Path("panel_w_flipped.gltf")
    write_gltf(flipped, a["POSITION"], a["NORMAL"], uv, tangents, prim.faces)
    out = IMG / "preview_tangents_panel_w_flipped.png"
    print_report(
        "preview_tangents_panel_w_flipped",
        envtool("preview", "tangents", flipped, *args, "-o", out),
    )


if __name__ == "__main__":
    latlong_presets()
    sphere_and_angular()
    cube_faces()
    sample_cross()
    normals_lit()
    normals_generated()
    # the sheets' titles show the command's paths: run where they read samples/... and
    # intermediate files by short relative names
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "samples").symlink_to(SAMPLES)
        os.chdir(folder)
        preview_cube()
        preview_normals()
        preview_tangents()
    ibl_generated()
