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
13:06, 13:41 and 13:57, *`envtool check`* at 13:30, *`envtool preview`* at
13:32, the area filter, `bake-normals` and the tangents sections at
13:33-13:39. After the changes of 14:24-14:40 below (one lookup thread while a
source decodes, the faces written as they are done, a cheaper seam check,
`check --jobs` forking its workers from the command), *Whole processes* was
rerun at 14:41, *`envtool check`* at 14:42 and 14:47, *Lat-long to cube* at
14:59, the area filter at 15:00, *`envtool preview`* at 15:01 and *`envtool
ibl`* at 15:02 (the sections show those runs; every error figure came out as
before). *Whole processes* was rerun at 15:58 with cmft, built by hand on this
machine (see *cmft, built here* below), running beside envtool, then *`envtool
check`* at 16:07 and *`envtool preview`* at 16:08. The same process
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
| convert | bilinear 4096x2048 -> 1024 compute <= 0.35 x py360convert bilinear | 0.173 s vs 0.903 s = 0.19 x (14:59; 0.18 x at 13:08, 0.16 x at 11:37) | PASS |
| convert | default filter, 4096x2048 -> 128: RMSE <= 1/5 of py360convert bilinear, and below its bicubic | 0.0010 vs 0.112 (bilinear), 0.117 (bicubic) | PASS |
| convert | whole process 4096x2048 -> 1024 under 600 MiB | 268 MiB (cmft's workload, *Whole processes* below, 15:58; 280 MiB at 14:41, before `.hdr` faces that need no cleaning were handed to the encoder uncopied, 284 MiB at 13:57, 292 MiB before the face tables were scaled by blocks); 277 MiB for the float EXR in `bench_convert` (14:59) | PASS |
| convert | cmft's workload (.hdr in, six 1024 .hdr out) <= 1.0 x cmft and <= 300 MiB | beside cmft, alternating fresh processes: 0.55 s against 0.68 s = 0.82 x (medians of 20 each, 16:00; CPU 0.81 s against 0.67 s, cmft being single-threaded; 268 against 226 MiB), 0.55 s against 0.66 s = 0.83 x (15 each, 15:56), `bench_whole` 0.61 s against 0.82 s = 0.74 x (5 each, 15:58; 0.61 s with `--no-check`); installed by the Quick start's `pip install .`, 0.46 s against 0.64 s = 0.72 x (16 each, 16:12). Until 15:56 cmft's figure was quoted as 0.41 s, from the issue's runs of 2026-12-13 (cmft took 0.4-0.9 s in them): envtool's 0.505 s (14:45) was 1.23 x that | PASS |
| convert | py360convert's workload (float EXR in, half EXR faces) <= 0.5 x its script | `bench_whole`: 0.42 x (13:06), 0.40 x (13:41), 0.44 x (13:57), 0.44 x (14:41), 0.37 x (15:58); `bench_convert`: 0.45 x (13:09), 0.46 x (14:59) | PASS |
| convert | ESO 6000x3000 JPEG -> 1024 PNG faces <= 4 s, 700 MiB | 2.68 s, 2.51 s, 2.09 s, 2.36 s, 2.35 s (medians of 5, 13:06, 13:41, 13:57, 14:41, 15:58), 443-445 MiB | PASS |
| convert | `envtool --help` <= 0.15 s above `python -c pass` | 0.02-0.03 s above (medians of 7, five runs) | PASS |
| bake-normals | central 4096^2 compute <= 0.5 s, every kernel < 1 s | 0.31 s; sobel 0.36, scharr 0.36, prewitt 0.35 s (13:35, load 1.4; 0.23-0.28 s at 10:23) | PASS |
| bake-normals | whole process peak <= 4 x the float32 output | 365 MiB (float EXR) and 197 MiB (8-bit PNG, streamed) = 1.9 x and 1.0 x | PASS |
| bake-normals | 4096^2 16-bit PNG to 16-bit PNG, whole process <= 3 s | `bench_whole`: 1.14 s, 0.86 s, 0.95 s, 1.07 s, 0.95 s (medians of 5, 13:06, 13:41, 13:57, 14:41, 15:58); `bench_normals`: 1.09 s (13:35); 178-179 MiB | PASS |
| tangents | MikkTSpace 1M triangles <= 10 s and <= 2 GiB | 3.80 s plain, 4.04 s mirrored (best of 2, 13:39), 1.07 GiB traced; 3.4-6.0 s on 2026-12-13 | PASS |
| tangents | Lengyel 1M triangles <= 2 s | 0.96-1.01 s (13:39; 1.3 s on 2026-12-13) | PASS |
| tangents | whole scene, 328k-triangle icosphere GLB <= 1.0 x gltf-transform 4.5.1 `tangents` | 1.71 s vs 3.06 s = 0.56 x (425 vs 367 MiB; 13:36, load 1.2; 0.70 x at 10:25) | PASS |
| preview | skybox + mirror sphere 512^2 <= 0.5 s per view | 0.068-0.070 s (16:08, load 1.3; 0.051-0.056 s at 15:01, 0.048-0.072 s at 13:32) | PASS |
| preview | 20k-triangle torus 512^2 <= 2 s per view | 0.35 s (16:08; 0.26 s at 15:01, 0.36 s at 13:32) | PASS |
| preview | `preview normals` of a 2K pair <= 6 s, 700 MiB whole process | `bench_whole`: 1.90 s, 1.80 s, 2.06 s, 1.95 s, 1.89 s (13:06, 13:41, 13:57, 14:41, 15:58); `bench_preview`: 2.39 s, 2.61 s, 2.55 s, 2.38 s (13:10, 13:32, 15:01, 16:08); 493-494 MiB | PASS |
| preview | every preview <= 2x the renders it shows (views and FLIP maps, timed inside fresh processes) | medians of 3 at 16:08 (15:01; 13:32; 13:10): cube 1.65x (1.79x; 1.73x; 1.98x), cube --against 1.61x (1.54x; 1.43x; 1.36x), tangents of a 20k-triangle OBJ 1.76x (1.99x; 1.82x; 1.37x), panel.gltf 1.59x (1.79x; 1.65x; 1.85x), normals 512 1.51x (1.94x; 1.43x; 1.44x), Metal08 1.98x (1.82x; 1.94x; 1.45x), ibl 1.04x (1.07x; 1.24x; 1.11x). Each moves by up to 0.5x between runs; none reached 2x, though the OBJ's tangents (15:01) and the Metal08 pair (16:08) came within 0.02x of it | PASS |
| check | the ESO 6000x3000 JPEG <= 2 s, 600 MiB | `bench_whole`: 1.24 s, 1.32 s, 1.15 s, 1.15 s, 1.21 s (13:06, 13:41, 13:57, 14:41, 15:58); `bench_check`: 1.08 s, 1.34 s, 1.17 s, 1.24 s, 1.19 s (13:09, 13:30, 14:42, 14:47, 16:07); 331-333 MiB | PASS |
| check | a folder of 60+ assets: `--jobs 2` >= 1.6 x `--jobs 1` on 2 cores | since the workers are forked from the command (14:40): 64 generated assets `bench_whole` 1.65 x and 1.64 x (medians of 5, 14:41 and 15:58), `bench_check` 1.58 x, 1.78 x and 1.62 x (medians of 3 at 14:42, of 5 at 14:47 and 16:07), 1.64 x (9 alternating pairs at 14:36; single pairs 1.27-1.90 x); the shared assets 1.68 x, 1.73 x, 1.81 x, 1.79 x, 1.66 x (15:58) and 1.71 x (16:07). Before, from a fork server: 1.43-1.59 x on the 64 assets in six measurements (13:06-13:57) | PASS in six measurements of seven on the 64 small assets (1.58 x in the other), and on the shared assets in every one |
| ibl | default quality, 1024x512 HDR -> 256^2, <= 0.5 x cmgen's wall time, lower error | 1.50 s vs 4.12 s = 0.36 x (CPU 1.51 vs 7.90 s = 0.19 x) at 15:02; 1.65 s vs 4.20 s = 0.39 x at 13:11; 0.67 % vs 2.54 % mean error | PASS |
| ibl | level 0 <= 1 %, r >= 0.3 <= 3 %, edges <= 1.7 x, irradiance and SH <= 1 %, table <= 0.01 | 0.39 %, 1.99 %, 1.13 x, 0.01 %, 0.001 %, 0.0092 | PASS |

The whole-process targets of issue 14 are measured together by
`benchmarks/bench_whole.py`: the section *Whole processes* right below. Every
one is met in its last run; `check --jobs 2` on 64 small assets is the closest
(1.64 x at 15:58 and 1.62 x at 16:07; 1.58 x in one run of seven).

**cmft's pace** on its own workload, cmft running beside envtool: 0.82 x (20
alternating runs each at 16:00: 0.55 s against 0.68 s), 0.83 x (15 each at
15:56) and 0.74 x (`bench_whole`, 5 each at 15:58), with envtool run from this
checkout (`python -m envtool`, an editable install). Installed as the Quick start
installs it (`pip install .` in a fresh clone, its `envtool` script): 0.72 x (16
each at 16:12: 0.46 s against 0.64 s). envtool uses both cores, so
its CPU time is 1.2 x cmft's (0.81 s against 0.67 s); cmft's run time on this
machine ranged over 0.62-0.92 s, envtool's over 0.41-0.90 s. Until 15:56
cmft could not be run here and its figure was quoted as 0.41 s, from the
issue's runs of 2026-12-13 (cmft took 0.4-0.9 s in them); against that, envtool's 0.505 s (15 runs at
14:45) was 1.23 x. Where the time goes, stage by stage in one process (timestamps inside
the command, 14:31 UTC, the fastest of three runs): Python, click and the
command's modules (numpy 0.045 s of it) are imported by 0.09 s; OpenImageIO
(0.02 s) is imported, the file open and its decoding started at 0.12 s; the face
coordinates' tables are made by 0.15 s, and the first lookups wait 0.013-0.019
s for their rows. The RGBE decode then has a core to itself until 0.25 s, and
one thread does every lookup on the other, face after face (+Y, the four
sides, -Y), 0.21-0.23 s of lookups, done at 0.40 s; the faces are encoded as
they are done, on the core the decoder has left (20 ms each), and the seam
check (45 ms) and the last face's encoding end at 0.45 s. The interpreter's
teardown is skipped (the process ends with `os._exit` once its exit handlers
have run), and numpy's OpenBLAS runs no thread that spins (see *One BLAS
thread* below). From the decode's start, both cores are busy: the decode and
the six encodings take about 0.25 s on one, the lookups and the seam check
about 0.29 s on the other, after a start-up of 0.12 s that a compiled tool
does not have. Going much below 0.45 s would need compiled lookups and
encoders, not more numpy. Measured and left out: two lookup threads beside the decoder (three busy threads on two cores:
the decode took 0.26-0.45 s instead of 0.15 s, and two threads did the
lookups no faster than one, 0.19-0.33 s against 0.20-0.24 s, at 1.6 times the
CPU); writing each face as soon as it is done while the decoder still runs
(20 alternating runs: 0.708 s against 0.632 s without: the writer took the CPU
the decoder and the lookups needed); OpenImageIO's own
`ImageBufAlgo.st_warp` as the resampler (0.12 s per 1024 face on two threads
with the triangle filter, about four times envtool's lookups); gathering
16-byte RGBA texels instead of 12-byte RGB ones (4.2 against 3.0 ns per
texel), or two neighbouring texels at once as one 24-byte item (the same time
per item as two 12-byte ones). Inner chunks of 8192 points are used where one
thread does the lookups, 65536 where several share them (short numpy
operations make the threads queue for the GIL).

**cmft, built here.** Neither a cmft binary nor a clone of its repository can
be had on this machine (no network but the package registries, and no
distribution that packages it), so cmft was rebuilt on 2026-12-16 from the text
of its public source (github.com/dariomanesku/cmft) as the code-search index
of this project's tools holds it, outside the repository (cmft's code is
not part of envtool). The index mixes files of several commits, so the
newest set that compiles together was taken: `src/cmft/image.cpp` (the
loading, the lat-long to cube conversion and the saving, unchanged), the
command line `src/cmft_cli/cmft_cli.h` and `main.cpp`, the headers of
`include/cmft/` and `src/cmft/common/` of 2015-2016. Written for the build,
none of it in the work: the OpenCL loader and the radiance, irradiance and
SH filters are stubs (`--filter none` reaches none of them), `print.h`, and
stb from Debian's `libstb-dev` (the fallback loader of non-HDR inputs).
Compiled with cmft's own release flags for 64-bit Linux gcc
(`dependency/dm/scripts/dm_toolchain.lua`: `-O3 -m64 -msse2 -mfpmath=sse
-fno-rtti -fno-exceptions`, gcc 12.2, no `-ffast-math`) and run as
`cmft --input in.hdr --filter none --srcFaceSize 0 --dstFaceSize 1024
--outputNum 1 --output0 out --output0params hdr,rgbe,facelist`. Its peak RSS,
226 MiB, is within 1 MiB of the issue's figure for the cmft it measured. Elsewhere
build it with its own `make linux-release64` and point `ENVTOOL_CMFT` at the
binary; `bench_whole` then runs it beside envtool (without one it quotes the
figure above) and compares the two tools' faces once (the section below says
how they differ and why, from cmft's source).

**One lookup thread while the source decodes.** A Radiance lat-long map is
decoded on a thread of its own while it is resampled. The lookups used to run
on two threads beside it, and the six faces were written after the last
lookup. Now, while the decoder runs, one worker does the lookups
(`run_parallel(extra_workers_wait=...)` in `envtool/core/_shared/parallel.py`
holds the others until the decoding has ended); for six face files stored
without exposure or tone curve, the faces are resampled one after another in
the order their rows arrive and each is handed to a writer
(`envtool/io/cubes.face_writer`: all six or none, as before) that starts once
the decoding has ended, on the core the decoder leaves. The faces are
byte-identical. Alternating fresh processes, main before -> after: 0.585 ->
0.542 s (16 runs each, 14:45 UTC; 0.906 -> 0.758 s of CPU), 0.604 -> 0.525 s
(12 runs, 14:22), 0.706 -> 0.661 s (16 runs at 14:21, in a slower spell); 283
-> 280 MiB. The seam check now tones each face side's lines once for all three
band widths and tells the cube finite by one sum: 62 -> 45 ms for a 1024 cube
(medians of 10 calls), the same scores to 3e-14.

**`check --jobs 2` forks its workers from the command.** The worker of `--jobs
2` came from a fork server: a fresh interpreter, with multiprocessing's
resource tracker a third one, that imported numpy, OpenImageIO and the rules
again (0.15-0.2 s of CPU), so the worker's lane started its first asset
0.06-0.09 s after the command's. A process with one thread can fork safely (no
other thread holds a lock the child would inherit locked); the command has one
when it has found the assets (Linux lists a process's threads, native ones
included, in `/proc/self/task`), so it now forks the worker from itself, with
every module imported (`envtool/local_workers.py`; a caller with threads, such
as a Python program with its own, still gets the fork server). Both lanes now
start within 0.01 s of each other, about 0.19 s in, and end within 0.03 s
(timestamps inside the processes, 14:38). Alternating runs of the 64
generated assets, 9 each at 14:36: `--jobs 2` 0.915 -> 0.848 s, 1.51 x ->
1.64 x `--jobs 1`, with the CPU of every process 1.66 -> 1.46 s, that of
`--jobs 1`; the shared assets (4 each): 1.64 x -> 1.79 x. What is left of the
gap to 2 x is the start-up of about 0.2 s that `--jobs 1` pays too and two
processes cannot share, and two processes sharing the caches and memory.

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
