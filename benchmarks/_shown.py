"""Run one ``envtool`` command with the functions that draw a sheet's panels timed.

``python benchmarks/_shown.py REPORT.json preview cube ...`` runs the command in
this fresh process, as ``python -m envtool preview cube ...`` would, with each
function of :data:`SHOWN` wrapped where the pipelines look it up (module
attributes), and writes ``{"view": [wall, cpu], "flip": [wall, cpu]}``: the
seconds spent drawing the views and the FLIP maps the sheet shows. A call made
inside another timed call is counted once, in the outer one. Used by
bench_preview.py beside the same command's whole-process time.
"""

from __future__ import annotations

import sys

from envtool._blas import one_blas_thread

# the one BLAS thread every envtool command asks for, before numpy is imported
one_blas_thread()

import functools  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

#: what the sheets show, by module and function: "view" (a render), "flip" (a FLIP map)
SHOWN = {
    "envtool.core.render.scene": {"render_mirror_sphere": "view"},
    "envtool.core.cube.sampling": {"pad_cube": "view"},  # the seamless cube filtering
    "envtool.core.colour": {"tonemap": "view"},
    "envtool.core.render.mesh": {"render_normal_mapped": "view", "draw_frames": "view"},
    "envtool.core.render.normals": {"displaced_shading": "view", "normal_map_shading": "view"},
    "envtool.core.normals.height": {"height_to_normals": "view"},
    "envtool.core.tangents.mikktspace": {"vertex_tangents": "view"},
    "envtool.core.render.ibl": {"shade_brute_force": "view", "shade_split_sum": "view"},
    "envtool.pipelines.preview_ibl": {"tone_map": "view", "_flip": "flip"},
    "envtool.io.sheets": {"flip_error": "flip"},
}


def install(totals: dict) -> None:
    """Wrap every function of :data:`SHOWN`, adding its (wall, CPU) seconds to ``totals``."""
    depth = [0]

    def wrap(function, kind):
        @functools.wraps(function)
        def timed(*args, **kwargs):
            if depth[0]:
                return function(*args, **kwargs)
            depth[0] += 1
            start, start_cpu = time.perf_counter(), time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                totals[kind][0] += time.perf_counter() - start
                totals[kind][1] += time.process_time() - start_cpu
                depth[0] -= 1

        return timed

    for module_name, functions in SHOWN.items():
        module = importlib.import_module(module_name)
        for name, kind in functions.items():
            setattr(module, name, wrap(getattr(module, name), kind))


def main() -> None:
    report, arguments = sys.argv[1], sys.argv[2:]
    totals = {"view": [0.0, 0.0], "flip": [0.0, 0.0]}
    install(totals)
    from envtool.cli.main import cli

    try:
        cli.main(arguments, prog_name="envtool", standalone_mode=False)
    finally:
        with open(report, "w") as handle:
            json.dump(totals, handle)


if __name__ == "__main__":
    main()
