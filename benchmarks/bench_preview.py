"""Benchmark of `envtool preview`'s renderer; writes docs/_perf_preview.md.

Run once (the machine is shared): ``python benchmarks/bench_preview.py``.

Measured per view at 512 x 512 (best of ``--repeat`` runs, wall clock, one process):

* skybox + mirror sphere from a 512 cube (bilinear, seamless), tone map, sRGB
  encoding: the ``preview cube`` render (target <= 0.5 s per view);
* the same view rendered straight from the 1024 x 512 lat-long source;
* OpenImageIO's FLIP of the two;
* a 20,000-triangle torus through the z-buffer rasteriser, normal-mapped
  through envtool's MikkTSpace frames, with and without the frame lines
  (target <= 2 s per view).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time
from pathlib import Path

import numpy as np
from _machine import cpu_model  # benchmarks/ is on sys.path when run as a script

ROOT = Path(__file__).resolve().parents[1]
ASSETS = ROOT / ".." / "shared" / "assets"
HDRI = ASSETS / "equirect_hdr" / "venice_sunset_1k.hdr"
OUTPUT = ROOT / "docs" / "_perf_preview.md"


def best_of(function, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def machine() -> str:
    cpu = cpu_model()
    return (
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--output", type=Path, default=OUTPUT)
    args = parser.parse_args()

    from envtool.core.conventions import face_directions
    from envtool.core.cube.sampling import pad_cube, sample_cube, sample_projection
    from envtool.core.render import scene as render
    from envtool.io.images import read_image
    from envtool.io.sheets import flip_error

    source = read_image(HDRI).pixels[..., :3]
    faces = sample_projection(source, "latlong", face_directions(512))
    padded = pad_cube(faces, 2)
    rows = []

    for view in render.PREVIEW_VIEWS[:3]:
        camera = render.view_camera(view, size=args.size)

        def cube_view(camera=camera):
            out = render.render_mirror_sphere(
                lambda d: sample_cube(faces, d, padded=padded), camera
            )
            return render.display_to_srgb8(render.tone_map(out.radiance))

        def source_view(camera=camera):
            out = render.render_mirror_sphere(
                lambda d: sample_projection(source, "latlong", d), camera
            )
            return render.display_to_srgb8(render.tone_map(out.radiance))

        a = render.tone_map(
            render.render_mirror_sphere(lambda d: sample_cube(faces, d), camera).radiance
        )
        b = render.tone_map(
            render.render_mirror_sphere(
                lambda d: sample_projection(source, "latlong", d), camera
            ).radiance
        )
        rows.append(
            (
                f"skybox + mirror sphere, cube 512, {view.name}",
                best_of(cube_view, args.repeat),
                0.5,
            )
        )
        rows.append(
            (
                f"skybox + mirror sphere, lat-long 1024x512, {view.name}",
                best_of(source_view, args.repeat),
                None,
            )
        )
        rows.append(
            (
                f"FLIP (OpenImageIO), {view.name}",
                best_of(lambda a=a, b=b: flip_error(a, b), args.repeat),
                None,
            )
        )

    from envtool.core.render import mesh as render_mesh
    from envtool.core.render.raster import torus_mesh
    from envtool.core.tangents.mikktspace import vertex_tangents

    mesh = torus_mesh()
    frames = vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces)
    bumps = render_mesh.procedural_bump_normals()
    segments = render_mesh.frame_segments(
        mesh.positions[mesh.faces].reshape(-1, 3), frames.normals, frames.tangents, length=0.08
    )
    camera = render_mesh.frame_camera(mesh.positions, (0.0, -0.6, -1.0), size=args.size)

    def torus_view(with_frames: bool):
        out = render_mesh.render_normal_mapped(
            mesh.positions,
            mesh.faces,
            frames.normals.reshape(-1, 3, 3),
            frames.tangents.reshape(-1, 3, 4),
            mesh.uvs[mesh.faces],
            bumps,
            camera,
        )
        picture = np.where(out.mask[..., None], out.shading[..., None], 0.18) * np.ones(3)
        if with_frames:
            picture = render_mesh.draw_frames(picture, *segments, camera, out.buffer)
        return render.display_to_srgb8(picture)

    triangles = mesh.faces.shape[0]
    rows.append(
        (
            f"torus, {triangles} triangles: z-buffer, normal map through MikkTSpace frames",
            best_of(lambda: torus_view(False), args.repeat),
            2.0,
        )
    )
    rows.append(
        (
            f"torus, {triangles} triangles: the same plus {len(segments[0])} frame lines "
            "composited with over",
            best_of(lambda: torus_view(True), args.repeat),
            2.0,
        )
    )
    rows.append(
        (
            f"MikkTSpace tangents of the torus ({triangles} triangles, once per mesh)",
            best_of(
                lambda: vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces),
                args.repeat,
            ),
            None,
        )
    )

    lines = [
        "<!-- written by benchmarks/bench_preview.py; do not edit by hand -->",
        f"### `envtool preview` renderer ({args.size} x {args.size} per view)",
        "",
        f"Machine: {machine()}. Date: {datetime.date.today().isoformat()}. "
        f"Best of {args.repeat} runs, wall clock, one process.",
        "",
        "| render | seconds per view | target | met |",
        "|---|---:|---:|:---:|",
    ]
    for name, seconds, target in rows:
        met = "" if target is None else ("yes" if seconds <= target else "**no**")
        target_text = "" if target is None else f"<= {target:g}"
        lines.append(f"| {name} | {seconds:.3f} | {target_text} | {met} |")
    text = "\n".join(lines) + "\n"
    args.output.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
