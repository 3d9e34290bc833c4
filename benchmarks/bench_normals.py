"""Benchmark of `envtool bake-normals`; writes docs/_perf_normals.md and the figures.

Run once (the machine is shared): ``python benchmarks/bench_normals.py``
(``--figures-only`` renders docs/img/normals_*.png and skips the timings).

Measured:

* speed, 4096 x 4096 float32 height map, each kernel: the compute of
  :func:`envtool.core.normals.height.height_to_normals` in this process (best of
  ``--repeat``), and whole ``envtool bake-normals`` processes (float EXR and
  8-bit PNG output) under ``/usr/bin/time -v``: wall seconds, the command's own
  compute figure and the peak resident memory of the process, compared with the
  float32 output size ``4096 * 4096 * 3 * 4`` bytes (target: at most 4x);
* issue 14's workload: a 16-bit PNG height map to a 16-bit PNG normal map,
  whole process, medians of ``--repeat`` runs per ``--compression`` level;
* ``--match`` on a generated pair (analytic normals, known strength) and on the
  real pairs in ``../shared/assets/height_normal`` (where present), with the
  refits after ``--prefilter`` that decide the terracing advice;
* accuracy against analytic normals, each kernel, on 1024 x 1024 fields (the
  errors depend on the periods in texels, not on the map size): sines of
  periods 4, 8, 16 and 64 texels with 45 degree peak slopes, a paraboloid, and
  the same fields quantised to 8 bits, without and with ``--prefilter``.

The figures are lit with a Lambert shading written here, from normal maps that
envtool bakes from height maps generated here.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _machine import cpu_model  # benchmarks/ is on sys.path when run as a script

ROOT = Path(__file__).resolve().parents[1]
#: third-party height/normal pairs (read only; ENVTOOL_SHARED_ASSETS as in tests/_paths.py)
ASSETS = Path(os.environ.get("ENVTOOL_SHARED_ASSETS") or ROOT.parent / "shared" / "assets")
ASSETS = ASSETS / "height_normal"
OUTPUT = ROOT / "docs" / "_perf_normals.md"
IMG = ROOT / "docs" / "img"
KERNELS = ("central", "sobel", "scharr", "prewitt")


def machine() -> str:
    cpu = cpu_model()
    python = platform.python_version()
    return f"{cpu}, {os.cpu_count()} cores, Python {python}, numpy {np.__version__}"


# ------------------------------------------------------------------ fields


def grid(n):
    rows, cols = np.mgrid[0:n, 0:n].astype(np.float64)
    return cols, -rows  # x right, y up


def sine_field(n, period):
    """sin(wx) cos(wy) with amplitude 1 / w: peak slope 1 (45 degrees)."""
    x, y = grid(n)
    w = 2 * math.pi / period
    h = np.sin(w * x) * np.cos(w * y) / w
    nx = -np.cos(w * x) * np.cos(w * y)
    ny = np.sin(w * x) * np.sin(w * y)
    return h, nx, ny


def paraboloid_field(n, slope=1.0):
    """slope ((x - c)^2 + (y + c)^2) / n: ``slope`` at the middle of each edge."""
    x, y = grid(n)
    c = (n - 1) / 2
    h = slope * ((x - c) ** 2 + (y + c) ** 2) / n
    return h, -2 * slope * (x - c) / n, -2 * slope * (y + c) / n


def analytic_normals(nx, ny):
    v = np.stack([nx, ny, np.ones_like(nx)], -1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def accuracy_table(n=1024):
    from envtool.core.normals.height import angular_error, gaussian_prefilter, height_to_normals

    fields = [(f"sine, period {p}", *sine_field(n, p), "repeat") for p in (4, 8, 16, 64)]
    fields.append(("paraboloid, edge slope 1", *paraboloid_field(n), "mirror"))
    fields.append(("paraboloid, edge slope 0.1", *paraboloid_field(n, 0.1), "mirror"))
    rows = []
    for name, h, nx, ny, wrap in fields:
        truth = analytic_normals(nx, ny)
        lo, hi = float(h.min()), float(h.max())
        span = hi - lo
        unit_h = ((h - lo) / span).astype(np.float32)
        q8 = (np.rint(unit_h * 255) / 255).astype(np.float32)
        inner = (slice(1, -1), slice(1, -1)) if wrap == "mirror" else (slice(None), slice(None))
        variants = [
            ("float", unit_h, 0.0),
            ("8-bit", q8, 0.0),
            ("8-bit, --prefilter 1", q8, 1.0),
            ("8-bit, --prefilter 2", q8, 2.0),
        ]
        for variant, hv, sigma in variants:
            if sigma and "sine" in name and "64" not in name:
                continue  # a blur of 1-2 texels is meant for slow slopes, not 4-16 texel waves
            src = gaussian_prefilter(hv, sigma, wrap=wrap) if sigma else hv
            cells = []
            for kernel in KERNELS:
                nrm = height_to_normals(src, strength=span, kernel=kernel, wrap=wrap)
                err = np.degrees(angular_error(nrm[inner], truth[inner]))
                cells.append((float(err.mean()), float(err.max())))
            rows.append((name, variant, cells))
            print(name, variant, " ".join(f"{m:.3g}/{x:.3g}" for m, x in cells), flush=True)
    return rows


# ------------------------------------------------------------------ speed


def compute_seconds(h, repeat):
    from envtool.core.normals.height import height_to_normals

    out = {}
    for kernel in KERNELS:
        times = []
        for _ in range(repeat):
            start = time.perf_counter()
            n = height_to_normals(h, strength=20.0, kernel=kernel)
            times.append(time.perf_counter() - start)
            del n
        out[kernel] = min(times)
        print(f"compute {kernel}: {out[kernel]:.3f} s", flush=True)
    return out


def process_run(height, output, kernel):
    envtool = Path(sys.executable).with_name("envtool")
    cmd = [
        "/usr/bin/time",
        "-v",
        str(envtool),
        "bake-normals",
        str(height),
        "-o",
        str(output),
        "--kernel",
        kernel,
        "--strength",
        "20",
        "--json",
    ]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr)
    (report,) = json.loads(proc.stdout)["results"]
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr).group(1))
    return {
        "wall": wall,
        "seconds": report["seconds"],
        "compute": report["compute_seconds"],
        "rss": rss_kb * 1024,
    }


def timed_process(args):
    """Wall seconds and peak RSS bytes of one ``envtool`` process under ``/usr/bin/time -v``."""
    envtool = Path(sys.executable).with_name("envtool")
    start = time.perf_counter()
    proc = subprocess.run(
        ["/usr/bin/time", "-v", str(envtool), *map(str, args)], capture_output=True, text=True
    )
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr)
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr).group(1))
    user = float(re.search(r"User time \(seconds\): ([\d.]+)", proc.stderr).group(1))
    system = float(re.search(r"System time \(seconds\): ([\d.]+)", proc.stderr).group(1))
    return wall, rss_kb * 1024, user + system


def png16_table(workdir, size=4096, repeat=3):
    """Issue 14's workload: a 16-bit PNG height map to a 16-bit PNG normal map, whole process.

    Medians of ``repeat`` alternating runs per compression level (1 is the default).
    """
    from envtool.io.images import write_image

    h, _, _ = sine_field(size, 64)
    h = (h - h.min()) / (h.max() - h.min())
    h = (0.5 * h + 0.25 + 0.002 * np.random.default_rng(0).random(h.shape)).astype(np.float32)
    height = Path(workdir) / "height16.png"
    write_image(height, h, bits=16, colorspace="data")  # libpng's default level, as tools write
    del h
    levels = ("1", "0", "6", "9")
    runs = {level: [] for level in levels}
    for _ in range(repeat):
        for level in levels:
            out = Path(workdir) / f"n16_{level}.png"
            args = ["bake-normals", height, "-o", out, "--bits", "16", "--strength", "20"]
            wall, rss, cpu = timed_process([*args, "--compression", level, "--quiet"])
            runs[level].append((wall, rss, cpu, out.stat().st_size))
            print(f"png16 level {level}: {wall:.2f} s (CPU {cpu:.2f} s) {rss / 2**20:.0f} MiB")
    rows = []
    for level in levels:
        walls, rsss, cpus, sizes = zip(*runs[level], strict=True)
        rows.append(
            (
                level,
                float(np.median(walls)),
                float(np.median(rsss)),
                float(np.median(cpus)),
                sizes[0],
            )
        )
    return rows, height.stat().st_size, os.getloadavg()[0]


def match_table():
    """--match on a generated pair (analytic normals) and on the real pairs, with prefilters."""
    from envtool.core.normals.encoding import decode_normals
    from envtool.core.normals.prefilter import gaussian_prefilter
    from envtool.core.normals.strength import fit_strength
    from envtool.io.images import read_image

    rows = []
    h, truth, span = generated_pair()
    fit = fit_strength(h, truth)
    rows.append(("generated: sines, 16-bit heights, analytic normals", span, fit, []))
    real = [
        (
            "ambientCG Chip005 (GL)",
            "ambientcg_Chip005/Chip005_1K_Displacement.jpg",
            "ambientcg_Chip005/Chip005_1K_NormalGL.jpg",
            "opengl",
        ),
        (
            "ambientCG Moss002 (GL)",
            "ambientcg_Moss002/Moss002_1K_Displacement.jpg",
            "ambientcg_Moss002/Moss002_1K_NormalGL.jpg",
            "opengl",
        ),
        (
            "ambientCG Ice002 (GL)",
            "ambientcg_Ice002/Ice002_1K-JPG_Displacement.jpg",
            "ambientcg_Ice002/Ice002_1K-JPG_NormalGL.jpg",
            "opengl",
        ),
        (
            "cc0textures Metal08 (DX)",
            "cc0textures_Metal08_2K/Metal08_disp.jpg",
            "cc0textures_Metal08_2K/Metal08_nrm.jpg",
            "directx",
        ),
    ]
    for name, height_file, normal_file, convention in real:
        if not (ASSETS / height_file).exists():
            print("missing", ASSETS / height_file)
            continue
        hr = read_image(ASSETS / height_file, colorspace="data").pixels[..., 0]
        ref = decode_normals(read_image(ASSETS / normal_file, colorspace="data").pixels)
        fit = fit_strength(hr, ref, convention=convention)
        blurred = []
        for sigma in (0.5, 1.0, 2.0):
            again = fit_strength(gaussian_prefilter(hr, sigma), ref, convention=convention)
            blurred.append((sigma, again.strength, again.mean_error_deg))
        rows.append((name, None, fit, blurred))
        print(name, fit, blurred, flush=True)
    return rows


def generated_pair(n=512):
    """Heights (16-bit codes) of a sum of sines and the analytic normals of the surface."""
    x, y = grid(n)
    w1, w2 = 2 * math.pi / 64, 2 * math.pi / 24
    z = 6.0 * np.sin(w1 * x) * np.cos(w1 * y) + 1.5 * np.sin(w2 * (x + y))  # texel units
    dzdx = 6.0 * w1 * np.cos(w1 * x) * np.cos(w1 * y) + 1.5 * w2 * np.cos(w2 * (x + y))
    dzdy = -6.0 * w1 * np.sin(w1 * x) * np.sin(w1 * y) + 1.5 * w2 * np.cos(w2 * (x + y))
    lo, span = float(z.min()), float(z.max() - z.min())
    h = (np.rint((z - lo) / span * 65535) / 65535).astype(np.float32)
    return h, analytic_normals(-dzdx, -dzdy), span


def speed_table(size, repeat, workdir):
    from envtool.io.images import write_image

    h, _, _ = sine_field(size, 64)
    h = h.astype(np.float32)
    h += 0.01 * np.random.default_rng(0).standard_normal(h.shape).astype(np.float32)
    height = Path(workdir) / "height.exr"
    write_image(height, h, bits=32, colorspace="data")
    compute = compute_seconds(h, repeat)
    del h
    io = io_seconds(height, workdir)
    rows = []
    for kernel in KERNELS:
        for ext in (".exr", ".png"):
            r = process_run(height, Path(workdir) / f"n{ext}", kernel)
            print(f"process {kernel} {ext}: {r}", flush=True)
            rows.append((kernel, ext, compute[kernel], r))
    return rows, io


def io_seconds(height, workdir):
    """Seconds to read the height map and to write its normal map, in this process."""
    from envtool.core.normals.height import encode_normals, height_to_normals
    from envtool.io.images import read_image, write_image

    start = time.perf_counter()
    h = read_image(height, colorspace="data").pixels[..., 0]
    io = {"read": time.perf_counter() - start}
    n = encode_normals(height_to_normals(h, strength=20.0))
    for ext, bits, compression in ((".exr", 32, "zips"), (".png", 8, "1")):
        start = time.perf_counter()
        write_image(
            Path(workdir) / f"io{ext}", n, bits=bits, colorspace="data", compression=compression
        )
        io[ext] = time.perf_counter() - start
    print("io", io, flush=True)
    return io


# ------------------------------------------------------------------ figures


def lambert(normals, light=(-1.0, 1.0, 0.7), albedo=0.8, ambient=0.08):
    """Lambert shading of tangent-space normals (OpenGL convention, y up the image)."""
    light = np.asarray(light) / np.linalg.norm(light)
    return ambient + albedo * np.clip(normals @ light, 0, None)


def figures():
    from envtool.core.normals.height import gaussian_prefilter, height_to_normals
    from envtool.io.images import write_image

    IMG.mkdir(parents=True, exist_ok=True)
    # 1. a generated height map (rivets on a wavy plate) baked at two strengths and
    # the other convention, lit the same way
    n = 384
    x, y = grid(n)
    cx, cy = np.mod(x, 64) - 32, np.mod(-y, 64) - 32
    rivets = np.clip(1 - (cx**2 + cy**2) / 14.0**2, 0, None) ** 0.5
    plate = 0.15 * np.sin(2 * math.pi * x / 192) * np.cos(2 * math.pi * y / 128)
    h = ((rivets + plate - plate.min()) / (1 + np.ptp(plate))).astype(np.float32)
    panels = [
        lambert(height_to_normals(h, strength=8.0)),
        lambert(height_to_normals(h, strength=24.0)),
        lambert(height_to_normals(h, strength=8.0, convention="directx")),
    ]
    gap = np.ones((n, 8))
    strip = np.concatenate([panels[0], gap, panels[1], gap, panels[2]], axis=1)
    write_image(IMG / "normals_rivets_lit.png", np.clip(strip, 0, 1), bits=8, colorspace="srgb")

    # 2. terracing: an 8-bit paraboloid at strength 60, without and with --prefilter
    n = 256
    x, y = grid(n)
    c = (n - 1) / 2
    dome = 1 - ((x - c) ** 2 + (y + c) ** 2) / (2 * c * c)
    q = (np.rint(np.clip(dome, 0, 1) * 255) / 255).astype(np.float32)
    k = 60.0
    exact = height_to_normals(np.clip(dome, 0, 1).astype(np.float32), strength=k, wrap="clamp")
    raw = height_to_normals(q, strength=k, wrap="clamp")
    cured = height_to_normals(gaussian_prefilter(q, 1.5, wrap="clamp"), strength=k, wrap="clamp")
    gap = np.ones((n, 6))
    strip = np.concatenate([lambert(exact), gap, lambert(raw), gap, lambert(cured)], axis=1)
    write_image(IMG / "normals_terracing.png", np.clip(strip, 0, 1), bits=8, colorspace="srgb")
    print("figures written to", IMG)


# ------------------------------------------------------------------ report


def write_report(path, speed, accuracy, size, repeat, png16, matches):
    speed, io = speed
    png16_rows, png16_input, png16_load = png16
    out_bytes = size * size * 3 * 4
    lines = [
        "### `envtool bake-normals`",
        "",
        f"Measured {datetime.date.today().isoformat()} on {machine()} by "
        "`python benchmarks/bench_normals.py`, with the machine shared with other work (load "
        f"average {LOAD_AT_START:.1f} at the start on {os.cpu_count()} cores): single-run "
        "process figures vary by up to 2x from run to run.",
        "",
        f"**Speed and memory**, {size} x {size} float32 height map (float EXR input, a "
        "64-texel sine plus noise), strength 20. *Compute* is "
        f"`height_to_normals` in one warm process (best of {repeat}); *process* is a whole "
        "`envtool bake-normals` run under `/usr/bin/time -v` (start-up, read, compute, encode, "
        "write), with its own compute figure (which includes first-touching the output memory) "
        f"and its peak resident memory, also as a multiple of the float32 output "
        f"({out_bytes / 2**20:.0f} MiB; target: at most 4x).",
        "",
        "| kernel | output | compute (s) | process compute (s) | process wall (s) "
        "| peak RSS (MiB) | x output |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for kernel, ext, compute, r in speed:
        lines.append(
            f"| {kernel} | {'float EXR' if ext == '.exr' else '8-bit PNG'} | {compute:.3f} | "
            f"{r['compute']:.3f} | {r['wall']:.2f} | {r['rss'] / 2**20:.0f} | "
            f"{r['rss'] / out_bytes:.2f} |"
        )
    lines += [
        "",
        f"The rest of a process's wall time is start-up, reading ({io['read']:.2f} s for the "
        f"64 MiB float EXR, measured alone) and writing ({io['.exr']:.2f} s for the zips float "
        f"EXR, {io['.png']:.2f} s for the 8-bit PNG at the default level 1).",
        "",
        f"**16-bit PNG to 16-bit PNG**, whole process (target: at most 3 s): a {size} x {size} "
        f"16-bit PNG height map ({png16_input / 2**20:.0f} MiB, written at libpng's default "
        "level) to a 16-bit PNG normal map, `--strength 20 --quiet`, by `--compression` level; "
        f"medians of {repeat} alternating runs (load average {png16_load:.1f} at the end "
        "of the runs). *CPU* is the process's user + system time, which the load does not "
        "inflate: on an idle 2-core machine the wall time is at most about that (the deflate "
        "thread overlaps the baking). Level 1 is the default; levels 1-3 use ISA-L's "
        "deflate, 4-9 zlib's, always with the PNG *Up* filter (`envtool/io/png.py`).",
        "",
        "| `--compression` | process wall (s) | process CPU (s) | peak RSS (MiB) | file (MiB) |",
        "|---|---:|---:|---:|---:|",
    ]
    for level, wall, rss, cpu, nbytes in png16_rows:
        default = " (default)" if level == "1" else ""
        lines.append(
            f"| {level}{default} | {wall:.2f} | {cpu:.2f} | {rss / 2**20:.0f} | "
            f"{nbytes / 2**20:.1f} |"
        )
    lines += [
        "",
        "**`--match`**: the strength fitted to a reference normal map (least squares on the "
        "slopes, then a golden-section search of the mean angular error), and the mean error at "
        "the fit. The generated pair is a 512 x 512 sum of sines whose heights are stored as "
        "16-bit codes of 0..1 and whose reference is the analytic normal of the surface: the "
        "true strength is the heights' span in texels. The real pairs are the authors' "
        "8-bit JPEG displacement and normal maps; the last columns refit after a "
        "`--prefilter` of 0.5, 1 and 2 texels (the evidence behind the terracing advice).",
        "",
        "| pair | true k | fitted k | mean error (deg) | prefilter 0.5 / 1 / 2: error (deg) |",
        "|---|---:|---:|---:|---|",
    ]
    for name, truth, fit, blurred in matches:
        true_k = f"{truth:.3f}" if truth is not None else "-"
        blur = " / ".join(f"{e:.2f}" for _, _, e in blurred) if blurred else "-"
        lines.append(
            f"| {name} | {true_k} | {fit.strength:.3f} | {fit.mean_error_deg:.3f} | {blur} |"
        )
    lines += [
        "",
        "**Accuracy** against analytic normals, 1024 x 1024, mean / max angular error in "
        "degrees (the map's heights normalised to [0, 1] and the strength set to their range, "
        "so the normals are the analytic ones; sines repeat, the paraboloid is mirrored and "
        "its border texels left out). Sines are `sin(wx) cos(wy) / w` (peak slope 45 degrees).",
        "",
        "| field | heights | " + " | ".join(KERNELS) + " |",
        "|---|---|" + "---:|" * len(KERNELS),
    ]
    for name, variant, cells in accuracy:
        lines.append(
            f"| {name} | {variant} | " + " | ".join(f"{m:.3g} / {x:.3g}" for m, x in cells) + " |"
        )
    lines += [
        "",
        "Reading the table: float heights show each kernel's own discrete response (the "
        "quadratic paraboloid is exact up to float32 rounding; fast sines lose amplitude, "
        "least with `central`). 8-bit heights add terracing wherever the slope is gentle "
        "compared with one level per texel; `--prefilter` removes most of it (means drop "
        "2.5-20x) where terraces are narrower than a few sigma, but 255 levels cannot describe "
        "the 512-texel-high paraboloid, whose first terrace around its flat bottom is over 60 "
        "texels wide: its maximum error stays large whatever the blur.",
        "",
    ]
    Path(path).write_text("\n".join(lines))
    print("wrote", path)


LOAD_AT_START = os.getloadavg()[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=4096)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--output", type=Path, default=OUTPUT)
    parser.add_argument("--figures-only", action="store_true")
    args = parser.parse_args()
    figures()
    if args.figures_only:
        return
    with tempfile.TemporaryDirectory() as workdir:
        png16 = png16_table(workdir, args.size, args.repeat)
        speed = speed_table(args.size, args.repeat, workdir)
    matches = match_table()
    accuracy = accuracy_table()
    write_report(args.output, speed, accuracy, args.size, args.repeat, png16, matches)


if __name__ == "__main__":
    main()
