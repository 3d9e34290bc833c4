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

Then every whole ``envtool preview`` process (cube, cube --against, tangents of an
OBJ torus and of samples/panel.gltf, normals of the samples and of the Metal08 2K
pair, ibl of samples/sky.hdr; wall time, and CPU time and peak RSS from GNU time,
median of ``--repeat`` runs) against the renders its sheet shows: the same
command run again in fresh processes of ``benchmarks/_shown.py`` with each
function that draws a view or a FLIP map timed where the pipeline calls it
(wall and CPU, median of ``--repeat`` runs). Targets: at most 2x the renders shown; ``preview
normals`` of a 2K pair at most 6 s and 700 MiB. Without the shared assets the
cube rows use samples/sky.hdr and the Metal08 row is left out.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from envtool._blas import one_blas_thread

# the renders are timed here under the one BLAS thread envtool's commands ask for
one_blas_thread()

import numpy as np  # noqa: E402
from _machine import cpu_model  # noqa: E402  # benchmarks/ is on sys.path when run as a script

ROOT = Path(__file__).resolve().parents[1]
ASSETS = Path(os.environ.get("ENVTOOL_SHARED_ASSETS") or ROOT / ".." / "shared" / "assets")
METAL = ASSETS / "height_normal" / "cc0textures_Metal08_2K"
HDRI = ASSETS / "equirect_hdr" / "venice_sunset_1k.hdr"
SAMPLES = ROOT / "samples"
#: the lat-long the cube rows use: venice_sunset_1k where the shared assets are, else
#: the project's own sky
environment = HDRI if HDRI.exists() else SAMPLES / "sky.hdr"
environment_name = environment.name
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


#: GNU time: launched from this (large) process, it forks the command from its own
#: small one, so the command's peak RSS is its own (Linux starts a child's ru_maxrss
#: at its parent's resident size, and ``os.wait4`` here would report this process's)
GNU_TIME = "/usr/bin/time"


def whole_process(args: list[str], repeat: int) -> tuple[float, float, float]:
    """Median wall seconds, CPU seconds (user + system) and peak RSS (MiB) of ``envtool ARGS``."""
    times, cpus, peaks = [], [], []
    with tempfile.TemporaryDirectory() as folder:
        usage_file = Path(folder) / "usage.txt"
        for _ in range(repeat):
            command = [sys.executable, "-m", "envtool", *args]
            if Path(GNU_TIME).exists():
                command = [GNU_TIME, "-o", str(usage_file), "-f", "%U %S %M", *command]
            start = time.perf_counter()
            child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            _, status, usage = os.wait4(child.pid, 0)
            times.append(time.perf_counter() - start)
            if status != 0:
                raise SystemExit(f"envtool {' '.join(args)} failed ({status})")
            if Path(GNU_TIME).exists():
                user, system, kib = usage_file.read_text().split()[-3:]
                cpus.append(float(user) + float(system))
                peaks.append(int(kib) / 1024)
            else:  # the peak may then be this process's size at the fork
                cpus.append(usage.ru_utime + usage.ru_stime)
                peaks.append(usage.ru_maxrss / 1024)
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

    source = read_image(environment).pixels[..., :3]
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
        process_rows = whole_previews(Path(folder), mesh, faces, args.repeat)
    after_load = load()

    lines = [
        "<!-- written by benchmarks/bench_preview.py; do not edit by hand -->",
        f"### `envtool preview` renderer ({args.size} x {args.size} per view)",
        "",
        f"Machine: {machine()}, 24 GiB. Date: {datetime.date.today().isoformat()}. "
        f"Load average (1, 5, 15 min) {render_load}. Best of {args.repeat} runs, wall clock, "
        f"one process. Environment: {environment_name}.",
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
        "#### Whole `envtool preview` processes against the renders they show",
        "",
        f"Date {datetime.date.today().isoformat()}; load average {render_load} before and "
        f"{after_load} after these rows. Process: median of {args.repeat} runs of "
        "`python -m envtool preview ...` (wall time; CPU time, user + system, and peak RSS "
        "from GNU time's `%U %S %M`; the CPU time is what the load on the shared machine "
        "changes least). Renders shown: the same command run "
        f"{args.repeat} times more in fresh processes of `benchmarks/_shown.py`, which "
        "times each call of the functions that draw what the sheet shows where the "
        "pipeline makes it (same inputs, same options, the same first-use and cold-memory "
        "costs as the process beside it), medians: the views (`render_mirror_sphere`, "
        "the cube's seamless border `pad_cube` and the tone curve; "
        "`render_normal_mapped`, `draw_frames` and the MikkTSpace frames; "
        "`displaced_shading`, `normal_map_shading`, the torus's texture `height_to_normals` "
        "and frames; `shade_brute_force`, `shade_split_sum` and the tone map) and, "
        "separately, the FLIP maps the sheet shows (OpenImageIO's `FLIP_diff`). "
        "Target: the process at most 2x the renders and FLIP maps it shows "
        "(`ratio`); `ratio, views only` leaves the FLIP maps out. "
        "`preview normals` of a 2K pair: at most 6 s and 700 MiB.",
        "",
        "| preview | process wall s | CPU s | peak MiB | views wall s | CPU s "
        "| FLIP maps wall s | CPU s | ratio wall | CPU | ratio, views only: wall | CPU | met |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|",
    ]
    for name, (seconds, cpu, mib), shown in process_rows:
        (view_wall, view_cpu), (flip_wall, flip_cpu) = shown
        ratio_wall = seconds / (view_wall + flip_wall)
        ratio_cpu = cpu / (view_cpu + flip_cpu)
        met_text = "2x: " + ("yes" if ratio_wall <= 2.0 else "**no**")
        if "2K pair" in name:
            budget = seconds <= 6.0 and mib <= 700
            met_text += "; 6 s, 700 MiB: " + ("yes" if budget else "**no**")
        lines.append(
            f"| {name} | {seconds:.2f} | {cpu:.2f} | {mib:.0f} | {view_wall:.2f} | "
            f"{view_cpu:.2f} | {flip_wall:.2f} | {flip_cpu:.2f} | {ratio_wall:.2f} | "
            f"{ratio_cpu:.2f} | {seconds / view_wall:.2f} | {cpu / view_cpu:.2f} | {met_text} |"
        )
    text = "\n".join(lines) + "\n"
    args.output.write_text(text)
    print(text)


def shown_in_fresh_processes(args: list[str], repeat: int):
    """Median (wall, CPU) of the views and of the FLIP maps of ``envtool ARGS``.

    Each run is a fresh process of ``benchmarks/_shown.py``, which times the
    functions that draw what the sheet shows inside the command, under the
    conditions of the process measured beside it (first use, cold memory).
    """
    views, flips = [], []
    with tempfile.TemporaryDirectory() as folder:
        report = Path(folder) / "shown.json"
        for _ in range(repeat):
            subprocess.run(
                [sys.executable, str(Path(__file__).with_name("_shown.py")), str(report), *args],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                check=True,
            )
            totals = json.loads(report.read_text())
            views.append(totals["view"])
            flips.append(totals["flip"])

    def median(pairs):
        return statistics.median(p[0] for p in pairs), statistics.median(p[1] for p in pairs)

    return median(views), median(flips)


def whole_previews(folder: Path, mesh, faces, repeat: int):
    """Each preview's whole process and, in fresh processes, the renders its sheet shows."""
    from envtool.core.conventions import FACE_TOKENS
    from envtool.io.images import write_image

    sheet = str(folder / "sheet.png")
    rows = []

    def measure(name, cli_args):
        command = ["preview", *cli_args, "-o", sheet]
        rows.append(
            (name, whole_process(command, repeat), shown_in_fresh_processes(command, repeat))
        )

    for token, face in zip(FACE_TOKENS, faces, strict=True):
        write_image(folder / f"c_{token}.exr", face, float_type="float")
    cube = str(folder / "c_{face}.exr")
    size = faces.shape[1]
    measure(f"preview cube, {size} cube ({environment_name}), six 512 views", ["cube", cube])
    measure(
        "preview cube --against the lat-long, the same, 18 panels",
        ["cube", cube, "--against", str(environment)],
    )

    obj = folder / "torus.obj"
    lines_obj = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.positions]
    lines_obj += [f"vt {u:.9g} {v:.9g}" for u, v in mesh.uvs]
    lines_obj += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.normals]
    lines_obj += ["f " + " ".join(f"{i + 1}/{i + 1}/{i + 1}" for i in f) for f in mesh.faces]
    obj.write_text("\n".join(lines_obj) + "\n")
    triangles = mesh.faces.shape[0]
    measure(
        f"preview tangents, torus OBJ ({triangles} triangles), three views",
        ["tangents", str(obj)],
    )
    measure(
        "preview tangents, samples/panel.gltf (384 triangles, its normal map), three views",
        ["tangents", str(SAMPLES / "panel.gltf"), "--normal-map", str(SAMPLES / "normal_gl.png")],
    )

    pairs = [
        (
            "samples/normal_gl.png + height.png (512x512)",
            SAMPLES / "normal_gl.png",
            SAMPLES / "height.png",
            "opengl",
        )
    ]
    if (METAL / "Metal08_nrm.jpg").exists():
        pairs.append(
            (
                "Metal08 2K pair (2048x2048)",
                METAL / "Metal08_nrm.jpg",
                METAL / "Metal08_disp.jpg",
                "directx",
            )
        )
    for name, normal_map, height, convention in pairs:
        measure(
            f"preview normals, {name}",
            [
                "normals",
                str(normal_map),
                "--height",
                str(height),
                "--normal-convention",
                convention,
            ],
        )

    chain, irradiance, lut = folder / "sky.ktx2", folder / "irr.ktx2", folder / "lut.exr"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "envtool",
            "ibl",
            str(SAMPLES / "sky.hdr"),
            "-o",
            str(chain),
            "--size",
            "128",
            "--irradiance",
            str(irradiance),
            "--brdf-lut",
            str(lut),
            "-q",
        ],
        check=True,
    )
    measure(
        "preview ibl, samples/sky.hdr prefiltered at 128, ten 64-pixel spheres",
        ["ibl", str(chain), "--irradiance", str(irradiance), "--brdf-lut", str(lut)],
    )
    return rows


if __name__ == "__main__":
    main()
