"""Benchmark ``envtool.core.tangents.mikktspace``: both methods, 10k to 1M triangles.

Meshes are UV tori (``n_major x n_minor`` quads split in two, UV seams along both
circles: the last column and row of vertices repeat the first ones with u = 1 or
v = 1) and, at each size, the same torus with the left half of its UVs mirrored
(``u -> 1 - u``), so that MikkTSpace has to split groups at the mirror seam.

For every size and method: wall time of :func:`vertex_tangents` (best of
``--repeat``), peak traced memory (tracemalloc, numpy's allocations included),
and the angle between the Lengyel and the MikkTSpace tangents (median, 99th
percentile, max) and the share of corners whose sign ``w`` differs.

Writes the table to ``docs/_perf_tangents.md`` (machine, date, figures).
Usage: ``python benchmarks/bench_tangents.py [--sizes 10000,100000,1000000] [--repeat 1]``
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time
import tracemalloc
from pathlib import Path

import numpy as np

from envtool.core.tangents.mikktspace import vertex_tangents


def torus(n_triangles: int, *, mirrored: bool = False, major: float = 1.0, minor: float = 0.35):
    """A UV torus with about ``n_triangles`` triangles and seams; returns p, n, uv, faces."""
    quads = max(n_triangles // 2, 8)
    n_minor = max(int(round(np.sqrt(quads / 3.0))), 3)
    n_major = max(quads // n_minor, 3)
    u = np.linspace(0.0, 1.0, n_major + 1)
    v = np.linspace(0.0, 1.0, n_minor + 1)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    phi, theta = 2 * np.pi * uu, 2 * np.pi * vv
    ring = major + minor * np.cos(theta)
    p = np.stack([ring * np.cos(phi), ring * np.sin(phi), minor * np.sin(theta)], -1)
    n = np.stack([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), np.sin(theta)], -1)
    uv = np.stack([uu, vv], -1)
    if mirrored:
        uv[..., 0] = np.where(uu > 0.5, 1.0 - uu, uu)
    idx = np.arange((n_major + 1) * (n_minor + 1)).reshape(n_major + 1, n_minor + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return (
        p.reshape(-1, 3).astype(np.float32),
        n.reshape(-1, 3).astype(np.float32),
        uv.reshape(-1, 2).astype(np.float32),
        faces,
    )


def measure(args, method: str, repeat: int):
    best = np.inf
    best_cpu = np.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        result = vertex_tangents(*args, method=method)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    tracemalloc.start()
    vertex_tangents(*args, method=method)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return result, best, best_cpu, peak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000,100000,1000000")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument(
        "--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "_perf_tangents.md")
    )
    opts = parser.parse_args()
    rows = []
    for size in [int(s) for s in opts.sizes.split(",")]:
        for mirrored in (False, True):
            mesh = torus(size, mirrored=mirrored)
            m_res, m_time, m_cpu, m_peak = measure(mesh, "mikktspace", opts.repeat)
            l_res, l_time, l_cpu, l_peak = measure(mesh, "lengyel", opts.repeat)
            cos = np.clip(
                np.einsum("ij,ij->i", m_res.tangents[:, :3], l_res.tangents[:, :3]), -1, 1
            )
            angle = np.degrees(np.arccos(cos))
            w_diff = float(np.mean(m_res.tangents[:, 3] != l_res.tangents[:, 3]))
            rows.append(
                (
                    len(mesh[3]),
                    "mirrored" if mirrored else "plain",
                    m_time,
                    m_cpu,
                    m_peak / 2**20,
                    l_time,
                    l_cpu,
                    l_peak / 2**20,
                    np.median(angle),
                    np.percentile(angle, 99),
                    angle.max(),
                    100 * w_diff,
                )
            )
            print(rows[-1], flush=True)
    cpu = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    lines = [
        "### `envtool tangents` (core `vertex_tangents`)",
        "",
        f"Machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}. Date: {datetime.date.today().isoformat()}; load average "
        f"at the end {os.getloadavg()[0]:.1f} (other work on the machine). "
        "Script: `benchmarks/bench_tangents.py`.",
        "",
        "UV tori with seams (plain) and with half the UVs mirrored; time is the best of "
        f"{opts.repeat} run(s) of `vertex_tangents` (wall clock, and in brackets the process "
        "CPU time: the machine is shared, so wall time includes waiting for a core), memory "
        "the peak traced by tracemalloc; "
        "the angle is between Lengyel's and MikkTSpace's tangent at each corner.",
        "Targets: MikkTSpace 1M triangles <= 10 s and <= 2 GiB; Lengyel <= 2 s.",
        "",
        "| triangles | UVs | mikktspace s (cpu s) | mikktspace MiB | lengyel s (cpu s) "
        "| lengyel MiB | angle median deg | angle p99 deg | angle max deg | w differs % |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r[0]:,} | {r[1]} | {r[2]:.2f} ({r[3]:.2f}) | {r[4]:.0f} "
            f"| {r[5]:.2f} ({r[6]:.2f}) | {r[7]:.0f} | {r[8]:.4f} | {r[9]:.4f} "
            f"| {r[10]:.1f} | {r[11]:.2f} |"
        )
    Path(opts.out).write_text("\n".join(lines) + "\n")
    print("wrote", opts.out)


if __name__ == "__main__":
    main()
