"""Figures of the seam check (docs/check.md): correct cubes, broken variants, small sizes.

    python benchmarks/bench_seams.py

For every correct cube (the two real edge-inclusive PNG cubes, an analytic
field, and seven real HDRIs converted by envtool or looked up by nearest and
bilinear sampling): its worst edge and corner score, then the lowest and the
median worst-edge score of its 38 broken variants (each face rotated by 90,
180 and 270 degrees, mirrored both ways, and 8 swaps of two faces) with how
many of them fail. Then the worst edge score of correct cubes by face size,
where sizes under MIN_CONCLUSIVE_SIZE are measured but not judged.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "core" / "cube"))
from _make import broken_variants  # noqa: E402  (the tests' broken variants and lookups)
from test_seams import analytic_cube, latlong_lookup, read_float  # noqa: E402

from envtool.core.cube.projections import latlong_to_cube  # noqa: E402
from envtool.core.cube.seams import MIN_CONCLUSIVE_SIZE, check_cube_seams  # noqa: E402
from envtool.io.cubes import read_cube  # noqa: E402

ASSETS = ROOT / ".." / "shared" / "assets"
HDRIS = [
    "venice_sunset_1k.hdr",
    "royal_esplanade_1k.hdr",
    "studio_small_03_1k.hdr",
    "potsdamer_platz_1k.hdr",
    "blender_studiolight_forest.exr",
    "blender_studiolight_interior.exr",
    "blender_studiolight_sunrise.exr",
]


def correct_cubes():
    yield (
        "citrus_orchard_puresky_512 (PNG)",
        read_cube(ASSETS / "cubemaps" / "citrus_orchard_puresky_512").faces,
    )
    yield "eso_milkyway_1024 (PNG)", read_cube(ASSETS / "cubemaps" / "eso_milkyway_1024").faces
    yield "analytic field, N=64", analytic_cube(64)
    for name in HDRIS:
        image = read_float(ASSETS / "equirect_hdr" / name)
        yield f"{name}: envtool convert N=256", latlong_to_cube(image, 256)
        yield f"{name}: envtool convert N=64", latlong_to_cube(image, 64)
        yield f"{name}: nearest N=256", latlong_lookup(image, 256, "nearest")
        yield f"{name}: bilinear N=512", latlong_lookup(image, 512, "bilinear")


def main() -> None:
    print(
        "| correct cube | worst edge | worst corner | verdict | broken: lowest / median (failed) | ms |"
    )
    print("|---|---:|---:|---|---|---:|")
    for name, cube in correct_cubes():
        t = time.perf_counter()
        report = check_cube_seams(cube)
        ms = (time.perf_counter() - t) * 1000
        scores, failed = [], 0
        for _, broken in broken_variants(cube):
            r = check_cube_seams(broken)
            scores.append(r.worst_edge.score)
            failed += not r.passed
        corner = max(c.score for c in report.corners)
        verdict = "pass" if report.passed else "FAIL"
        print(
            f"| {name} | {report.worst_edge.score:.2f} | {corner:.2f} | {verdict} | "
            f"{min(scores):.2f} / {np.median(scores):.1f} ({failed}/{len(scores)}) | {ms:.0f} |",
            flush=True,
        )
    sizes = (8, 16, 32, 48, 64, 128)
    print(
        f"\nWorst edge score of correct cubes by face size (< {MIN_CONCLUSIVE_SIZE}: not judged)\n"
    )
    print("| HDRI | " + " | ".join(map(str, sizes)) + " |")
    print("|---|" + "---|" * len(sizes))
    for name in HDRIS:
        image = read_float(ASSETS / "equirect_hdr" / name)
        cells = []
        for n in sizes:
            r = check_cube_seams(latlong_to_cube(image, n), min_size=1)
            cells.append(f"{r.worst_edge.score:.2f}{' !' if not r.passed else ''}")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
