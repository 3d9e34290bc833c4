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
section below it. All sections but *Exact area filter* and *`envtool tangents` (core
`vertex_tangents`)* were rerun on
2026-12-16 between 10:14 and 10:27 UTC, with nothing else running (load 0.7-1.6,
the benchmarks' own processes): even so the same process varies by 10-30% from
run to run on this virtual machine, in CPU time as well as wall time, so
targets near their limit are given with every run that measured them. Compute
timings are best of 3 in one process.

## Targets

| command | target | measured | |
|---|---|---|---|
| convert | bilinear 4096x2048 -> 1024 compute <= 0.35 x py360convert bilinear | 0.168 s vs 0.887 s = 0.19 x (10:18, load 1.3) | PASS |
| convert | default filter, 4096x2048 -> 128: RMSE <= 1/5 of py360convert bilinear, and below its bicubic | 0.0010 vs 0.112 (bilinear), 0.117 (bicubic) | PASS |
| convert | whole process 4096x2048 -> 1024 under 600 MiB | 293 MiB (cmft's workload, *Whole processes* below) | PASS |
| convert | cmft's workload (.hdr in, six 1024 .hdr out) <= 1.0 x cmft (0.41 s, 227 MiB, the issue's figure) and <= 300 MiB | medians of 5: 0.52 s (0.92 s CPU) at 10:14, 0.67 s (1.16 s CPU) at 10:21; `bench_convert` at 10:18: 0.57 s, 0.48 s with `--no-check`; 293 MiB: 1.3-1.6 x | FAIL (time) |
| convert | py360convert's workload (float EXR in, half EXR faces) <= 0.5 x its script | 0.80-0.85 s vs 1.65-1.77 s = 0.46-0.48 x (three runs, 10:14-10:21) | PASS |
| convert | ESO 6000x3000 JPEG -> 1024 PNG faces <= 4 s, 700 MiB | 1.78-2.11 s, 2.9-3.4 s CPU, 444 MiB (10:14-10:21) | PASS |
| convert | `envtool --help` <= 0.15 s above `python -c pass` | 0.03-0.04 s above (medians of 7) | PASS |
| bake-normals | central 4096^2 compute <= 0.5 s, every kernel < 1 s | 0.23 s; sobel 0.27, scharr 0.28, prewitt 0.27 s (10:23, load 1.2) | PASS |
| bake-normals | whole process peak <= 4 x the float32 output | 365 MiB (float EXR) and 197 MiB (8-bit PNG, streamed) = 1.9 x and 1.0 x | PASS |
| bake-normals | 4096^2 16-bit PNG to 16-bit PNG, whole process <= 3 s | 0.87-1.00 s, 1.2-1.4 s CPU, 179-187 MiB (10:14-10:24) | PASS |
| tangents | MikkTSpace 1M triangles <= 10 s and <= 2 GiB | 3.4-6.0 s, 1.07 GiB (2026-12-13) | PASS |
| tangents | Lengyel 1M triangles <= 2 s | 1.3 s (2026-12-13) | PASS |
| tangents | whole scene, 328k-triangle icosphere GLB <= 1.0 x gltf-transform 4.5.1 `tangents` | 1.90 s vs 2.71 s = 0.70 x (425 vs 367 MiB; 10:25, load 1.1) | PASS |
| preview | skybox + mirror sphere 512^2 <= 0.5 s per view | 0.049-0.051 s (10:17, load 1.6) | PASS |
| preview | 20k-triangle torus 512^2 <= 2 s per view | 0.25 s | PASS |
| preview | `preview normals` of a 2K pair <= 6 s, 700 MiB whole process | 1.67-2.31 s wall, 2.0-2.6 s CPU, 494 MiB (medians, 10:14-10:21) | PASS |
| preview | every preview <= 2x the renders it shows (views and FLIP maps, timed inside fresh processes) | cube 1.94x wall (1.47x at 09:57), cube --against 1.44x, tangents of a 20k-triangle OBJ 1.83x (1.80x at 09:57), panel.gltf 1.56x, normals 512 1.55x, Metal08 1.65x, ibl 1.07x (medians of 3, 10:17) | PASS |
| check | the ESO 6000x3000 JPEG <= 2 s, 600 MiB | 1.08-1.29 s, 1.3-1.5 s CPU, 332 MiB (three runs, 10:14-10:21) | PASS |
| check | a folder of 60+ assets: `--jobs 2` >= 1.6 x `--jobs 1` on 2 cores | 64 generated: 1.41 s -> 0.97 s = 1.45 x (`bench_check`, 10:16), 1.49 x (10:21), 1.19 x (10:14, two slow `--jobs 2` runs of five); the shared assets: 1.76 x, 1.66 x, 1.57 x | FAIL on the 64 small assets; the shared assets pass in two runs of three |
| ibl | default quality, 1024x512 HDR -> 256^2, <= 0.5 x cmgen's wall time, lower error | 1.38 s vs 4.08 s = 0.34 x (CPU 0.21 x); 0.67 % vs 2.54 % mean error (10:25) | PASS |
| ibl | level 0 <= 1 %, r >= 0.3 <= 3 %, edges <= 1.7 x, irradiance and SH <= 1 %, table <= 0.01 | 0.39 %, 1.99 %, 1.13 x, 0.01 %, 0.001 %, 0.0092 | PASS |

The whole-process targets of issue 14 are measured together by
`benchmarks/bench_whole.py`: the section *Whole processes* right below. Two are
not met.

**cmft's pace** on its own workload: 0.52-0.67 s (medians of 5 in two runs)
against cmft's quoted 0.41 s. Where the time goes, stage by stage in one
process: about 0.12 s of start-up before the file is opened (Python, numpy
0.08 s, click, OpenImageIO); the RGBE decode, 0.12-0.14 s on one core, now
overlapped with the resampling (`envtool.io.images.stream_image` decodes on a
thread into the final array while `projection_to_cube` resamples each block
once its rows are in, the +Y face first); about 0.3 s of CPU of bilinear
lookups on two threads (each texel's four neighbours gathered whole, a
`take` of 12-byte items); 0.1 s encoding the six RGBE faces on two threads
beside the 0.06 s seam check. The start-up and numpy's
per-operation cost are what is left: compiled lookups (an extension or a new
dependency) would be the next step, not more numpy.

**`check --jobs 2` on 64 small assets**: 1.45-1.49 x `--jobs 1`. Both got
faster today (`--jobs 1` 1.8 -> 1.4 s, `--jobs 2` 1.1 -> 1.0 s), and so the
ratio fell: `--jobs 1` already runs part of its work on the second core
(its CPU seconds exceed its wall seconds by 10-15%), both lanes of `--jobs 2`
pay about 0.2 s of imports, and the all-process CPU of `--jobs 2` over two
cores bounds its wall time at about 0.9 s, 1.6 x at best. On the larger shared
assets the same split reaches 1.57-1.76 x.

**Memory kept for reuse.** The command-line tool (not the Python API) sets
glibc's allocator to keep freed memory instead of faulting it in again
(`envtool/_allocator.py`: mmap threshold 32 MiB, 32 MiB of freed heap kept, one
arena per core): page faults cost more than the work on this virtual machine.
Medians of 3, glibc's defaults -> these: `check` of the 64 assets 155,000 ->
21,000 faults and 1.74 -> 1.35 s; `bake-normals` of the 4096^2 16-bit PNG
117,000 -> 34,000 and 1.25 -> 0.93 s; `ibl`, `preview normals` and `check` of
the ESO JPEG the same. The price: `convert` of the ESO JPEG (area filter)
peaks at 444 MiB instead of 382 MiB, the area filter's freed working arrays
staying in the heap.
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
