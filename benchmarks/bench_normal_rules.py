"""The normal-map statistics behind ``check``'s defaults, on real and broken maps.

Measures, for the authored maps in ``../shared/assets/height_normal`` (ambientCG
Chip005, Ice002, Moss002: NormalGL and NormalDX; cc0textures Metal08, DirectX),
for maps baked by envtool from their height maps (8-bit PNG and JPEG), and for
broken variants (flipped green, red and blue swapped, green and blue swapped,
inverted, the height map as RGB, colour textures, uniform noise, an sRGB-decoded
map): the figures of ``normal.content``, ``normal.length``, ``normal.z`` and
``normal.convention`` and the verdict of the default rules. Writes the table
between the markers of the section "Normal-map defaults" in docs/check.md.

    python benchmarks/bench_normal_rules.py
"""

from __future__ import annotations

import datetime
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

BEGIN = "<!-- normal-defaults:begin -->"
END = "<!-- normal-defaults:end -->"


def rules_of(x, bits, expected):
    from envtool.core.check.normals import normal_map_rules

    return {r.rule: r for r in normal_map_rules(x, bits=bits, expected=expected)}


def row(name, x, bits, expected, should_pass):
    r = rules_of(x, bits, expected)
    failed = [k.split(".")[1] for k, v in r.items() if not v.passed and v.severity == "error"]
    verdict = "pass" if not failed else "FAIL " + ", ".join(failed)
    right = (not failed) == should_pass
    conv = r.get("normal.convention")
    return (
        f"| {name} | {expected} | {r['normal.content'].figure:.3f} | "
        f"{r['normal.length'].figure:.4f} | {r['normal.z'].figure:.4f} | "
        + (f"{conv.figure:.2f}" if conv is not None and np.isfinite(conv.figure) else "-")
        + f" | {verdict} | {'yes' if right else '**no**'} |"
    ), right


def main() -> None:
    from _paths import ASSETS

    from envtool.core.colour import srgb_to_linear
    from envtool.core.normals.height import encode_normals, height_to_normals
    from envtool.io.images import read_image, write_image

    root = ASSETS / "height_normal"
    if not root.exists():
        sys.exit(f"{root} is missing: the table needs the real maps")
    authored = [
        (
            "ambientCG Chip005 NormalGL (1K JPEG)",
            "ambientcg_Chip005/Chip005_1K_NormalGL.jpg",
            "opengl",
        ),
        ("ambientCG Chip005 NormalDX", "ambientcg_Chip005/Chip005_1K_NormalDX.jpg", "directx"),
        ("ambientCG Ice002 NormalGL", "ambientcg_Ice002/Ice002_1K-JPG_NormalGL.jpg", "opengl"),
        ("ambientCG Moss002 NormalGL", "ambientcg_Moss002/Moss002_1K_NormalGL.jpg", "opengl"),
        ("ambientCG Moss002 NormalDX", "ambientcg_Moss002/Moss002_1K_NormalDX.jpg", "directx"),
        (
            "cc0textures Metal08 nrm (2K JPEG, DirectX)",
            "cc0textures_Metal08_2K/Metal08_nrm.jpg",
            "directx",
        ),
    ]
    heights = [
        ("Chip005", "ambientcg_Chip005/Chip005_1K_Displacement.jpg"),
        ("Moss002", "ambientcg_Moss002/Moss002_1K_Displacement.jpg"),
        ("Metal08", "cc0textures_Metal08_2K/Metal08_disp.jpg"),
    ]
    rows, wrong = [], 0

    def add(name, x, bits, expected, should_pass):
        nonlocal wrong
        text, right = row(name, x, bits, expected, should_pass)
        rows.append(text)
        wrong += not right

    maps = {}
    for name, rel, conv in authored:
        x = read_image(root / rel, colorspace="data").pixels
        maps[name] = (x, conv)
        add(name, x, 8, conv, True)
    tmp = Path(tempfile.mkdtemp())
    for name, rel in heights:
        h = read_image(root / rel, colorspace="data").pixels[..., 0]
        enc = encode_normals(height_to_normals(h, strength=4.0, convention="opengl"))
        for ext in (".png", ".jpg"):
            path = tmp / f"{name}{ext}"
            write_image(path, enc, colorspace="data", bits=8)
            x = read_image(path, colorspace="data").pixels
            add(
                f"envtool bake-normals of {name} height, 8-bit {ext[1:].upper()}",
                x,
                8,
                "opengl",
                True,
            )
        grey = np.repeat(read_image(root / rel, colorspace="data").pixels[..., :1], 3, axis=2)
        add(f"{name} height map as RGB", grey, 8, "opengl", False)
    for name in ("ambientCG Chip005 NormalGL (1K JPEG)", "ambientCG Moss002 NormalGL"):
        x, conv = maps[name]
        short = name.split(" (")[0]
        flipped = x.copy()
        flipped[..., 1] = 1.0 - flipped[..., 1]
        add(f"{short}, green flipped", flipped, 8, "opengl", False)
        add(f"{short}, red and blue swapped", x[..., [2, 1, 0]], 8, "opengl", False)
        add(f"{short}, green and blue swapped", x[..., [0, 2, 1]], 8, "opengl", False)
        add(f"{short}, inverted (1 - c)", 1.0 - x, 8, "opengl", False)
        add(f"{short}, sRGB-decoded", srgb_to_linear(x).astype(np.float32), 8, "opengl", False)
    add(
        "ambientCG Chip005 NormalDX under the OpenGL default",
        maps["ambientCG Chip005 NormalDX"][0],
        8,
        "opengl",
        False,
    )
    ldr = ASSETS / "equirect_ldr"
    for rel in (
        "nasa_blue_marble_land_ocean_ice_cloud_2048.jpg",
        "eso0932a_milky_way_6000x3000.jpg",
    ):
        if (ldr / rel).exists():
            x = read_image(ldr / rel, colorspace="data").pixels[:1024, :1024, :3]
            add(f"colour texture: {rel.split('_')[0]} crop (1024²)", x, 8, "opengl", False)
    rng = np.random.default_rng(0)
    add("uniform RGB noise (512²)", rng.random((512, 512, 3), dtype=np.float32), 8, "opengl", False)
    now = datetime.datetime.now(datetime.timezone.utc)
    load = os.getloadavg()[0]
    head = [
        BEGIN,
        "",
        f"Regenerated by `benchmarks/bench_normal_rules.py` on {now:%Y-%m-%d %H:%M} UTC "
        f"(2-core Intel Xeon VM, 24 GiB, load {load:.1f}). *content*: fraction of texels whose "
        "blue is the largest channel (fails below 0.9, or when the means say otherwise); "
        "*length*: fraction of texels with |n| above 1 + 4 codes or below 0.2 (fails above 0.02); "
        "*z*: fraction with z below one code under 0 (fails above 0.001); *convention*: curl "
        "ratio expected / other (fails above 1.25; not judged when *content* fails). "
        "*Right*: the verdict is the expected one (authored and baked maps pass, broken ones fail).",
        "",
        "| map | expected | content | length | z | convention | default verdict | right |",
        "|---|---|---:|---:|---:|---:|---|---|",
    ]
    text = "\n".join(head + rows + ["", END])
    doc = HERE.parent / "docs" / "check.md"
    body = doc.read_text()
    if BEGIN in body:
        body = body[: body.index(BEGIN)] + text + body[body.index(END) + len(END) :]
    else:
        body = body.rstrip("\n") + "\n\n## Normal-map defaults\n\n" + text + "\n"
    doc.write_text(body)
    print(text)
    print(f"{wrong} wrong verdict(s)")


if __name__ == "__main__":
    main()
