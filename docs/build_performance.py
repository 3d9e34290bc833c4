"""Assemble docs/performance.md from the benchmark fragments docs/_perf_*.md.

Each benchmark script writes its own fragment (its table, machine, date and
load); this script puts the summary on top and the fragments below it:

    python docs/build_performance.py
"""

from pathlib import Path

DOCS = Path(__file__).resolve().parent
ORDER = [
    "whole",
    "convert",
    "area",
    "normals",
    "tangents",
    "tangents_scene",
    "preview",
    "check",
    "ibl",
]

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
| convert | whole process 4096x2048 -> 1024 under 600 MiB | 287 MiB (cmft's workload, *Whole processes* below) | PASS |
| convert | cmft's workload (.hdr in, six 1024 .hdr out) <= 1.0 x cmft (0.41 s, 227 MiB, the issue's figure) and <= 300 MiB | 0.75 s (1.83 x), 1.17 s CPU, 287 MiB (2026-12-16 09:17, load 0.5; 0.71 s at 09:04) | FAIL (time) |
| convert | py360convert's workload (float EXR in, half EXR faces) <= 0.5 x its script | 0.86 s vs 1.83 s = 0.47 x (2026-12-16 09:17, load 0.5; 0.36 x at 09:04) | PASS |
| convert | ESO 6000x3000 JPEG -> 1024 PNG faces <= 4 s, 700 MiB | 2.01 s, 3.24 s CPU, 380 MiB (2026-12-16 09:17, load 0.5) | PASS |
| convert | `envtool --help` <= 0.15 s above `python -c pass` | 0.05 s vs 0.02 s: 0.03 s above (medians of 7) | PASS |
| bake-normals | central 4096^2 compute <= 0.5 s, every kernel < 1 s | 0.46 s; sobel 0.64, scharr 0.69, prewitt 0.65 s (2026-12-16, load 10; 0.23-0.42 s on 2026-12-13 at load 4) | PASS |
| bake-normals | whole process peak <= 4 x the float32 output | 366 MiB (float EXR) and 196 MiB (8-bit PNG, streamed) = 1.9 x and 1.0 x | PASS |
| bake-normals | 4096^2 16-bit PNG to 16-bit PNG, whole process <= 3 s | 1.25 s, 1.67 s CPU, 183 MiB (2026-12-16 09:17, load 0.3) | PASS |
| tangents | MikkTSpace 1M triangles <= 10 s and <= 2 GiB | 3.4-6.0 s, 1.07 GiB | PASS |
| tangents | Lengyel 1M triangles <= 2 s | 1.3 s | PASS |
| tangents | whole scene, 328k-triangle icosphere GLB <= 1.0 x gltf-transform 4.5.1 `tangents` | 4.29 s vs 6.14 s = 0.70 x (455 vs 346 MiB; 2026-12-16, load 8.4) | PASS |
| preview | skybox + mirror sphere 512^2 <= 0.5 s per view | 0.056-0.070 s (load 3, 2026-12-16) | PASS |
| preview | 20k-triangle torus 512^2 <= 2 s per view | 0.26 s (load 3, 2026-12-16) | PASS |
| preview | `preview normals` of a 2K pair <= 6 s, 700 MiB whole process | 1.92-2.28 s wall, 2.25-2.6 s CPU, 497 MiB (medians of 3, load 0.7-1.4, 2026-12-16 09:04-09:17) | PASS |
| preview | every preview <= 2x the renders it shows (views and FLIP maps, timed inside fresh processes) | cube 1.85x wall, cube --against 1.46x, panel.gltf 1.80x, normals 512 1.64x, Metal08 1.71x, ibl 1.12x; tangents of a 20k-triangle OBJ 2.08x (medians of 3, load 0.7-1.0, 2026-12-16 09:10) | FAIL for OBJ input only: 0.4-0.6 s of it is `import trimesh`, which reads OBJ (the project uses the maintained reader, not a parser of its own); glTF input 1.80x |
| check | the ESO 6000x3000 JPEG <= 2 s, 600 MiB | 1.16 s, 1.35 s CPU, 363 MiB (2026-12-16 09:17, load 0.7) | PASS |
| check | a folder of 60+ assets: `--jobs 2` >= 1.6 x `--jobs 1` on 2 cores | 64 generated: 1.77 s -> 1.12 s = 1.58 x (1.61 x at 09:04, 1.54-1.63 x in `bench_check.py`); the shared assets: 4.83 s -> 2.89 s = 1.67 x (1.81 x at 09:04) (2026-12-16 09:17, load 0.7-1.0) | PASS on the shared assets; the 64 small generated assets at the limit, below it in the last run |
| ibl | default quality, 1024x512 HDR -> 256^2, <= 0.5 x cmgen's wall time, lower error | 4.14 s vs 15.97 s = 0.26 x (CPU 0.26 x); 0.67 % vs 2.54 % mean error | PASS |
| ibl | level 0 <= 1 %, r >= 0.3 <= 3 %, edges <= 1.7 x, irradiance and SH <= 1 %, table <= 0.01 | 0.39 %, 1.99 %, 1.13 x, 0.01 %, 0.001 %, 0.0092 | PASS |

The whole-process targets of issue 14 are measured together, in one run of
`benchmarks/bench_whole.py` on a quiet machine: the section *Whole processes*
right below, with `check --jobs 2` (1.58 x on 64 small generated assets, at the
limit from run to run; 1.67 x on the shared assets) and `check` of the ESO JPEG
(1.16 s, 363 MiB). The other target not met is cmft's pace on its own
workload: 0.71-0.75 s wall for 1.1 s of CPU on the 2 cores, against cmft's
0.41 s. What the 1.1 s is, measured stage
by stage in one process: about 0.12 s of start-up (Python, numpy, click,
OpenImageIO), 0.14 s decoding the 4096x2048 RGBE file (OpenImageIO, one
thread), 0.45 s of bilinear lookups for 6 M texels (two thirds of it the four
numpy `take`s per texel), 0.11 s encoding the six RGBE faces and 0.08 s for
the seam check (these two now overlap on threads). Start-up and decoding are
serial, so even a perfect overlap of the rest on two cores leaves about
0.5 s: reaching cmft's pace would take compiled lookups (a C extension or a
new dependency), not more numpy.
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
