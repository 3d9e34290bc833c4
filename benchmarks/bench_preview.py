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

Then whole ``envtool preview`` processes (wall time and peak RSS from
``os.wait4``, median of ``--repeat`` runs): ``preview normals`` of the 2K
Metal08 pair (target <= 6 s and 700 MiB), and ``preview cube`` and ``preview
tangents`` beside the renders they show (target: at most 2x their sum).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _machine import cpu_model  # benchmarks/ is on sys.path when run as a script

ROOT = Path(__file__).resolve().parents[1]
ASSETS = Path(os.environ.get("ENVTOOL_SHARED_ASSETS") or ROOT / ".." / "shared" / "assets")
METAL = ASSETS / "height_normal" / "cc0textures_Metal08_2K"
HDRI = ASSETS / "equirect_hdr" / "venice_sunset_1k.hdr"
OUTPUT = ROOT / "docs" / "_perf_preview.md"


def best_of(function, repeat: int, clock=time.perf_counter) -> float:
    times = []
    for _ in range(repeat):
        start = clock()
        function()
        times.append(clock() - start)
    return min(times)


def wall_and_cpu(function, repeat: int) -> tuple[float, float]:
    """Best-of wall seconds and best-of CPU seconds (this process) of ``function()``."""
    walls, cpus = [], []
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        function()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - start_cpu)
    return min(walls), min(cpus)


def add(*pairs: tuple[float, float]) -> tuple[float, float]:
    return sum(p[0] for p in pairs), sum(p[1] for p in pairs)


def whole_process(args: list[str], repeat: int) -> tuple[float, float, float]:
    """Median wall seconds, CPU seconds (user + system) and peak RSS (MiB) of ``envtool ARGS``."""
    times, cpus, peaks = [], [], []
    for _ in range(repeat):
        start = time.perf_counter()
        child = subprocess.Popen(
            [sys.executable, "-m", "envtool", *args],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        _, status, usage = os.wait4(child.pid, 0)
        times.append(time.perf_counter() - start)
        if status != 0:
            raise SystemExit(f"envtool {' '.join(args)} failed ({status})")
        peaks.append(usage.ru_maxrss / 1024)
        cpus.append(usage.ru_utime + usage.ru_stime)
    return statistics.median(times), statistics.median(cpus), statistics.median(peaks)


def load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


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

    render_load = load()
    process_rows = []
    with tempfile.TemporaryDirectory() as folder:
        from envtool.core.conventions import FACE_TOKENS
        from envtool.io.images import write_image

        for token, face in zip(FACE_TOKENS, faces, strict=True):
            write_image(Path(folder) / f"c_{token}.exr", face, float_type="float")
        cube = str(Path(folder) / "c_{face}.exr")
        sheet = str(Path(folder) / "sheet.png")

        # the renders the sheet shows, in one process: six cube views at 512
        def cube_render(view):
            camera = render.view_camera(view, size=args.size)
            out = render.render_mirror_sphere(
                lambda d: sample_cube(faces, d, padded=padded), camera
            )
            return render.display_to_srgb8(render.tone_map(out.radiance))

        shown = add(
            *(
                wall_and_cpu(lambda view=view: cube_render(view), args.repeat)
                for view in render.PREVIEW_VIEWS
            )
        )
        process = whole_process(
            ["preview", "cube", cube, "--size", str(args.size), "-o", sheet], args.repeat
        )
        process_rows.append((f"preview cube, 512 cube, six {args.size} views", process, shown))
        obj = Path(folder) / "torus.obj"
        lines_obj = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.positions]
        lines_obj += [f"vt {u:.9g} {v:.9g}" for u, v in mesh.uvs]
        lines_obj += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.normals]
        lines_obj += ["f " + " ".join(f"{i + 1}/{i + 1}/{i + 1}" for i in f) for f in mesh.faces]
        obj.write_text("\n".join(lines_obj) + "\n")
        view = wall_and_cpu(lambda: torus_view(True), args.repeat)
        shown = add(
            view,
            view,
            view,
            wall_and_cpu(
                lambda: vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces),
                args.repeat,
            ),
        )
        process = whole_process(
            ["preview", "tangents", str(obj), "--size", str(args.size), "-o", sheet], args.repeat
        )
        process_rows.append(
            (f"preview tangents, torus OBJ ({triangles} triangles), three views", process, shown)
        )
        if (METAL / "Metal08_nrm.jpg").exists():
            process = whole_process(
                [
                    "preview",
                    "normals",
                    str(METAL / "Metal08_nrm.jpg"),
                    "--height",
                    str(METAL / "Metal08_disp.jpg"),
                    "--normal-convention",
                    "directx",
                    "-o",
                    sheet,
                ],
                args.repeat,
            )
            from envtool.core.normals.height import height_to_normals
            from envtool.core.render import normals as rn
            from envtool.pipelines.preview.common import read_normal_map

            normals = read_normal_map(METAL / "Metal08_nrm.jpg", "directx")
            heights = read_image(METAL / "Metal08_disp.jpg", colorspace="data").pixels[..., 0]
            k = rn.fit_strength(heights, normals).kx
            torus_camera = render_mesh.frame_camera(mesh.positions, (0.0, -0.6, -1.0), size=256)

            def torus_wearing(texture):
                return render_mesh.render_normal_mapped(
                    mesh.positions,
                    mesh.faces,
                    frames.normals.reshape(-1, 3, 3),
                    frames.tangents.reshape(-1, 3, 4),
                    mesh.uvs[mesh.faces],
                    texture,
                    torus_camera,
                )

            shown = add(
                wall_and_cpu(
                    lambda: rn.displaced_shading(heights, rn.DEFAULT_LIGHTS, strength=k), 1
                ),
                wall_and_cpu(lambda: rn.normal_map_shading(normals, rn.DEFAULT_LIGHTS), 1),
                wall_and_cpu(lambda: torus_wearing(normals), 1),
                wall_and_cpu(lambda: torus_wearing(height_to_normals(heights, strength=k)), 1),
            )
            # the FLIP maps on the sheet: four lights at FLIP_MAX_SIDE, the torus pair
            from envtool.core.render.sheet import downsample_to
            from envtool.pipelines.preview.normals import FLIP_MAX_SIDE

            geometry = rn.displaced_shading(heights, rn.DEFAULT_LIGHTS, strength=k)
            flat = rn.normal_map_shading(normals, rn.DEFAULT_LIGHTS)
            pairs = [
                tuple(
                    np.repeat(downsample_to(x[i], FLIP_MAX_SIDE)[..., None], 3, axis=-1)
                    for x in (geometry, flat)
                )
                for i in range(len(rn.DEFAULT_LIGHTS))
            ]
            torus = np.repeat(torus_wearing(normals).shading[..., None], 3, axis=-1)
            flip_maps = add(
                *(wall_and_cpu(lambda a=a, b=b: flip_error(a, b), 1) for a, b in pairs),
                wall_and_cpu(lambda: flip_error(torus, torus), 1),
            )
            del geometry, flat, pairs
            del normals, heights
            process_rows.append(("preview normals, Metal08 2K pair (2048x2048)", process, shown))
            process_rows.append(
                (
                    "preview normals, the same, its FLIP maps counted as renders shown",
                    process,
                    add(shown, flip_maps),
                )
            )

    lines = [
        "<!-- written by benchmarks/bench_preview.py; do not edit by hand -->",
        f"### `envtool preview` renderer ({args.size} x {args.size} per view)",
        "",
        f"Machine: {machine()}, 24 GiB. Date: {datetime.date.today().isoformat()}. "
        f"Load average (1, 5, 15 min) {render_load}. Best of {args.repeat} runs, wall clock, "
        "one process.",
        "",
        "| render | seconds per view | target | met |",
        "|---|---:|---:|:---:|",
    ]
    for name, seconds, target in rows:
        met = "" if target is None else ("yes" if seconds <= target else "**no**")
        target_text = "" if target is None else f"<= {target:g}"
        lines.append(f"| {name} | {seconds:.3f} | {target_text} | {met} |")
    lines += [
        "",
        "#### Whole `envtool preview` processes",
        "",
        f"Median of {args.repeat} runs of `python -m envtool ...` (wall time; CPU time, user + "
        f"system, and peak RSS from `os.wait4`; the CPU time is what the load on the shared "
        f"machine changes least). Load average after the runs: {load()}. Renders shown: the best-of "
        "time of the renders on the sheet in one process (six cube views; three torus views "
        "with frame lines plus the MikkTSpace frames; the displaced and the normal-mapped "
        "shadings under four lights plus the two tori; on the second normals row also the five "
        "FLIP maps the sheet shows). Targets: at most 2x the renders shown; "
        "`preview normals` of a 2K pair at most 6 s and 700 MiB.",
        "",
        "| preview | wall s | CPU s | peak MiB | renders shown: wall s | CPU s "
        "| ratio: wall | CPU | met |",
        "|---|---:|---:|---:|---:|---:|---:|---:|:---:|",
    ]
    for name, (seconds, cpu, mib), (shown_wall, shown_cpu) in process_rows:
        ratio_wall, ratio_cpu = seconds / shown_wall, cpu / shown_cpu
        met_text = "2x: " + ("yes" if ratio_wall <= 2.0 else "**no**")
        if name.startswith("preview normals"):
            budget = seconds <= 6.0 and mib <= 700
            met_text += "; 6 s, 700 MiB: " + ("yes" if budget else "**no**")
        lines.append(
            f"| {name} | {seconds:.2f} | {cpu:.2f} | {mib:.0f} | {shown_wall:.2f} | "
            f"{shown_cpu:.2f} | {ratio_wall:.2f} | {ratio_cpu:.2f} | {met_text} |"
        )
    text = "\n".join(lines) + "\n"
    args.output.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
