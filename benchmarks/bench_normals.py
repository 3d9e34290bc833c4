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
* accuracy against analytic normals, each kernel, on 1024 x 1024 fields (the
  errors depend on the periods in texels, not on the map size): sines of
  periods 4, 8, 16 and 64 texels with 45 degree peak slopes, a paraboloid, and
  the same fields quantised to 8 bits, without and with ``--prefilter``.

The figures are lit with a Lambert shading written here, from normal maps that
envtool bakes.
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
ASSETS = ROOT / ".." / "shared" / "assets" / "height_normal"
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
    report = json.loads(proc.stdout)
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr).group(1))
    return {
        "wall": wall,
        "seconds": report["seconds"],
        "compute": report["compute_seconds"],
        "rss": rss_kb * 1024,
    }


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
    for ext, bits in ((".exr", 32), (".png", 8)):
        start = time.perf_counter()
        write_image(Path(workdir) / f"io{ext}", n, bits=bits, colorspace="data")
        io[ext] = time.perf_counter() - start
    print("io", io, flush=True)
    return io


# ------------------------------------------------------------------ figures


def lambert(normals, light=(-1.0, 1.0, 0.7), albedo=0.8, ambient=0.08):
    """Lambert shading of tangent-space normals (OpenGL convention, y up the image)."""
    light = np.asarray(light) / np.linalg.norm(light)
    return ambient + albedo * np.clip(normals @ light, 0, None)


def figures():
    from envtool.core.normals.height import decode_normals, gaussian_prefilter, height_to_normals
    from envtool.io.images import read_image, write_image

    IMG.mkdir(parents=True, exist_ok=True)
    # 1. a real height map: ours vs the author's OpenGL map vs their DirectX map read as OpenGL
    base = ASSETS / "ambientcg_Chip005"
    h = read_image(base / "Chip005_1K_Displacement.jpg", colorspace="data").pixels[..., 0]
    gl = decode_normals(read_image(base / "Chip005_1K_NormalGL.jpg", colorspace="data").pixels)
    dx = decode_normals(read_image(base / "Chip005_1K_NormalDX.jpg", colorspace="data").pixels)
    crop = (slice(256, 768), slice(256, 768))
    ours = height_to_normals(h, strength=4.2)
    panels = [lambert(ours[crop]), lambert(gl[crop]), lambert(dx[crop])]
    gap = np.ones((512, 8))
    strip = np.concatenate([panels[0], gap, panels[1], gap, panels[2]], axis=1)
    write_image(IMG / "normals_chip005_lit.png", np.clip(strip, 0, 1), bits=8, colorspace="srgb")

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


def write_report(path, speed, accuracy, size, repeat):
    speed, io = speed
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
        f"64 MiB float EXR, measured alone) and writing ({io['.exr']:.2f} s for the zip float "
        f"EXR, {io['.png']:.2f} s for the 8-bit PNG): OpenImageIO's compression of 200 MB of "
        "pixels, not the normals.",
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
        speed = speed_table(args.size, args.repeat, workdir)
    accuracy = accuracy_table()
    write_report(args.output, speed, accuracy, args.size, args.repeat)


if __name__ == "__main__":
    main()
