"""Speed and accuracy of lat-long -> cube (``envtool convert``) against py360convert.

Run once (the machine is shared): ``python benchmarks/bench_convert.py``;
``--quick`` is a smoke version on a 1024 x 512 source that runs in seconds.
Writes ``docs/_perf_convert.md`` and ``docs/img/perf_convert.png`` (the smoke
run writes ``_quick`` variants into ``benchmarks/_work/`` instead).

What it measures (issue 2, item 10):

1. An analytic environment with sub-texel detail (``_truth.environment``):
   a smooth sky, von Mises-Fisher lobes from one source pixel to 0.3 rad wide
   (on a cube corner, face edges, the lat-long seam and the poles), a sun of
   0.004 rad and peak 50, and windowed stripes of period 3, 4, 5 and 8 source
   pixels.
2. The source: a 4096 x 2048 float32 RGB lat-long whose every pixel is the
   exact (Gauss-Legendre) solid-angle mean of that function over the pixel.
3. The truth: for 1024 and 128 faces, every texel the exact solid-angle mean
   over its footprint; converged (two quadrature orders compared).
4. For every envtool filter and py360convert mode: seconds (best of 3, compute
   only, one process, coordinate caches of both libraries cleared before each
   run), peak traced heap, RMSE over all texels and in a 2-texel band along
   every face edge relative to the truth's RMS, and the energy error.
5. The whole ``envtool convert`` process and a py360convert script on the same
   EXR: wall seconds and peak RSS (``/usr/bin/time -v``). Issue 14's
   whole-process workloads (cmft's, py360convert's, ESO's) are
   ``bench_whole.py``'s.
6. py360convert's face order and orientation, found from its source and
   verified with a direction-encoding map, and its sub-texel offset.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from _machine import cpu_model  # benchmarks/ is on sys.path when run as a script

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _truth  # noqa: E402

from envtool.core import conventions  # noqa: E402
from envtool.core._shared import parallel  # noqa: E402
from envtool.core.cube import projections  # noqa: E402

WORK = ROOT / "benchmarks" / "_work"
DOCS = ROOT / "docs"

ENVTOOL_FILTERS = ("nearest", "bilinear", "bicubic", "area", "auto")
PY360_MODES = ("nearest", "bilinear", "bicubic")
#: py360convert's ``cube_format="list"`` order is F R B L U D, i.e.
#: +Z +X -Z -X +Y -Y (utils.xyzcube); envtool face f is its entry PY360_INDEX[f].
#: Its faces need no flips: F has x right / y up (= +Z: sc = +x, tc = -y), R has
#: z decreasing to the right (= +X: sc = -z), B x decreasing (= -Z), L z
#: increasing (= -X), U row 0 at z = -1/2 (= +Y: tc = +z), D row 0 at z = +1/2
#: (= -Y: tc = -z). Checked numerically by ``orientation_check``.
PY360_INDEX = (1, 3, 4, 5, 0, 2)
#: edge band width in texels
BAND = 2


# ------------------------------------------------------------------ machine


def machine() -> dict:
    cpu = cpu_model()
    import scipy

    try:
        from importlib.metadata import version

        py360_version = version("py360convert")
    except Exception:  # pragma: no cover
        py360_version = "?"
    nproc = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
    try:
        import cv2  # noqa: F401

        opencv = "OpenCV installed, so py360convert uses cv2.remap"
    except ImportError:
        opencv = "OpenCV not installed, so py360convert uses scipy.ndimage.map_coordinates"
    return {
        "cpu": cpu,
        "nproc": nproc,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "py360convert": py360_version,
        "opencv": opencv,
        "envtool_threads": parallel.worker_count(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    }


def load() -> str:
    """The 1, 5 and 15 minute load averages."""
    return " / ".join(Path("/proc/loadavg").read_text().split()[:3])


def log(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", flush=True)


# ------------------------------------------------------------ source, truth


def cached(path: Path, compute):
    if path.exists():
        return np.load(path)
    value = compute()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npy")
    np.save(tmp, value)
    os.replace(tmp, path)
    return value


def make_source(features, height: int, width: int) -> np.ndarray:
    grid = _truth.LatLongGrid(height, width)
    return grid.to_image(_truth.area_means(features, grid)).astype(np.float32)


def make_truth(features, size: int) -> np.ndarray:
    grid = _truth.CubeGrid(size)
    return grid.to_image(_truth.area_means(features, grid)).astype(np.float32)


def convergence(features, grid, reference: np.ndarray, extra: int, sample: int, seed: int) -> dict:
    """Max and RMS difference between the cached means and ``extra`` more GL orders.

    On ``sample`` random cells plus every cell of every non-global feature's
    support (all the narrow lobes, the sun and the stripes), so the hard cells
    are all checked; relative to the RMS of the reference.
    """
    rng = np.random.default_rng(seed)
    cells = [rng.choice(grid.count, size=min(sample, grid.count), replace=False)]
    for feature in features:
        support = _truth._support_cells(grid, feature)
        if support is not None and support.size < grid.count // 4:
            cells.append(support)
    cells = np.unique(np.concatenate(cells))
    finer = _truth.area_means(features, grid, extra_order=extra, cells=cells)[cells]
    ref = reference.reshape(-1, 3)[cells].astype(np.float64)
    rms = float(np.sqrt(np.mean(reference.astype(np.float64) ** 2)))
    diff = np.abs(finer - ref)
    return {
        "cells": int(cells.size),
        "extra_order": extra,
        "max_rel_rms": float(diff.max() / rms),
        "rms_rel_rms": float(np.sqrt(np.mean(diff**2)) / rms),
    }


# ----------------------------------------------------------------- methods


def clear_caches() -> None:
    """Drop the coordinate caches of both libraries (each run is a fresh conversion)."""
    for module in (conventions, projections):
        for value in vars(module).values():
            if hasattr(value, "cache_clear"):
                value.cache_clear()
    from py360convert import utils

    for name in ("xyzcube", "equirect_uvgrid", "equirect_facetype"):
        getattr(utils, name).cache_clear()
    utils.EquirecSampler.__dict__["from_cubemap"].__func__.cache_clear()


def run_envtool(image: np.ndarray, size: int, filter_: str) -> np.ndarray:
    return projections.latlong_to_cube(image, size, filter=filter_)


def run_py360(image: np.ndarray, size: int, mode: str) -> np.ndarray:
    import py360convert

    faces = py360convert.e2c(image, face_w=size, mode=mode, cube_format="list")
    return np.stack([faces[i] for i in PY360_INDEX])


def timed_interleaved(functions: dict, repeat: int) -> dict:
    """Best-of-``repeat`` seconds of every function, the runs interleaved.

    Round ``r`` runs every function once (caches of both libraries cleared
    before each run), so a change in the machine's load hits all of them alike.
    Returns ``{key: (seconds, result of the last run)}``.
    """
    best = {key: math.inf for key in functions}
    results = {}
    for _ in range(repeat):
        for key, function in functions.items():
            clear_caches()
            start = time.perf_counter()
            results[key] = function()
            best[key] = min(best[key], time.perf_counter() - start)
    return {key: (best[key], results[key]) for key in functions}


def warm_seconds(function) -> float:
    """Seconds of a run right after another one (coordinate caches full)."""
    function()
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def peak_heap(function) -> float:
    """Peak traced heap in MiB during one cold run (numpy arrays are traced)."""
    clear_caches()
    tracemalloc.start()
    tracemalloc.reset_peak()
    try:
        function()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def sun_mask(sun, size: int) -> np.ndarray:
    """``(6, N, N)`` bool: texels whose footprint may meet the sun's support."""
    grid = _truth.CubeGrid(size)
    return np.isin(np.arange(grid.count), _truth._support_cells(grid, sun)).reshape(grid.shape)


def errors(faces: np.ndarray, truth: np.ndarray, source_energy: float, sun: np.ndarray) -> dict:
    n = truth.shape[1]
    band = np.zeros((n, n), bool)
    band[:BAND] = band[-BAND:] = True
    band[:, :BAND] = band[:, -BAND:] = True
    diff = faces.astype(np.float64) - truth
    rms = math.sqrt(float(np.mean(truth.astype(np.float64) ** 2)))
    band_rms = math.sqrt(float(np.mean(truth[:, band].astype(np.float64) ** 2)))
    omega = np.asarray(conventions.face_texel_solid_angles(n))
    energy = float(np.einsum("fijc,ij->", faces.astype(np.float64), omega))
    return {
        "rmse": math.sqrt(float(np.mean(diff**2))) / rms,
        "band_rmse": math.sqrt(float(np.mean(diff[:, band] ** 2))) / rms,
        "band_rmse_own": math.sqrt(float(np.mean(diff[:, band] ** 2))) / band_rms,
        "rmse_no_sun": math.sqrt(float(np.mean(diff[~sun] ** 2)))
        / math.sqrt(float(np.mean(truth[~sun].astype(np.float64) ** 2))),
        "max_abs": float(np.abs(diff).max()),
        "energy": abs(energy / source_energy - 1.0),
        "finite": bool(np.isfinite(faces).all()),
    }


def source_energy(image: np.ndarray) -> float:
    omega = conventions.latlong_pixel_solid_angles(*image.shape[:2])
    return float(np.einsum("ijc,i->", image.astype(np.float64), omega))


# ------------------------------------------------------ orientation check


def orientation_check(height: int, size: int) -> dict:
    """Decode a direction-encoding map converted by both libraries.

    Every source pixel stores its own unit direction; each output texel's
    (normalised) value is the direction it sampled. Its face-plane position
    on the face envtool's table gives (by ``PY360_INDEX``) is compared with
    that texel's centre: offsets in texels along s (columns) and t (rows).
    """
    width = 2 * height
    image = conventions.latlong_directions(height, width).astype(np.float32)
    c = (np.arange(size) + 0.5) / size * 2 - 1
    out = {}
    for name, faces in (
        ("envtool", run_envtool(image, size, "bilinear")),
        ("py360convert", run_py360(image, size, "bilinear")),
    ):
        d = faces.astype(np.float64)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        major = np.einsum("fijk,fk->fij", d, conventions.FACE_AXES[:, 0])
        sc = np.einsum("fijk,fk->fij", d, conventions.FACE_AXES[:, 1]) / major
        tc = np.einsum("fijk,fk->fij", d, conventions.FACE_AXES[:, 2]) / major
        ds = (sc - c[None, None, :]) * size / 2  # texels, + = towards larger s
        dt = (tc - c[None, :, None]) * size / 2
        j = np.arange(size)
        # a straight-line fit of the s offset against the column (all faces, rows)
        slope, intercept = np.polyfit(np.tile(j, 6 * size), ds.reshape(-1), 1)
        out[name] = {
            "on_face": bool((major > 0).all()),
            "max_offset": float(np.hypot(ds, dt).max()),
            "rms_offset": float(np.sqrt(np.mean(ds**2 + dt**2))),
            "rms_offset_axis": float(np.sqrt(np.mean(ds**2))),
            "mean_abs_offset_axis": float(np.mean(np.abs(ds))),
            "first_column": float(ds[..., 0].mean()),
            "last_column": float(ds[..., -1].mean()),
            "first_row": float(dt[:, 0].mean()),
            "last_row": float(dt[:, -1].mean()),
            "slope": float(slope),
            "intercept": float(intercept),
        }
    return out


# -------------------------------------------------------- whole process


def whole_process(source_exr: Path, sizes: tuple[int, int], work: Path) -> dict:
    """Wall seconds and peak RSS of ``envtool convert`` and of the py360convert script.

    The first entry (default filter, the big size) is the one the target is
    about; the others show the area filter's cost as a whole process.
    """
    time_bin = shutil.which("time") or ("/usr/bin/time" if Path("/usr/bin/time").exists() else None)
    big, small = sizes

    def envtool(size, *extra):
        return [
            sys.executable,
            "-m",
            "envtool",
            "convert",
            str(source_exr),
            "-o",
            str(work / "out_envtool" / "{face}.exr"),
            "--size",
            str(size),
            *extra,
        ]

    commands = {
        "envtool convert": envtool(big),
        "py360convert script": [
            sys.executable,
            str(ROOT / "benchmarks" / "_py360_e2c.py"),
            str(source_exr),
            str(work / "out_py360"),
            str(big),
        ],
        f"envtool convert {small}": envtool(small),
        "envtool convert area": envtool(big, "--filter", "area"),
    }
    results = {}
    for name, command in commands.items():
        target = work / ("out_envtool" if name.startswith("envtool") else "out_py360")
        shutil.rmtree(target, ignore_errors=True)
        target.mkdir(parents=True)
        if time_bin:
            run = subprocess.run([time_bin, "-v", *command], capture_output=True, text=True)
            rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", run.stderr)
            wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", run.stderr)
            user = re.search(r"User time \(seconds\): (\S+)", run.stderr)
            system = re.search(r"System time \(seconds\): (\S+)", run.stderr)
            seconds = 0.0
            for part in wall.group(1).split(":") if wall else []:
                seconds = seconds * 60 + float(part)
            results[name] = {
                "ok": run.returncode == 0,
                "wall": seconds,
                "cpu": float(user.group(1)) + float(system.group(1)) if user and system else None,
                "rss_mib": int(rss.group(1)) / 1024 if rss else None,
                "tool": "/usr/bin/time -v",
                "stderr": run.stderr[-2000:] if run.returncode else "",
                "files": sorted(p.name for p in target.iterdir()),
            }
        else:  # pragma: no cover - no GNU time
            import resource

            start = time.perf_counter()
            run = subprocess.run(command, capture_output=True, text=True)
            wall = time.perf_counter() - start
            usage = resource.getrusage(resource.RUSAGE_CHILDREN)
            results[name] = {
                "ok": run.returncode == 0,
                "wall": wall,
                "cpu": None,
                "rss_mib": usage.ru_maxrss / 1024,
                "tool": "getrusage (max over children)",
                "stderr": run.stderr[-2000:],
                "files": sorted(p.name for p in target.iterdir()),
            }
        shown = ["envtool", *command[3:]] if command[1] == "-m" else ["python", *command[1:]]
        results[name]["command"] = " ".join(
            os.path.relpath(part, ROOT) if part.startswith(str(ROOT)) else part for part in shown
        )
    return results


# ----------------------------------------------------------------- plot


def plot(rows: list[dict], sizes: tuple[int, int], source: str, path: Path) -> None:
    """Seconds (x) against relative RMSE (y), log axes, one panel per face size (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"envtool": "#1f5bcc", "py360convert": "#d94c1a"}
    markers = {"nearest": "s", "bilinear": "o", "bicubic": "D", "area": "^", "auto": "*"}
    figure, axes = plt.subplots(1, len(sizes), figsize=(11, 4.4), layout="constrained")
    for ax, size in zip(np.atleast_1d(axes), sizes, strict=True):
        for r in (r for r in rows if r["size"] == size):
            ax.loglog(
                r["seconds"],
                r["rmse"],
                marker=markers[r["method"]],
                color=colours[r["library"]],
                markersize=11 if r["method"] == "auto" else 8,
                markerfacecolor="none" if r["method"] == "auto" else colours[r["library"]],
                linestyle="none",
            )
        ax.set_title(f"{source} to {size} faces")
        ax.set_xlabel("seconds (best of 3)")
        ax.set_ylabel("RMSE / RMS(truth)")
        ax.grid(True, which="both", alpha=0.3)
    handles = [
        plt.Line2D([], [], color=c, marker="o", linestyle="none", label=name)
        for name, c in colours.items()
    ] + [
        plt.Line2D([], [], color="0.3", marker=m, linestyle="none", label=method)
        for method, m in markers.items()
    ]
    figure.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    # no timestamp or version in the file: the same figures give the same bytes
    figure.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(figure)


# --------------------------------------------------------------- report


def verdict(ok: bool) -> str:
    return "**PASS**" if ok else "**FAIL**"


def report(
    info: dict,
    args,
    sizes,
    rows,
    conv,
    source_conv,
    truth_energy,
    orient,
    process,
    loads,
    elapsed,
    plot_name,
) -> str:
    h, w = args.height, 2 * args.height
    by = {(r["library"], r["method"], r["size"]): r for r in rows}
    big, small = sizes
    lines = [
        "## Lat-long to cube: speed and accuracy against py360convert",
        "",
        f"Machine: {info['cpu']}, `nproc` = {info['nproc']} (shared with other engineers: load "
        f"average (1 / 5 / 15 min) {loads[0]} before the timings, {loads[1]} after, "
        f"{loads[2]} before the whole-process runs); Python {info['python']}, "
        f"numpy {info['numpy']}, scipy {info['scipy']}, py360convert {info['py360convert']} "
        f"({info['opencv']}); envtool resamples on {info['envtool_threads']} threads. "
        f"{info['date']}; the whole run took {elapsed:.0f} s. "
        f"Produced by `python benchmarks/bench_convert.py{' --quick' if args.quick else ''}`.",
        "",
        f"**Input.** A {w}x{h} float32 RGB lat-long of an analytic environment "
        "(`benchmarks/_truth.py`): a smooth sky, "
        f"{sum(isinstance(f, _truth.Lobe) for f in _truth.environment(w)) - 1} von Mises-Fisher "
        "lobes 0.0015 to 0.3 rad wide (one source pixel is "
        f"{2 * math.pi / w:.5f} rad) placed on a cube corner, face edges, the lat-long seam and "
        "near the poles, a sun (0.004 rad, peak 50), and windowed stripes of period 3, 4, 5 "
        "and 8 source pixels across a face edge, a cube corner, the -Y face and the seam. "
        "Every source pixel is the exact solid-angle mean of the function over the pixel "
        "(Gauss-Legendre in longitude and latitude, weight cos(latitude), per-feature orders); "
        f"re-integrated with {source_conv['extra_order']} more points per axis on "
        f"{source_conv['cells']} pixels (all hard ones) it moves by at most "
        f"{source_conv['max_rel_rms']:.1e} of its RMS.",
        "",
        "**Truth.** For each face size, every texel is the exact solid-angle mean over its "
        "footprint (Gauss-Legendre in the face plane with the Jacobian "
        "(1 + a^2 + b^2)^(-3/2)). Converged: with more points per axis the truth moves by at "
        "most "
        + "; ".join(
            f"{c['max_rel_rms']:.1e} of its RMS at {n} (+{c['extra_order']} points per axis, "
            f"{c['cells']} texels incl. every texel a narrow feature touches)"
            for n, c in conv.items()
        )
        + ". Its energy matches the source's to "
        + ", ".join(f"{e:.1e} ({n})" for n, e in truth_energy.items())
        + ".",
        "",
        f"**Columns.** *seconds*: best of {args.repeat_used} runs, compute only (array in, six "
        "faces out), in one process, the runs of all methods interleaved (round 1 of every "
        "method, then round 2, ...) and the coordinate caches of both libraries cleared before "
        "each run (a fresh conversion, as a user runs it); *warm*: py360convert run again "
        "with its caches full (it caches its whole sampling map; envtool caches only 1-D "
        "tables). *heap*: peak traced heap during one "
        "run (tracemalloc; numpy arrays, including the output). *RMSE*: root mean square "
        "error over all texels and channels divided by the truth's RMS over all texels; "
        f"*edge RMSE*: the same error over the texels within {BAND} texels of any face edge, "
        "divided by the same all-texel RMS (in brackets: divided by the RMS of the truth in "
        "that band; the band holds more than its share of the narrow lobes and stripes, "
        "placed on edges and corners on purpose, so every method's error is larger there). *RMSE without the sun*: the same over the texels the sun's support does not "
        "touch, divided by the truth's RMS there (the sun, 0.008 rad across, is about half a "
        "texel at 128 faces: "
        "what a point sampler gets there is luck). *energy*: |sum texel x Omega / sum pixel x Omega - 1| over all channels.",
        "",
    ]
    for size in sizes:
        ratio = projections.source_ratio((h, w), "latlong", "cube", size)
        chosen, k = projections.choose_filter("auto", ratio)
        lines += [
            f"### {w}x{h} -> {size} faces (a texel spans {ratio:.2f} source pixels at the "
            f"face centre; `auto` picks `{chosen}`{f', k = {k}' if chosen == 'area' else ''})",
            "",
            "| library | filter | seconds | warm | heap MiB | RMSE | edge RMSE | RMSE without the sun "
            "| energy error |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for r in rows:
            if r["size"] != size:
                continue
            lines.append(
                f"| {r['library']} | {r['method']} | {r['seconds']:.3f} | "
                f"{'-' if r['warm'] is None else format(r['warm'], '.3f')} | "
                f"{r['heap']:.0f} | {r['rmse']:.4f} | {r['band_rmse']:.4f} "
                f"({r['band_rmse_own']:.4f}) | {r['rmse_no_sun']:.4f} | {r['energy']:.1e} |"
            )
        lines.append("")
    lines += [
        f"![seconds against RMSE per method](img/{plot_name})",
        "",
        "(Plotted with matplotlib, the `bench` extra: `pip install -e '.[bench]'`.)",
        "",
    ]
    o = orient
    lines += [
        "### py360convert's faces, mapped and measured",
        "",
        'From its source (`py360convert/utils.py`, `xyzcube`): `e2c(..., cube_format="list")` '
        "returns F R B L U D = +Z +X -Z -X +Y -Y, each already in the OpenGL orientation "
        "(no flip or rotation), so envtool's px nx py ny pz nz are its entries 1 3 4 5 0 2. "
        "Its lat-long convention is envtool's default (cmft). It samples "
        "`linspace(-0.5, 0.5, N)`: the first and last texel on the face edges instead of "
        "at half a texel inside.",
        "",
        f"Verified with a direction-encoding map ({2 * args.orient_height}x{args.orient_height}, "
        f"every pixel its own direction, bilinear, {args.orient_size} faces): each texel's "
        "decoded direction, projected on the face envtool's table assigns, against that texel's "
        "centre (offsets in texels):",
        "",
        "| library | all on the right face | max offset | RMS offset | RMS along s | "
        "first column | last column | first row | last row | fitted s offset |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for name, m in o.items():
        lines.append(
            f"| {name} | {'yes' if m['on_face'] else 'NO'} | {m['max_offset']:.3f} | "
            f"{m['rms_offset']:.3f} | {m['rms_offset_axis']:.3f} | {m['first_column']:+.3f} | "
            f"{m['last_column']:+.3f} | {m['first_row']:+.3f} | {m['last_row']:+.3f} | "
            f"{m['intercept']:+.3f} + {m['slope']:.5f} j |"
        )
    p = o["py360convert"]
    n = args.orient_size
    lines += [
        "",
        f"py360convert's offset grows linearly from {p['first_column']:+.3f} texel at the "
        f"first column to {p['last_column']:+.3f} at the last (expected -1/2 + j/(N - 1): "
        f"slope {1 / (n - 1):.5f}); over a face it is {p['mean_abs_offset_axis']:.3f} texel "
        f"on average and {p['rms_offset_axis']:.3f} RMS per axis "
        f"(1/sqrt(12) = {1 / math.sqrt(12):.3f}), {p['rms_offset']:.3f} RMS in the plane. "
        "Its texel centres are spread from edge to edge (a scale of N/(N - 1) in the face "
        "plane, so each face shows slightly more than 90 degrees) and the edge texels of "
        "adjacent faces both sample the edge itself.",
        "",
    ]
    if process:
        lines += [
            f"### Whole process, {w}x{h} float EXR (ZIP) -> six half EXR faces (ZIP)",
            "",
            "| command | wall seconds | CPU seconds | peak RSS MiB | measured with |",
            "|---|---:|---:|---:|---|",
        ]
        # results saved by older runs also hold the workloads that bench_whole.py now measures
        for m in (v for k, v in process.items() if k != "workloads"):
            status = "" if m["ok"] else " (FAILED)"
            cpu = f"{m['cpu']:.1f}" if m["cpu"] is not None else "-"
            lines.append(
                f"| `{m['command']}`{status} | {m['wall']:.2f} | {cpu} | "
                f"{m['rss_mib']:.0f} | {m['tool']} |"
            )
        lines.append("")
    notes = []
    auto_big = by[("envtool", "auto", big)]
    if (
        projections.choose_filter("auto", projections.source_ratio((h, w), "latlong", "cube", big))[
            0
        ]
        == "bilinear"
    ):
        bil = by[("envtool", "bilinear", big)]
        notes.append(
            f"At {big} faces `auto` is `bilinear`, the same work: its {auto_big['seconds']:.3f} s "
            f"against {bil['seconds']:.3f} s is the noise of the shared machine (other "
            "engineers' jobs came and went during the run)."
        )
    area_big = by[("envtool", "area", big)]
    notes.append(
        f"`area` at {big} faces (not the default there) takes {area_big['seconds']:.1f} s, "
        f"{area_big['seconds'] / by[('envtool', 'bilinear', big)]['seconds']:.0f} x bilinear, "
        f"with a {area_big['heap']:.0f} MiB heap; at {small} faces, where `auto` picks it, "
        f"{by[('envtool', 'area', small)]['seconds']:.2f} s."
    )
    if process and "envtool convert area" in process:
        m = process["envtool convert area"]
        notes.append(
            f"The whole `envtool convert --filter area --size {big}` process peaks at "
            f"{m['rss_mib']:.0f} MiB in {m['wall']:.1f} s."
        )
    lines += ["### Notes", "", *[f"* {note}" for note in notes], ""]
    # targets
    env_bil = by[("envtool", "bilinear", big)]
    py_bil = by[("py360convert", "bilinear", big)]
    env_bil_s = by[("envtool", "bilinear", small)]
    py_bil_s = by[("py360convert", "bilinear", small)]
    speed_ratio = env_bil["seconds"] / py_bil["seconds"]
    speed_ratio_s = env_bil_s["seconds"] / py_bil_s["seconds"]
    speed_ratio_warm = env_bil["seconds"] / py_bil["warm"] if py_bil["warm"] else math.nan
    auto = by[("envtool", "auto", small)]
    py_bic = by[("py360convert", "bicubic", small)]
    acc_ratio = auto["rmse"] / py_bil["rmse"] if False else auto["rmse"] / py_bil_s["rmse"]
    lines += [
        "### Targets (issue 2)",
        "",
        "| target | measured | verdict |",
        "|---|---|---|",
        f"| envtool bilinear compute <= 0.35 x py360convert bilinear ({w}x{h} -> {big}) | "
        f"{env_bil['seconds']:.3f} s / {py_bil['seconds']:.3f} s = {speed_ratio:.2f} x "
        f"(against py360convert's warm cache: {speed_ratio_warm:.2f} x; at {small}: "
        f"{speed_ratio_s:.2f} x) | {verdict(speed_ratio <= 0.35)} |",
        f"| default filter on the downsample ({w}x{h} -> {small}) <= 1/5 of py360convert "
        f"bilinear's RMSE | {auto['rmse']:.4f} / {py_bil_s['rmse']:.4f} = {acc_ratio:.3f} | "
        f"{verdict(acc_ratio <= 0.2)} |",
        f"| ... and better than py360convert bicubic's | {auto['rmse']:.4f} vs "
        f"{py_bic['rmse']:.4f} | {verdict(auto['rmse'] < py_bic['rmse'])} |",
    ]
    if process:
        m = process["envtool convert"]
        ok = m["ok"] and m["rss_mib"] is not None and m["rss_mib"] < 600
        lines.append(
            f"| whole `envtool convert` {w}x{h} -> {big} under 600 MiB peak | "
            f"{m['rss_mib']:.0f} MiB{'' if m['ok'] else ' (the command failed)'} | "
            f"{verdict(ok)} |"
        )
    else:
        lines.append(
            f"| whole `envtool convert` {w}x{h} -> {big} under 600 MiB peak | "
            "measured by `benchmarks/bench_whole.py` (the section *Whole processes*) | see there |"
        )
    lines.append("")
    return "\n".join(lines)


# ----------------------------------------------------------------- main


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: 1024x512 source, 256 and 32 faces, one repeat",
    )
    parser.add_argument("--repeat", type=int, default=None)
    parser.add_argument("--no-process", action="store_true", help="skip the whole-process runs")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="rewrite the fragment and the plot from the last run's results",
    )
    args = parser.parse_args()
    if args.quick:
        args.height, sizes, repeat = 512, (256, 32), args.repeat or 1
        args.orient_height, args.orient_size = 256, 64
        suffix = "_quick"
    else:
        args.height, sizes, repeat = 2048, (1024, 128), args.repeat or 3
        args.orient_height, args.orient_size = 2048, 1024
        suffix = ""
    if args.report_only:
        rewrite_report(args, sizes, suffix)
        return
    start_all = time.perf_counter()
    info = machine()
    h, w = args.height, 2 * args.height
    features = _truth.environment(w)
    key = f"{_truth.VERSION}_{w}x{h}"

    log(f"source {w}x{h} (cached in {WORK})")
    source = cached(WORK / f"source_{key}.npy", lambda: make_source(features, h, w))
    conv_path = WORK / f"convergence_{key}.json"
    conv_cache = json.loads(conv_path.read_text()) if conv_path.exists() else {}
    if "source" not in conv_cache:
        log("source convergence check")
        conv_cache["source"] = convergence(
            features, _truth.LatLongGrid(h, w), source, 4, 200_000 if not args.quick else 20_000, 1
        )
    truths, conv = {}, {}
    for size in sizes:
        log(f"truth {size}")
        truths[size] = cached(
            WORK / f"truth_{size}_{key}.npy", lambda s=size: make_truth(features, s)
        )
        if str(size) not in conv_cache:
            log(f"truth {size} convergence check")
            conv_cache[str(size)] = convergence(
                features,
                _truth.CubeGrid(size),
                truths[size],
                4,
                200_000 if not args.quick else 20_000,
                2,
            )
        conv[size] = conv_cache[str(size)]
    conv_path.write_text(json.dumps(conv_cache, indent=1))
    energy_src = source_energy(source)
    truth_energy = {}
    for size in sizes:
        omega = np.asarray(conventions.face_texel_solid_angles(size))
        e = float(np.einsum("fijc,ij->", truths[size].astype(np.float64), omega))
        truth_energy[size] = abs(e / energy_src - 1)

    log(
        f"orientation check ({args.orient_size} faces from {2 * args.orient_height}x"
        f"{args.orient_height})"
    )
    orient = orientation_check(args.orient_height, args.orient_size)
    log(json.dumps(orient))

    suns = {size: sun_mask(features[1], size) for size in sizes}
    args.repeat_used = repeat
    loads = [load()]
    log(f"timings, load {loads[0]}")
    rows = []
    for size in sizes:
        functions = {}
        for library, methods, runner in (
            ("envtool", ENVTOOL_FILTERS, run_envtool),
            ("py360convert", PY360_MODES, run_py360),
        ):
            for method in methods:
                functions[library, method] = lambda runner=runner, method=method, size=size: runner(
                    source, size, method
                )
        log(f"{size} faces: {repeat} interleaved rounds of {len(functions)} methods")
        timings = timed_interleaved(functions, repeat)
        for (library, method), (seconds, faces) in timings.items():
            function = functions[library, method]
            # envtool keeps no coordinate cache worth the name (1-D texel tables)
            warm = warm_seconds(function) if library == "py360convert" else None
            heap = peak_heap(function)
            row = {
                "library": library,
                "method": method,
                "size": size,
                "seconds": seconds,
                "warm": warm,
                "heap": heap,
                **errors(faces, truths[size], energy_src, suns[size]),
            }
            rows.append(row)
            log(
                f"{library:12s} {method:8s} {size:5d}: {seconds:7.3f} s (warm {warm}), "
                f"heap {heap:6.0f} MiB, RMSE {row['rmse']:.4f}, edge {row['band_rmse']:.4f}, "
                f"energy {row['energy']:.1e}"
            )
        del timings, faces
    loads.append(load())

    process = None
    convert_cli = ROOT / "envtool" / "cli" / "convert.py"
    if args.no_process or not convert_cli.exists():
        loads.append("-")
        log("whole-process runs skipped")
    else:
        exr = WORK / f"source_{key}.exr"
        if not exr.exists():
            from envtool.io.images import write_image

            write_image(exr, source, float_type="float")
        loads.append(load())
        log(f"whole process, load {loads[-1]}")
        process = whole_process(exr, sizes, WORK)
        log(
            json.dumps(
                {k: {kk: vv for kk, vv in v.items() if kk != "stderr"} for k, v in process.items()}
            )
        )
        for name, m in process.items():
            if not m["ok"]:
                log(f"{name} FAILED:\n{m['stderr']}")

    results = {
        "machine": info,
        "rows": rows,
        "convergence": conv_cache,
        "orientation": orient,
        "process": process,
        "loads": loads,
        "truth_energy": truth_energy,
        "repeat": repeat,
        "elapsed": time.perf_counter() - start_all,
    }
    (WORK / f"results{suffix}.json").write_text(json.dumps(results, indent=1))
    write_outputs(args, sizes, suffix, results)


def write_outputs(args, sizes, suffix: str, results: dict) -> None:
    """The markdown fragment and the plot, from one run's results."""
    # the smoke run writes beside its caches, not into docs/
    out_dir, img_dir = (WORK, WORK) if args.quick else (DOCS, DOCS / "img")
    plot_name = f"perf_convert{suffix}.png"
    h, w = args.height, 2 * args.height
    args.repeat_used = results["repeat"]
    conv = {size: results["convergence"][str(size)] for size in sizes}
    energy = {int(k): v for k, v in results["truth_energy"].items()}
    plot(results["rows"], sizes, f"{w}x{h}", img_dir / plot_name)
    text = report(
        results["machine"],
        args,
        sizes,
        results["rows"],
        conv,
        results["convergence"]["source"],
        energy,
        results["orientation"],
        results["process"],
        results["loads"],
        results["elapsed"],
        plot_name,
    )
    out = out_dir / f"_perf_convert{suffix}.md"
    out.write_text(text)
    log(f"wrote {out} and {img_dir / plot_name}")
    print(text)


def rewrite_report(args, sizes, suffix: str) -> None:
    results = json.loads((WORK / f"results{suffix}.json").read_text())
    write_outputs(args, sizes, suffix, results)


if __name__ == "__main__":
    main()
