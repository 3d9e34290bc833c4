"""Throughput of ``envtool check`` over a folder of small generated assets.

Writes ``docs/_perf_check.md``: assets per second serially, with 2 local
processes and on a 2-worker Dask LocalCluster (loopback), and the overhead per
asset of each executor measured with a task that does nothing.

    python benchmarks/bench_check.py [--count 300]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shutil
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))


def noop(x):
    return x


def make_assets(root: Path, count: int) -> None:
    from test_core_rules import grid, per_vertex_tangents, smooth_cube, smooth_latlong
    from test_io_assets import normal_map

    from envtool.io.cubes import write_cube
    from envtool.io.images import write_image
    from envtool.io.meshes import write_gltf

    if root.exists():
        shutil.rmtree(root)
    root.mkdir(parents=True)
    p, n, uv, f = grid(32)
    t = per_vertex_tangents(p, n, uv, f)
    for i in range(count):
        k = i % 4
        if k == 0:
            write_image(root / f"n{i:04d}.png", normal_map(n=256, seed=i), colorspace="data")
        elif k == 1:
            write_image(root / f"pano{i:04d}.exr", smooth_latlong(128) * (1 + i % 7))
        elif k == 2:
            (root / f"sky{i:04d}").mkdir()
            write_cube(root / f"sky{i:04d}" / "{face}.exr", smooth_cube(32))
        else:
            write_gltf(root / f"mesh{i:04d}.gltf", p, n, uv, t, f)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=300)
    args = parser.parse_args()
    from envtool.io.assets import check_asset, find_assets

    from envtool.batch import run_tasks

    root = HERE / "_work" / "check_assets"
    make_assets(root, 2 * args.count)
    every = find_assets([root])
    tasks = every[::2]  # every second asset: the same mix, half the count
    rows = []  # (executor, seconds for tasks, seconds for every)
    ref = None

    def measure(name, **kw):
        nonlocal ref
        t_half, out = timed(lambda: run_tasks(check_asset, tasks, **kw))
        t_all, out_all = timed(lambda: run_tasks(check_asset, every, **kw))
        if ref is None:
            ref = out_all
        assert out_all == ref  # the same reports from every executor
        rows.append((name, t_half, t_all))

    measure("serial (1 process)")
    measure("--jobs 2 (processes)", jobs=2)
    overhead = {}
    overhead["serial (1 process)"] = timed(lambda: run_tasks(noop, list(range(len(tasks)))))[0]
    overhead["--jobs 2 (processes)"] = timed(
        lambda: run_tasks(noop, list(range(len(tasks))), jobs=2)
    )[0]
    try:
        from distributed import Client, LocalCluster

        with (
            LocalCluster(
                n_workers=2,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            ) as cluster,
            Client(cluster),
        ):
            addr = cluster.scheduler_address
            run_tasks(check_asset, tasks[:4], scheduler=addr)  # warm the workers' imports
            measure("Dask, 2 workers (running cluster)", scheduler=addr)
            overhead["Dask, 2 workers (running cluster)"] = timed(
                lambda: run_tasks(noop, list(range(len(tasks))), scheduler=addr)
            )[0]
        measure("--executor dask -j 2 (cluster started per run)", executor="dask", jobs=2)
    except ImportError:
        pass
    n = len(tasks)
    kinds = {}
    for r in ref[::2]:
        kinds[r.kind] = kinds.get(r.kind, 0) + 1
    lines = [
        "## envtool check throughput",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores (shared), "
        f"{platform.python_version()}, {platform.system()}; "
        f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC.",
        f"{n} generated assets ({', '.join(f'{v} {k}' for k, v in sorted(kinds.items()))}): "
        "256x256 8-bit normal maps, 256x128 half-float lat-long EXRs, six 32x32 EXR faces, "
        "2048-triangle glTFs with TANGENT. `benchmarks/bench_check.py`.",
        "",
        f"| executor | run of {n} (s) | assets / s, whole run | run of {2 * n} (s) | "
        "assets / s, steady | start-up (s) | overhead per asset, no-op task |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, t_half, t_all in rows:
        steady = n / max(t_all - t_half, 1e-9)
        startup = max(0.0, t_half - n / steady)
        over = overhead.get(name)
        lines.append(
            f"| {name} | {t_half:.2f} | {n / t_half:.0f} | {t_all:.2f} | "
            f"{steady:.0f} | {startup:.2f} | "
            + (f"{1e3 * over / n:.2f} ms |" if over is not None else "- |")
        )
    lines += [
        "",
        "*Whole run*: what one `envtool check` invocation sees, start-up included "
        "(spawning processes and importing numpy, OpenImageIO, scipy in each; for "
        "`--executor dask`, starting the cluster). *Steady*: the marginal rate, "
        f"{n} / (t({2 * n}) - t({n})), once the workers are up. *Start-up*: t({n}) minus "
        f"{n} assets at the steady rate. *Overhead per asset*: the time for {n} tasks that do "
        "nothing, divided by the count (pool start-up included for processes; a running "
        "cluster for Dask: scheduling and one round trip per task).",
        "",
        "The machine's two cores are shared with other jobs, so two workers are not twice one.",
    ]
    text = "\n".join(lines) + "\n"
    (HERE.parent / "docs" / "_perf_check.md").write_text(text)
    print(text)
    shutil.rmtree(root)


if __name__ == "__main__":
    main()
