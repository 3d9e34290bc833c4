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
section below it. Every section was rerun on 2026-12-16 between 13:06 and
13:57 UTC, one script after another with nothing else running (load 0.7-1.5):
*Lat-long to cube* and *`envtool ibl`* at 13:06-13:13, *Whole processes* at
13:06, 13:41 and 13:57 (the section shows the last run, after the face-table
change below),
*`envtool check`* at 13:30, *`envtool preview`* at 13:32, the area filter,
`bake-normals` and the tangents sections at 13:33-13:39. The same process
varies by 10-30% from run to run on this machine, in CPU time as well as wall
time, and by more in its slow spells, when touching fresh
memory is slow: allocating and filling 300 MiB took 0.06-0.3 s in four runs
of five at 13:01 and 0.8-1.0 s in the other (the kernel's page clearing was 3%
of the samples of one run of cmft's workload and 31% of another). So targets near
their limit are given with every run that measured them, and ratios to tools
measured in the same run compare better than absolute times. Compute timings
are best of 3 in one process.

## Targets

| command | target | measured | |
|---|---|---|---|
| convert | bilinear 4096x2048 -> 1024 compute <= 0.35 x py360convert bilinear | 0.176 s vs 0.972 s = 0.18 x (13:08; 0.16 x at 11:37, 0.19 x at 10:18) | PASS |
| convert | default filter, 4096x2048 -> 128: RMSE <= 1/5 of py360convert bilinear, and below its bicubic | 0.0010 vs 0.112 (bilinear), 0.117 (bicubic) | PASS |
| convert | whole process 4096x2048 -> 1024 under 600 MiB | 284 MiB (cmft's workload, *Whole processes* below; 292 MiB before the face tables were scaled by blocks) | PASS |
| convert | cmft's workload (.hdr in, six 1024 .hdr out) <= 1.0 x cmft (0.41 s, 227 MiB, the issue's figure) and <= 300 MiB | 0.534 s, median of 15 runs on their own at 13:14 (0.84 s CPU; the fastest 0.49 s) = 1.30 x; `bench_whole` (medians of 5): 0.69 s at 13:06, 0.54 s at 13:41, 0.73 s at 13:57 in a slow spell (1.19 s CPU; 0.51-0.69 s with `--no-check`); 284-292 MiB. Before today's one-BLAS-thread change: 0.67-0.81 s (medians of 5, 11:38-11:57) | FAIL (time) |
| convert | py360convert's workload (float EXR in, half EXR faces) <= 0.5 x its script | `bench_whole`: 0.42 x (13:06), 0.40 x (13:41), 0.44 x (13:57); `bench_convert`: 0.45 x (13:09) | PASS |
| convert | ESO 6000x3000 JPEG -> 1024 PNG faces <= 4 s, 700 MiB | 2.68 s, 2.51 s, 2.09 s (medians of 5, 13:06, 13:41, 13:57), 444-445 MiB | PASS |
| convert | `envtool --help` <= 0.15 s above `python -c pass` | 0.02-0.03 s above (medians of 7, three runs) | PASS |
| bake-normals | central 4096^2 compute <= 0.5 s, every kernel < 1 s | 0.31 s; sobel 0.36, scharr 0.36, prewitt 0.35 s (13:35, load 1.4; 0.23-0.28 s at 10:23) | PASS |
| bake-normals | whole process peak <= 4 x the float32 output | 365 MiB (float EXR) and 197 MiB (8-bit PNG, streamed) = 1.9 x and 1.0 x | PASS |
| bake-normals | 4096^2 16-bit PNG to 16-bit PNG, whole process <= 3 s | `bench_whole`: 1.14 s, 0.86 s, 0.95 s (medians of 5, 13:06, 13:41, 13:57); `bench_normals`: 1.09 s (13:35); 178-179 MiB | PASS |
| tangents | MikkTSpace 1M triangles <= 10 s and <= 2 GiB | 3.80 s plain, 4.04 s mirrored (best of 2, 13:39), 1.07 GiB traced; 3.4-6.0 s on 2026-12-13 | PASS |
| tangents | Lengyel 1M triangles <= 2 s | 0.96-1.01 s (13:39; 1.3 s on 2026-12-13) | PASS |
| tangents | whole scene, 328k-triangle icosphere GLB <= 1.0 x gltf-transform 4.5.1 `tangents` | 1.71 s vs 3.06 s = 0.56 x (425 vs 367 MiB; 13:36, load 1.2; 0.70 x at 10:25) | PASS |
| preview | skybox + mirror sphere 512^2 <= 0.5 s per view | 0.048-0.072 s (13:32; 0.049-0.050 s at 13:10) | PASS |
| preview | 20k-triangle torus 512^2 <= 2 s per view | 0.36 s (13:32; 0.26 s at 13:10) | PASS |
| preview | `preview normals` of a 2K pair <= 6 s, 700 MiB whole process | `bench_whole`: 1.90 s, 1.80 s, 2.06 s (13:06, 13:41, 13:57); `bench_preview`: 2.39 s and 2.61 s (13:10, 13:32); 494 MiB | PASS |
| preview | every preview <= 2x the renders it shows (views and FLIP maps, timed inside fresh processes) | medians of 3 at 13:32 (and at 13:10): cube 1.73x (1.98x), cube --against 1.43x (1.36x), tangents of a 20k-triangle OBJ 1.82x (1.37x), panel.gltf 1.65x (1.85x), normals 512 1.43x (1.44x), Metal08 1.94x (1.45x), ibl 1.24x (1.11x). Each moves by up to 0.5x between runs (the six renders of `preview cube` took 0.32 s at 13:10 and 0.47 s at 13:32); none reached 2x | PASS |
| check | the ESO 6000x3000 JPEG <= 2 s, 600 MiB | `bench_whole`: 1.24 s, 1.32 s, 1.15 s (13:06, 13:41, 13:57); `bench_check`: 1.08 s and 1.34 s (13:09, 13:30); 332-333 MiB | PASS |
| check | a folder of 60+ assets: `--jobs 2` >= 1.6 x `--jobs 1` on 2 cores | 64 generated: `bench_whole` 1.49 x, 1.43 x, 1.59 x (medians of 5, 13:06, 13:41, 13:57), `bench_check` 1.46 x twice (medians of 3, 13:09 and 13:30), 1.59 x (9 alternating pairs, 13:15; single pairs 1.51-1.88 x); the shared assets: 1.63 x, 1.80 x, 1.77 x, 1.63 x, 1.57 x (13:06-13:57) | FAIL on the 64 small assets in every run; the shared assets pass in four runs of five |
| ibl | default quality, 1024x512 HDR -> 256^2, <= 0.5 x cmgen's wall time, lower error | 1.65 s vs 4.20 s = 0.39 x (CPU 1.65 vs 7.95 s = 0.21 x) at 13:11; 0.67 % vs 2.54 % mean error | PASS |
| ibl | level 0 <= 1 %, r >= 0.3 <= 3 %, edges <= 1.7 x, irradiance and SH <= 1 %, table <= 0.01 | 0.39 %, 1.99 %, 1.13 x, 0.01 %, 0.001 %, 0.0092 | PASS |

The whole-process targets of issue 14 are measured together by
`benchmarks/bench_whole.py`: the section *Whole processes* right below. Two are
not met.

**cmft's pace** on its own workload: 0.534 s (median of 15 at 13:14) against
cmft's quoted 0.41 s; 0.69 s, 0.54 s and 0.73 s in `bench_whole`'s runs of five
at 13:06, 13:41 and 13:57. Where the
time goes, stage by stage in one process (timestamps inside the command, six
runs at 13:02 UTC, 0.50-0.67 s each): Python and click are up at 0.045 s; the
command's modules (numpy 0.045 s of it, OpenImageIO 0.02 s) are imported by
0.125 s; the file is open and the first lookups wait for their rows at 0.15 s;
the RGBE decode (0.15 s on a core of its own) and the bilinear lookups behind
it (0.18-0.20 s of CPU for the six faces) end at 0.37-0.51 s; writing the six
RGBE faces on two threads, beside the seam check, takes 0.11-0.15 s more. The
interpreter's teardown is skipped (the process ends with `os._exit` once its
exit handlers have run), and numpy's OpenBLAS runs no thread that spins (see
*One BLAS thread* below). Start-up plus decode take 0.3 s; the rest is about
0.5 s of CPU on two cores, so 0.41 s would need compiled lookups and encoders,
not more numpy. Measured and left out: giving the decoder a core to itself
until it is done (30 alternating runs each: 0.693 s against 0.671 s without, no
gain), writing each face on a thread as soon as its last block is done (20
alternating runs: 0.708 s against 0.632 s without: the writer takes the CPU the
decoder and the lookups need), OpenImageIO's own `ImageBufAlgo.st_warp` as the
resampler (0.12 s per 1024 face on two threads with the triangle filter, about
four times envtool's lookups), and gathering 16-byte RGBA texels instead of 12-byte
RGB ones (4.2 against 3.0 ns per texel). Inner chunks of 8192 points are used
only where one thread does all the lookups: on two threads the threads then
queue for the GIL between short numpy operations.

**`check --jobs 2` on 64 small assets**: 1.43-1.59 x `--jobs 1` in six
measurements at 13:06-13:57. Timestamps inside the command (13:00): both
lanes start their first asset 0.19-0.35 s after the command starts (Python,
click, numpy, OpenImageIO and the rules imported, the folder listed; the
worker's fork server imports the same beside it), and then work 0.6-0.8 s
each and end within 0.03 s of each other. `--jobs 1` spends its first 0.15-0.2
s the same way and then about 1.3-1.6 s on the assets, partly on a second
core already (its CPU seconds exceed its wall seconds by 3-5%): a fixed 0.2-0.25
s that two processes cannot share puts the ratio at about 1.6 x for this
folder, and faster checks lower it. The fork server's imports add about 0.1-0.2
s of CPU, overlapped by the command's own imports.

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

**Face coordinates by blocks.** A lat-long map's face coordinates are scaled
from the canonical tables a block of rows at a time (`FaceCoordinates` in
`envtool/core/cube/latlong_tables.py`), where six full-size `x` and `y` tables
used to stay allocated through the resampling. The faces are byte-identical;
cmft's workload peaks at 283-285 MiB instead of 290-295 MiB (three alternating
runs at 13:50), and takes the same time (before -> after, 14 alternating runs
each: 0.589 -> 0.565 s at 13:50, 0.676 -> 0.693 s at 13:59 in a slow spell).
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
