"""``envtool tangents`` beside gltf-transform's ``tangents`` on the same glTF files.

gltf-transform (npm ``@gltf-transform/cli`` 4.5.1, MikkTSpace compiled to WebAssembly,
installed by ``npm ci --prefix tests``) is the anchor of issue 12: for every file,
both whole processes are run alternately (``--repeat`` times each); the table gives
the median wall time and peak RSS (GNU ``time``), what each output keeps (nodes,
meshes, materials, textures, images, cameras, attributes), and the per-corner
agreement of the two tangents (share of corners within 0.1 degree with equal ``w``).

Files: a 328k-triangle icosphere GLB with a normal-mapped material (generated here),
the generated two-mesh scene of the tests, and the two-mesh scene of Khronos'
NormalTangentMirrorTest and Blender's Suzanne where ``../shared/assets`` exists.

Writes ``docs/_perf_tangents_scene.md``.
Usage: ``python benchmarks/bench_tangents_scene.py [--repeat 3]``
"""

from __future__ import annotations

import argparse
import datetime
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _gltf_scene import asset_scene, generated_scene, png_bytes  # noqa: E402
from _machine import cpu_model  # noqa: E402

from envtool.io.gltf import (  # noqa: E402
    GltfDocument,
    accessor_raw,
    add_accessor,
    read_document,
    write_document,
)

GLTF_TRANSFORM = ROOT / "tests" / "node_modules" / ".bin" / "gltf-transform"
ASSETS = Path(os.environ.get("ENVTOOL_SHARED_ASSETS") or ROOT.parent / "shared" / "assets")


def icosphere_glb(path: Path, subdivisions: int = 7) -> Path:
    """An icosphere (``20 4^s`` triangles) with spherical UVs and a normal-mapped material."""
    import trimesh

    path.parent.mkdir(parents=True, exist_ok=True)
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    p = np.asarray(sphere.vertices, np.float64)
    faces = np.asarray(sphere.faces, np.int64)
    uv = np.stack([np.arctan2(p[:, 2], p[:, 0]) / (2 * np.pi) + 0.5, np.arccos(p[:, 1]) / np.pi], 1)
    document = GltfDocument(json={"asset": {"version": "2.0"}}, buffers=[], path=path.parent / "x")
    attributes = {
        "POSITION": add_accessor(document, p.astype(np.float32), target=34962, bounds=True),
        "NORMAL": add_accessor(document, p.astype(np.float32), target=34962),
        "TEXCOORD_0": add_accessor(document, uv.astype(np.float32), target=34962),
    }
    indices = add_accessor(document, faces.reshape(-1).astype(np.uint32), target=34963)
    (path.parent / "normal.png").write_bytes(png_bytes(np.tile([128, 128, 255], (4, 4, 1))))
    document.json.update(
        {
            "meshes": [
                {"primitives": [{"attributes": attributes, "indices": indices, "material": 0}]}
            ],
            "materials": [{"normalTexture": {"index": 0}}],
            "textures": [{"source": 0}],
            "images": [{"uri": "normal.png"}],
            "nodes": [{"mesh": 0}],
            "scenes": [{"nodes": [0]}],
            "scene": 0,
        }
    )
    document.image_files[0] = path.parent / "normal.png"
    write_document(document, path)
    return path


def measure(command: list[str]) -> tuple[float, float]:
    """Wall seconds and peak RSS (MiB) of one whole process.

    The command runs under ``/usr/bin/time -f %M`` (GNU time): a child forked from
    this process would inherit its high-water RSS, so ``wait4`` here would
    overstate small runs.
    """
    start = time.perf_counter()
    done = subprocess.run(
        ["/usr/bin/time", "-f", "%M", *command], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{command} failed: {done.stderr.decode()[-400:]}")
    return wall, int(done.stderr.decode().strip().splitlines()[-1]) / 1024


def kept(path: Path) -> dict:
    doc = read_document(path).json
    counts = {
        k: len(doc.get(k, []))
        for k in ("nodes", "meshes", "materials", "textures", "images", "cameras")
    }
    counts["attributes"] = sorted(
        {a for m in doc.get("meshes", []) for p in m["primitives"] for a in p["attributes"]}
    )
    return counts


def corner_tangents(path: Path) -> list:
    document = read_document(path)
    out = []
    for mesh in document.json["meshes"]:
        for prim in mesh["primitives"]:
            if "TANGENT" not in prim["attributes"]:
                out.append(None)
                continue
            n = accessor_raw(document, prim["attributes"]["POSITION"]).shape[0]
            idx = (
                accessor_raw(document, prim["indices"]).reshape(-1)
                if "indices" in prim
                else np.arange(n)
            )
            pos = accessor_raw(document, prim["attributes"]["POSITION"])[idx].astype(np.float64)
            t = accessor_raw(document, prim["attributes"]["TANGENT"])[idx].astype(np.float64)
            out.append((pos, t))
    return out


def agreement(a: Path, b: Path) -> str:
    shares = []
    for x, y in zip(corner_tangents(a), corner_tangents(b), strict=False):
        if x is None or y is None or x[0].shape != y[0].shape:
            continue
        cos = np.einsum("ij,ij->i", x[1][:, :3], y[1][:, :3])
        close = (np.degrees(np.arccos(np.clip(cos, -1, 1))) < 0.1) & (x[1][:, 3] == y[1][:, 3])
        shares.append(f"{100 * close.mean():.2f}%")
    return ", ".join(shares) or "n/a"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", default=str(ROOT / "docs" / "_perf_tangents_scene.md"))
    opts = parser.parse_args()
    if not GLTF_TRANSFORM.exists():
        sys.exit("gltf-transform is missing: run `npm ci --prefix tests`")
    work = Path(tempfile.mkdtemp(prefix="bench_tangents_"))
    files = {"icosphere, 327,680 triangles (.glb)": icosphere_glb(work / "ico" / "ico.glb")}
    (work / "gen").mkdir()
    files["generated two-mesh scene (.gltf)"] = generated_scene(work / "gen")
    mirror = ASSETS / "meshes" / "NormalTangentMirrorTest" / "NormalTangentMirrorTest.gltf"
    suzanne = ASSETS / "meshes" / "Suzanne_gltf" / "Suzanne.gltf"
    if mirror.exists() and suzanne.exists():
        (work / "assets").mkdir()
        files["NormalTangentMirrorTest + Suzanne (.gltf)"] = asset_scene(
            mirror, suzanne, work / "assets" / "scene.gltf"
        )
    rows = []
    for label, src in files.items():
        ours, theirs = src.parent / "envtool.glb", src.parent / "gltf-transform.glb"
        envtool_cmd = [sys.executable, "-m", "envtool", "tangents", str(src), "-o", str(ours)]
        gt_cmd = [str(GLTF_TRANSFORM), "tangents", str(src), str(theirs), "--overwrite"]
        times = {"envtool": [], "gltf-transform": []}
        for _ in range(opts.repeat):
            for name, command in (("envtool", envtool_cmd), ("gltf-transform", gt_cmd)):
                times[name].append(measure(command))
        med = {
            k: (statistics.median(t for t, _ in v), statistics.median(m for _, m in v))
            for k, v in times.items()
        }
        k_src, k_ours, k_theirs = kept(src), kept(ours), kept(theirs)
        rows.append((label, med, k_src, k_ours, k_theirs, agreement(ours, theirs)))
        print(rows[-1], flush=True)
    lines = [
        "### `envtool tangents` beside gltf-transform's `tangents` (whole scenes)",
        "",
        f"Machine: {cpu_model()}, {os.cpu_count()} cores, 24 GiB. Date: "
        f"{datetime.date.today().isoformat()}; load average at the end {os.getloadavg()[0]:.1f} "
        "(shared machine). Script: `benchmarks/bench_tangents_scene.py`; gltf-transform is npm "
        "`@gltf-transform/cli` 4.5.1 (MikkTSpace in WebAssembly), run with `--overwrite` so that "
        "both recompute existing tangents (envtool's default; gltf-transform's default keeps them).",
        "",
        f"Whole processes, run alternately, median of {opts.repeat}; peak RSS from GNU `time -f %M`. "
        "Agreement: share of corners whose tangents are within 0.1 degree with equal w, per "
        "primitive both gave TANGENT. Target (issue 14): envtool at most 1.0x gltf-transform's "
        "time on the icosphere.",
        "",
        "| file | envtool s | envtool MiB | gltf-transform s | gltf-transform MiB | time ratio "
        "| agreement | kept by envtool | kept by gltf-transform |",
        "|---|---:|---:|---:|---:|---:|---|---|---|",
    ]

    def describe(k, src):
        parts = [
            f"{k[n]}/{src[n]} {n}"
            for n in ("nodes", "meshes", "materials", "textures", "images", "cameras")
        ]
        missing = sorted(set(src["attributes"]) - set(k["attributes"]))
        return ", ".join(parts) + ("; lost " + " ".join(missing) if missing else "; all attributes")

    for label, med, k_src, k_ours, k_theirs, agree in rows:
        e, g = med["envtool"], med["gltf-transform"]
        lines.append(
            f"| {label} | {e[0]:.2f} | {e[1]:.0f} | {g[0]:.2f} | {g[1]:.0f} | {e[0] / g[0]:.2f}x "
            f"| {agree} | {describe(k_ours, k_src)} | {describe(k_theirs, k_src)} |"
        )
    Path(opts.out).write_text("\n".join(lines) + "\n")
    print("wrote", opts.out)


if __name__ == "__main__":
    main()
