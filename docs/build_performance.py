"""Assemble docs/performance.md from the benchmark fragments docs/_perf_*.md.

Each benchmark script writes its own fragment (its table, machine, date and
load); this script puts the summary on top and the fragments below it:

    python docs/build_performance.py
"""

from pathlib import Path

DOCS = Path(__file__).resolve().parent
ORDER = ["convert", "area", "normals", "tangents", "tangents_scene", "preview", "check", "ibl"]

HEAD = """# Performance

Every quality knob has a measured cost and a measured error. The figures below
were measured on this project's 2-core development machine (Intel Xeon, 24 GiB)
on 2026-12-13 and 2026-12-16 (a figure names its date and load where it
matters) by the scripts in `benchmarks/`, one per command, each writing the
section below it. The machine was shared with other work while they ran;
each section gives the load it saw, and single-run process figures vary by up
to 2x with it. Compute timings are best of 3 in one process.

## Targets

| command | target | measured | |
|---|---|---|---|
| convert | bilinear 4096x2048 -> 1024 compute <= 0.35 x py360convert bilinear | 1.01 s vs 3.31 s = 0.31 x (2026-12-16, load 8; 0.18 x on 2026-12-13, load 1) | PASS |
| convert | default filter, 4096x2048 -> 128: RMSE <= 1/5 of py360convert bilinear, and below its bicubic | 0.0010 vs 0.112 (bilinear), 0.117 (bicubic) | PASS |
| convert | whole process 4096x2048 -> 1024 under 600 MiB | 288 MiB | PASS |
| convert | cmft's workload (.hdr in, six 1024 .hdr out) <= 1.0 x cmft (0.41 s, 227 MiB, the brief's figure) and <= 300 MiB | 287 MiB; 1.53 s median (1.08 s best, 1.20 s CPU) at load 4.6 (0.74-0.78 s on 2026-12-13 at load 1) | FAIL (time) |
| convert | py360convert's workload (float EXR in, half EXR faces) <= 0.5 x its script | 2.58 s vs 4.78 s = 0.54 x at load 4.6 (CPU 1.69 s vs 2.93 s; 1.11 s vs 2.66 s = 0.42 x at load 1 on 2026-12-13) | FAIL at load 4.6 |
| convert | ESO 6000x3000 JPEG -> 1024 PNG faces <= 4 s, 700 MiB | 20.4 s median (10.8 s best), 11.7 s CPU, 830 MiB at load 4.6; most of it the exact area filter `auto` picks there (r = 1.87) | FAIL |
| convert | `envtool --help` <= 0.15 s above `python -c pass` | 0.17 s vs 0.07 s: 0.10 s above (medians of 7) | PASS |
| bake-normals | central 4096^2 compute <= 0.5 s, every kernel < 1 s | 0.46 s; sobel 0.64, scharr 0.69, prewitt 0.65 s (2026-12-16, load 10; 0.23-0.42 s on 2026-12-13 at load 4) | PASS |
| bake-normals | whole process peak <= 4 x the float32 output | 366 MiB (float EXR) and 196 MiB (8-bit PNG, streamed) = 1.9 x and 1.0 x | PASS |
| bake-normals | 4096^2 16-bit PNG to 16-bit PNG, whole process <= 3 s | 1.89 s CPU (user + system), 180 MiB; 5.68 s wall at load 9-10 on 2 cores (2026-12-16) | PASS on CPU time; wall not measured on an idle machine |
| tangents | MikkTSpace 1M triangles <= 10 s and <= 2 GiB | 3.4-6.0 s, 1.07 GiB | PASS |
| tangents | Lengyel 1M triangles <= 2 s | 1.3 s | PASS |
| tangents | whole scene, 328k-triangle icosphere GLB <= 1.0 x gltf-transform 4.5.1 `tangents` | 4.29 s vs 6.14 s = 0.70 x (455 vs 346 MiB; 2026-12-16, load 8.4) | PASS |
| preview | skybox + mirror sphere 512^2 <= 0.5 s per view | 0.056-0.070 s (load 3, 2026-12-16) | PASS |
| preview | 20k-triangle torus 512^2 <= 2 s per view | 0.26 s (load 3, 2026-12-16) | PASS |
| preview | `preview normals` of a 2K pair <= 6 s, 700 MiB whole process | 2.1-2.7 s wall, 2.0-2.5 s CPU, 497 MiB (medians of 3, three runs, load 2-3.5, 2026-12-16) | PASS |
| preview | every preview <= 2x the renders it shows (views and FLIP maps, timed inside fresh processes) | cube 1.6-2.2x wall (1.5-2.1x CPU), cube --against 1.4-1.6x, tangents OBJ 1.4-1.7x, panel.gltf 1.3-1.9x, normals 512 1.4-1.9x, Metal08 1.4-2.1x, ibl 1.05-1.3x (medians of 3, three runs, load 2-3.5, 2026-12-16) | PASS but the cube at the limit (0.12 s start-up, 0.1 s reading six EXR faces, 0.07 s sheet beside 0.4-0.5 s of views) |
| ibl | default quality, 1024x512 HDR -> 256^2, <= 0.5 x cmgen's wall time, lower error | 4.14 s vs 15.97 s = 0.26 x (CPU 0.26 x); 0.67 % vs 2.54 % mean error | PASS |
| ibl | level 0 <= 1 %, r >= 0.3 <= 3 %, edges <= 1.7 x, irradiance and SH <= 1 %, table <= 0.01 | 0.39 %, 1.99 %, 1.13 x, 0.01 %, 0.001 %, 0.0092 | PASS |

For context (from the brief, same machine): cmft converts a 4096x2048 HDR to
six 1024 faces in 0.41 s whole process (227 MiB) but samples texel corners and
clamps the seam; py360convert takes about 1 s (505 MiB). The convert section
below has the whole-process table of cmft's, py360convert's and the ESO
workload (medians of 3, each group with its load and CPU seconds). It was
measured at a load of 4.6-6 on the 2 cores (the accuracy tables above it at
8-10), where a process waits for a core much of the time: on cmft's workload
`envtool convert` took 1.53 s wall for 1.20 s of CPU; on 2026-12-13, at load
1, the same workload took 0.74-0.78 s.

## Whole processes on a quiet machine

The whole-process targets again, measured when the machine was quiet
(2026-12-16 06:44-06:46 UTC, load average 0.5-0.9 on the 2 cores), each the
median of 3 runs of the installed `envtool` under GNU `time` (wall seconds and
peak RSS), on the same inputs as the benchmarks: a 4096^2 16-bit PNG height
map (sines and noise), a 4096x2048 Radiance `.hdr` lat-long, and the shared
assets ESO 6000x3000 JPEG and Metal08 2K pair.

| workload | target | measured | |
|---|---|---|---|
| `bake-normals` 4096^2 16-bit PNG -> 16-bit PNG | <= 3 s | 1.69 s, 181 MiB | PASS |
| `convert` cmft's workload: 4096x2048 `.hdr` -> six 1024 `.hdr` | <= 1.0 x cmft (0.41 s, quoted), <= 300 MiB | 0.95 s (2.3 x), 287 MiB | FAIL on time |
| `convert` ESO 6000x3000 JPEG -> six 1024 PNG | <= 4 s, 700 MiB | 6.50 s, 771 MiB | FAIL |
| `check` of the ESO JPEG | <= 2 s, 600 MiB | 1.70 s, 360 MiB | PASS |
| `check` of 64 small generated assets, `--jobs 2` against `--jobs 1` | >= 1.6 x | 1.52 s against 1.60 s: 1.05 x (worker start-up dominates 25 ms assets) | FAIL |
| `preview normals` of the Metal08 2K pair | <= 6 s, 700 MiB | 3.12 s, 486 MiB | PASS |

"""


def main() -> None:
    parts = [HEAD]
    for name in ORDER:
        fragment = DOCS / f"_perf_{name}.md"
        if fragment.exists():
            text = fragment.read_text().strip()
            text = "\n".join(line for line in text.splitlines() if not line.startswith("<!--"))
            if text.startswith("### "):
                text = "## " + text[4:]
            parts.append(text + "\n")
    (DOCS / "performance.md").write_text("\n".join(parts))
    print("wrote", DOCS / "performance.md")


if __name__ == "__main__":
    main()
