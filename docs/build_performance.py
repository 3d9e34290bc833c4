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
section below it. On 2026-12-16 the sections *Whole processes*, *Lat-long to
cube*, *`envtool check`* and *`envtool preview`* were rerun between 11:36 and
12:00 UTC, *`envtool ibl`* at 12:18, with nothing else running but in a slow spell of the virtual machine:
py360convert's own script, measured in the same runs, took 2.0-3.2 s against
1.65-1.77 s at 10:14, so their absolute figures sit above the morning's and the
ratios to tools measured beside them are what compares. The other sections are
from 10:14-10:27 UTC the same day, or older where they say so. The same process
varies by 10-30% from run to run on this machine, in CPU time as well as wall
time, so targets near their limit are given with every run that measured them.
Compute timings are best of 3 in one process.

## Targets

| command | target | measured | |
|---|---|---|---|
| convert | bilinear 4096x2048 -> 1024 compute <= 0.35 x py360convert bilinear | 0.210 s vs 1.347 s = 0.16 x (11:37, slow spell; 0.19 x at 10:18) | PASS |
| convert | default filter, 4096x2048 -> 128: RMSE <= 1/5 of py360convert bilinear, and below its bicubic | 0.0010 vs 0.112 (bilinear), 0.117 (bicubic) | PASS |
| convert | whole process 4096x2048 -> 1024 under 600 MiB | 293 MiB (cmft's workload, *Whole processes* below) | PASS |
| convert | cmft's workload (.hdr in, six 1024 .hdr out) <= 1.0 x cmft (0.41 s, 227 MiB, the issue's figure) and <= 300 MiB | medians of 5: 0.70 s (1.21 s CPU) at 11:38, 0.81 s (1.33 s CPU) at 11:43, 0.67 s (1.13 s CPU) at 11:57, single runs 0.57-1.07 s; `bench_convert` at 11:37: 0.76 s, 0.68 s with `--no-check`; 292-293 MiB; 0.52-0.67 s at 10:14-10:21 | FAIL (time) |
| convert | py360convert's workload (float EXR in, half EXR faces) <= 0.5 x its script | 1.05 s vs 2.63 s = 0.40 x, 1.08 s vs 2.35 s = 0.46 x, 1.08 s vs 2.75 s = 0.39 x, 0.90 s vs 2.21 s = 0.41 x (11:37-11:58) | PASS |
| convert | ESO 6000x3000 JPEG -> 1024 PNG faces <= 4 s, 700 MiB | 2.49 s, 2.66 s, 2.86 s (medians of 5), 443-444 MiB (11:38-11:58) | PASS |
| convert | `envtool --help` <= 0.15 s above `python -c pass` | 0.02-0.04 s above (medians of 7) | PASS |
| bake-normals | central 4096^2 compute <= 0.5 s, every kernel < 1 s | 0.23 s; sobel 0.27, scharr 0.28, prewitt 0.27 s (10:23, load 1.2) | PASS |
| bake-normals | whole process peak <= 4 x the float32 output | 365 MiB (float EXR) and 197 MiB (8-bit PNG, streamed) = 1.9 x and 1.0 x | PASS |
| bake-normals | 4096^2 16-bit PNG to 16-bit PNG, whole process <= 3 s | 1.25 s, 1.27 s, 1.05 s (11:38-11:57), 179 MiB; 0.87-1.00 s at 10:14-10:24 | PASS |
| tangents | MikkTSpace 1M triangles <= 10 s and <= 2 GiB | 3.4-6.0 s, 1.07 GiB (2026-12-13) | PASS |
| tangents | Lengyel 1M triangles <= 2 s | 1.3 s (2026-12-13) | PASS |
| tangents | whole scene, 328k-triangle icosphere GLB <= 1.0 x gltf-transform 4.5.1 `tangents` | 1.90 s vs 2.71 s = 0.70 x (425 vs 367 MiB; 10:25, load 1.1) | PASS |
| preview | skybox + mirror sphere 512^2 <= 0.5 s per view | 0.050-0.059 s (11:42) | PASS |
| preview | 20k-triangle torus 512^2 <= 2 s per view | 0.27 s | PASS |
| preview | `preview normals` of a 2K pair <= 6 s, 700 MiB whole process | 2.36 s, 2.07 s, 2.55 s, 2.43 s (medians, 11:38-11:59), 494 MiB | PASS |
| preview | every preview <= 2x the renders it shows (views and FLIP maps, timed inside fresh processes) | cube 1.57x, cube --against 1.29x, tangents of a 20k-triangle OBJ 1.95x (1.83x at 10:17), panel.gltf 1.59x, normals 512 1.73x, Metal08 1.91x, ibl 1.06x (medians of 3, 11:42) | PASS |
| check | the ESO 6000x3000 JPEG <= 2 s, 600 MiB | 1.53 s, 1.44 s, 1.46 s, 1.34 s, 1.59 s, 332-333 MiB (five runs, 11:38-12:00) | PASS |
| check | a folder of 60+ assets: `--jobs 2` >= 1.6 x `--jobs 1` on 2 cores | 64 generated: 1.56 x (11:39), 1.78 x (`bench_check`, 11:40), 1.49 x (11:44), 1.60 x (11:58), 1.49 x (`bench_check`, 11:59); the shared assets: 1.73 x, 1.71 x, 1.57 x, 1.61 x, 1.79 x | FAIL on the 64 small assets in three runs of five (median 1.56 x); the shared assets pass in four of five |
| ibl | default quality, 1024x512 HDR -> 256^2, <= 0.5 x cmgen's wall time, lower error | 1.97 s vs 4.73 s = 0.42 x (CPU 0.26 x) at 12:18, 1.38 s vs 4.08 s = 0.34 x at 10:25; 0.67 % vs 2.54 % mean error, unchanged by the overflow fix (alternating runs of `ibl` on the sample against the morning's code: 1.75 s vs 1.70 s, medians of 6) | PASS |
| ibl | level 0 <= 1 %, r >= 0.3 <= 3 %, edges <= 1.7 x, irradiance and SH <= 1 %, table <= 0.01 | 0.39 %, 1.99 %, 1.13 x, 0.01 %, 0.001 %, 0.0092 | PASS |

The whole-process targets of issue 14 are measured together by
`benchmarks/bench_whole.py`: the section *Whole processes* right below. Two are
not met.

**cmft's pace** on its own workload: 0.70-0.81 s in the slow spell (medians
of 5; 0.52-0.67 s this morning) against cmft's quoted 0.41 s. Where the time
goes, stage by stage in one process (timestamps inside the command, 11:20-11:30
UTC): 0.10-0.12 s of start-up before the command runs (Python, numpy 0.07-0.10
s, click, OpenImageIO) and 0.04 s more before the file is open (the command's
modules); the RGBE decode, 0.15 s on a core of its own, 0.21-0.29 s while the
resampling threads share the cores with it; the bilinear lookups run behind the
decode and end 0.1-0.25 s after it (the six faces alone, in one process:
0.201 s on one thread and 0.182 s on two, against 0.310 s and 0.190 s before
today's changes to the samplers, medians of 5 at 11:58); then 0.12-0.16
s writing the six RGBE faces on two threads beside the 0.06 s seam check. The
interpreter's teardown after the command, 35-60 ms, is gone (the process ends
with `os._exit` once its exit handlers have run). Start-up plus decode already
take 0.25-0.3 s; the rest of the work is about 0.5 s of CPU on two cores, so
0.41 s would need compiled lookups and encoders, not more numpy. Measured
and left out: giving the decoder a core to itself until it is done (30
alternating runs each: 0.693 s against 0.671 s without, no gain), and writing
each face on a thread as soon as its last block is done (20 alternating runs:
0.708 s against 0.632 s without: the writer takes the CPU the decoder and the
lookups need). Inner chunks
of 8192 points are used only where one thread does all the lookups: on two
threads the threads then queue for the GIL between short numpy operations.

**`check --jobs 2` on 64 small assets**: 1.49-1.78 x `--jobs 1` in five runs,
median 1.56 x (1.45-1.49 x this morning). The fork server of `--jobs 2` no longer tears its
interpreter down after the command (it held the command's output open 30-40 ms
longer), and the command does not either. What is left is structural:
`--jobs 1` already runs part of its work on the second core (its CPU seconds
exceed its wall seconds by 10-15%), both lanes of `--jobs 2` pay about 0.2 s of
imports, and the all-process CPU of `--jobs 2` over two cores bounds its wall
time close to what it measures (2.29 s of CPU against 1.23 s of wall at 11:44).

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

**One BLAS thread.** numpy's OpenBLAS starts a thread per core on import, and
each spins for about 0.1 s of CPU before it sleeps, at start-up and after every
BLAS call; envtool makes no BLAS call worth a second thread. The command-line
tool asks for one (`envtool/_blas.py`; a user's `OPENBLAS_NUM_THREADS` wins, the
Python API is left alone). Alternating fresh processes at 12:50-12:56 UTC, main
before -> after: cmft's workload 0.619 -> 0.570 s (1.07 -> 0.90 s of CPU, 16
runs each); `bake-normals` of the 4096^2 16-bit PNG 0.92 -> 0.86 s (1.24 -> 1.05
s of CPU); `check` of the 64 assets 1.40 -> 1.38 s with `--jobs 1` and 0.92 ->
0.90 s with `--jobs 2`; `ibl` of the sample 1.61 s either way (1.98 -> 1.62 s of
CPU).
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
