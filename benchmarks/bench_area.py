"""Speed and memory of the exact area filter (``envtool.core.cube.area``), compute only.

    python benchmarks/bench_area.py

The workload of issue 14: a 6000 x 3000 lat-long map to six 1024 faces (and
256 faces), where ``auto`` picks the area filter. Two sources: a generated
smooth-plus-noise field (always), and ESO's Milky Way JPEG from the shared
assets where present (``ENVTOOL_SHARED_ASSETS``). Both are float32 RGB in
memory before the clock starts: decoding and writing are not timed.

For each: best of 3 of ``projection_to_cube(image, "latlong", N, filter="area")``
on the default thread pool, its wall time and CPU time (``time.process_time``,
all threads), the same single-threaded, then one more run under ``tracemalloc``
for the peak traced heap (the output faces included; the input is not), and the
energy error ``|sum faces Omega - sum pixels Omega| / sum pixels Omega``.
Writes ``docs/_perf_area.md``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from _machine import cpu_model  # benchmarks/ is on sys.path when run as a script

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from _paths import ASSETS  # noqa: E402

from envtool.core import conventions  # noqa: E402
from envtool.core._shared import parallel  # noqa: E402
from envtool.core.cube import projections  # noqa: E402

ESO = ASSETS / "equirect_ldr" / "eso0932a_milky_way_6000x3000.jpg"
SIZES = (1024, 256)
REPEATS = 3


def generated_field(height: int = 3000, width: int = 6000, seed: int = 14) -> np.ndarray:
    """Low-order harmonics of longitude and latitude plus uniform noise, float32 RGB."""
    phi = (np.arange(width) + 0.5) / width * 2 * np.pi
    lat = (0.5 - (np.arange(height) + 0.5) / height) * np.pi
    image = np.random.default_rng(seed).random((height, width, 3), dtype=np.float32)
    image *= np.float32(0.25)
    for c, (k, m) in enumerate([(1, 1), (3, 2), (5, 4)]):
        smooth = 0.5 + 0.3 * np.cos(m * lat)[:, None] * np.sin(k * phi + c)[None, :]
        image[..., c] += smooth.astype(np.float32)
    return image


def energy_error(image: np.ndarray, faces: np.ndarray) -> float:
    height, width = image.shape[:2]
    rows = conventions.latlong_pixel_solid_angles(height, width)
    source = np.einsum("hwc,h->c", image, rows, dtype=np.float64)
    omega = conventions.face_texel_solid_angles(faces.shape[1])
    cube = np.einsum("fijc,ij->c", faces, omega, dtype=np.float64)
    return float(np.max(np.abs(cube - source) / np.abs(source)))


def time_area(image: np.ndarray, size: int) -> dict:
    def run():
        return projections.projection_to_cube(image, "latlong", size, filter="area")

    def best():
        runs = []
        for _ in range(REPEATS):
            w, c = time.perf_counter(), time.process_time()
            run()
            runs.append((time.perf_counter() - w, time.process_time() - c))
        return min(runs)  # the fastest wall run and its CPU

    threads = parallel.worker_count()
    wall, cpu = best()
    saved = parallel.worker_count
    parallel.worker_count = lambda: 1
    try:
        wall1, cpu1 = best()
    finally:
        parallel.worker_count = saved
    tracemalloc.start()
    faces = run()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {
        "threads": threads,
        "wall": wall,
        "cpu": cpu,
        "wall1": wall1,
        "cpu1": cpu1,
        "peak": peak / 2**20,
        "extra": (peak - faces.nbytes) / 2**20,
        "energy": energy_error(image, faces),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "_perf_area.md"))
    args = parser.parse_args()
    load_start = os.getloadavg()[0]
    sources = [("generated smooth + noise field, 6000x3000", generated_field())]
    if ESO.exists():
        from envtool.io.images import read_image

        pixels = read_image(ESO).pixels
        sources.append((f"ESO Milky Way JPEG ({ESO.name})", np.ascontiguousarray(pixels)))
    else:
        print(f"skipping the ESO image: {ESO} is missing", file=sys.stderr)
    rows = []
    for name, image in sources:
        for size in SIZES:
            r = time_area(image, size)
            rows.append((name, size, r))
            print(name, size, {k: round(v, 3) for k, v in r.items()}, flush=True)
    load_end = os.getloadavg()[0]
    lines = [
        "### Exact area filter (issue 14's ESO workload)",
        "",
        f"Machine: {cpu_model()}, {os.cpu_count()} cores, 24 GiB, Python "
        f"{platform.python_version()}, numpy {np.__version__}. Date: "
        f"{datetime.date.today().isoformat()}; load average {load_start:.1f} at the start, "
        f"{load_end:.1f} at the end (other engineers' work shares the 2 cores: wall time "
        "includes waiting for a core; CPU time is all threads' user + system time). "
        "Script: `benchmarks/bench_area.py`.",
        "",
        'Compute only: `projection_to_cube(image, "latlong", N, filter="area")` on a float32 '
        "RGB image already in memory; best of 3 by wall time. Peak heap: `tracemalloc` over one "
        "more run, the output faces included, the input not; extra = peak minus the output.",
        "",
        "| source | N | threads | wall s | CPU s | 1 thread: wall s | CPU s | "
        "peak heap MiB | extra MiB | energy error |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, size, r in rows:
        lines.append(
            f"| {name} | {size} | {r['threads']} | {r['wall']:.2f} | {r['cpu']:.2f} | "
            f"{r['wall1']:.2f} | {r['cpu1']:.2f} | {r['peak']:.0f} | {r['extra']:.0f} | "
            f"{r['energy']:.1e} |"
        )
    lines += [
        "",
        "Budget (issue 14, the area filter's share of the 4 s / 700 MiB whole-process target "
        "for ESO to 1024 PNG faces): at most ~1.5 s wall on 2 cores, ~2.5 s CPU, ~250 MiB extra.",
    ]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
