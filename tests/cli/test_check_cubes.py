"""``envtool check`` finds every cube ``convert`` writes and judges real assets right (issue 11).

The acceptance folder of issue 11 is built here from generated data (and from
the real assets where they exist): cubes under every naming, a cross, an 8-bit
cube named posx..negz, OpenGL normal maps; then each broken copy alone.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from _make import normal_map, smooth_cube, smooth_latlong
from _paths import ASSETS
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.core.conventions import FACE_NAMINGS
from envtool.io.cube_faces import find_face_sets
from envtool.io.cubes import read_cube, write_cube
from envtool.io.images import read_image, write_image

N = 64  # the smallest face size the seam check judges


def run(*args):
    return CliRunner().invoke(cli, [*map(str, args)])


def check_json(*args):
    result = run("check", "--json", *args)
    return result, json.loads(result.stdout)


@pytest.fixture(scope="module")
def panorama(tmp_path_factory):
    path = tmp_path_factory.mktemp("pano") / "studio.exr"
    write_image(path, smooth_latlong(N))
    return path


# ------------------------------------------------------------------ discovery


def test_every_naming_with_and_without_a_prefix_is_one_cube(tmp_path):
    cube = smooth_cube(8)
    expected = {}
    for naming, tokens in FACE_NAMINGS.items():
        for prefix, suffix in (("", ""), ("sky_", ""), ("sky-", "_1k"), ("", ".sky")):
            folder = tmp_path / f"{naming.replace('+', 'plus')}{prefix}{suffix}"
            folder.mkdir()
            for f, token in enumerate(tokens):
                write_image(folder / f"{prefix}{token}{suffix}.exr", cube[f])
            sets, used = find_face_sets(folder)
            assert len(sets) == 1 and sets[0].complete and len(used) == 6, (naming, prefix)
            assert sets[0].naming == naming
            # read back in face order: the naming implies the orientation of the table
            np.testing.assert_allclose(read_cube(sets[0].template).faces, cube, atol=2e-3)
            expected[folder.name] = sets[0]
    assert len(expected) == 4 * len(FACE_NAMINGS)


def test_capitals_and_several_cubes_in_one_folder(tmp_path):
    cube = smooth_cube(8)
    for f, token in enumerate(FACE_NAMINGS["posx"]):
        write_image(tmp_path / f"Sky_{token.upper()}.png", cube[f] / cube.max())
        write_image(tmp_path / f"venice_{FACE_NAMINGS['px'][f]}.exr", cube[f])
    write_image(tmp_path / "venice_preview.png", np.zeros((4, 4, 3), np.float32))
    sets, used = find_face_sets(tmp_path)
    assert [Path(s.template).name for s in sets] == ["Sky_{face}.png", "venice_{face}.exr"]
    assert "venice_preview.png" not in used
    assert read_cube(sets[0].template).faces.shape == (6, 8, 8, 3)


def test_word_files_short_of_six_are_no_cube(tmp_path):
    for name in ("wall_top.png", "wall_bottom.png", "wall_left.png", "wall_right.png", "px.png"):
        write_image(tmp_path / name, np.zeros((4, 4, 3), np.float32))  # unrelated textures
    assert find_face_sets(tmp_path) == ([], set())
    for name in ("nx.png", "py.png", "ny.png"):  # four of an unambiguous naming: a broken cube
        write_image(tmp_path / name, np.zeros((4, 4, 3), np.float32))
    (face_set,), used = find_face_sets(tmp_path)
    assert face_set.naming == "px" and face_set.missing == (4, 5) and len(used) == 4


CONVERT_OUTPUTS = [
    ("faces_bare/{face}.exr", []),
    ("faces_prefix/sky_{face}.png", []),
    ("faces_implicit/sky.exr", []),  # convert adds _{face}
    ("faces_suffix/{face}_studio.hdr", []),
    ("faces_tif/studio-{face}.tif", ["--bits", "16"]),
    ("layouts/hcross.exr", ["--to", "hcross"]),
    ("layouts/vcross.png", ["--to", "vcross"]),
    ("layouts/hstrip.exr", ["--to", "hstrip"]),
    ("layouts/vstrip.jpg", ["--to", "vstrip"]),
]


def test_everything_convert_writes_is_found_as_a_cube(tmp_path, panorama, monkeypatch):
    monkeypatch.chdir(tmp_path)
    root = Path("out")
    for output, extra in CONVERT_OUTPUTS:
        (root / output).parent.mkdir(parents=True, exist_ok=True)
        result = run("convert", panorama, "-o", root / output, "--size", N, *extra)
        assert result.exit_code == 0, (output, result.output)
    # a batch template: two inputs, two cubes in one folder
    second = tmp_path / "garden.exr"
    write_image(second, smooth_latlong(N)[:, ::-1].copy())
    (root / "batch").mkdir()
    result = run(
        "convert", panorama, second, "-o", root / "batch" / "{stem}_{face}.exr", "--size", N
    )
    assert result.exit_code == 0, result.output
    result, doc = check_json(root)
    assert result.exit_code == 0, result.output
    kinds = {a["path"]: (a["kind"], a["status"]) for a in doc["assets"]}
    assert kinds == {
        "out/batch/garden_{face}.exr": ("cube", "passed"),
        "out/batch/studio_{face}.exr": ("cube", "passed"),
        "out/faces_bare": ("cube", "passed"),
        "out/faces_implicit/sky_{face}.exr": ("cube", "passed"),
        "out/faces_prefix/sky_{face}.png": ("cube", "passed"),
        "out/faces_suffix/{face}_studio.hdr": ("cube", "passed"),
        "out/faces_tif/studio-{face}.tif": ("cube", "passed"),
        "out/layouts/hcross.exr": ("cube", "passed"),
        "out/layouts/hstrip.exr": ("cube", "passed"),
        "out/layouts/vcross.png": ("cube", "passed"),
        "out/layouts/vstrip.jpg": ("cube", "passed"),
    }


def test_a_face_missing_or_of_another_size_fails_naming_it(tmp_path):
    (tmp_path / "a").mkdir()
    write_cube(tmp_path / "a" / "sky_{face}.exr", smooth_cube(N))
    (tmp_path / "a" / "sky_ny.exr").unlink()
    result, doc = check_json(tmp_path / "a")
    assert result.exit_code == 1
    (asset,) = doc["assets"]
    assert asset["kind"] == "cube" and asset["status"] == "failed"
    assert "lacks face(s) -Y (sky_ny.exr)" in asset["rules"][0]["message"]
    (tmp_path / "b").mkdir()
    write_cube(tmp_path / "b" / "{face}.exr", smooth_cube(N))
    write_image(tmp_path / "b" / "pz.exr", smooth_cube(2 * N)[4])
    result, doc = check_json(tmp_path / "b")
    assert result.exit_code == 1
    (asset,) = doc["assets"]
    assert asset["status"] == "failed" and asset["rules"][0]["rule"] == "cube.faces_square"
    assert "+Z 128x128" in asset["rules"][0]["message"]


# ------------------------------------------------------------ issue 11's folder


def _real_cube_as_posx(dest: Path) -> bool:
    source = ASSETS / "cubemaps" / "citrus_orchard_puresky_512"
    if not source.exists():
        return False
    dest.mkdir()
    for token, word in zip(FACE_NAMINGS["px"], FACE_NAMINGS["posx"], strict=True):
        shutil.copyfile(source / f"{token}.png", dest / f"{word}.png")
    return True


def _gl_maps(dest: Path) -> list[Path]:
    found = sorted((ASSETS / "height_normal").glob("*/*NormalGL*"))
    for path in found:
        shutil.copyfile(path, dest / path.name)
    return found


@pytest.fixture
def acceptance(tmp_path, panorama, monkeypatch):
    monkeypatch.chdir(tmp_path)
    root = Path("assets")
    root.mkdir()
    for naming in FACE_NAMINGS:
        # convert writes px..nz; a renamed copy under each naming is what other tools write
        out = root / f"sky_{naming.replace('+', 'plus')}"
        out.mkdir()
        assert run("convert", panorama, "-o", out / "tmp_{face}.exr", "--size", N).exit_code == 0
        for token, name in zip(FACE_NAMINGS["px"], FACE_NAMINGS[naming], strict=True):
            (out / f"tmp_{token}.exr").rename(out / f"studio_{name}.exr")
    assert (
        run("convert", panorama, "-o", root / "cross.png", "--size", N, "--to", "hcross").exit_code
        == 0
    )
    write_image(root / "rock_normal.png", normal_map("opengl", n=128), colorspace="data")
    real = _real_cube_as_posx(root / "citrus")
    maps = _gl_maps(root)
    return root, real, maps


def test_issue_11_folder_passes_and_each_broken_copy_fails(acceptance, tmp_path):
    root, real, maps = acceptance
    result, doc = check_json(root)
    assert result.exit_code == 0, result.output
    cubes = [a for a in doc["assets"] if a["kind"] == "cube"]
    assert len(cubes) == len(FACE_NAMINGS) + 1 + real
    assert all(a["status"] == "passed" for a in doc["assets"])
    normals = [a for a in doc["assets"] if a["kind"] == "normal"]
    assert len(normals) == 1 + len(maps)

    broken = tmp_path / "broken"
    broken.mkdir()
    # a rotated face in a prefix_{face} cube
    cube = read_cube(root / "sky_px" / "studio_{face}.exr").faces
    rotated = cube.copy()
    rotated[4] = np.rot90(rotated[4])
    write_cube(broken / "rot_{face}.exr", rotated)
    result = run("check", broken / "rot_{face}.exr")
    assert result.exit_code == 1 and "likely +Z rotated 90° counter-clockwise" in result.stderr
    # swapped faces in a posx cube
    swapped = broken / "swapped"
    swapped.mkdir()
    for f, word in enumerate(FACE_NAMINGS["posx"]):
        write_image(swapped / f"{word}.exr", cube[{0: 4, 4: 0}.get(f, f)])
    result = run("check", swapped)
    assert result.exit_code == 1 and "swapped with" in result.stderr
    assert "+X swapped with +Z" in result.stderr
    # normal maps: flipped green, channels swapped, DirectX under the OpenGL default
    enc = read_image(root / "rock_normal.png", colorspace="data").pixels
    flipped = enc.copy()
    flipped[..., 1] = 1 - flipped[..., 1]
    cases = {
        "rock_flipped_normal.png": (flipped, "normal.convention", "looks directx"),
        "rock_swapped_normal.png": (enc[..., [2, 1, 0]], "normal.content", "red and blue swapped"),
        "rock_NormalDX.png": (
            normal_map("directx", n=128).astype(np.float32),
            "normal.convention",
            "looks directx",
        ),
    }
    for name, (pixels, rule, needle) in cases.items():
        write_image(broken / name, pixels, colorspace="data")
        result, doc = check_json(broken / name)
        assert result.exit_code == 1, name
        (asset,) = doc["assets"]
        assert asset["kind"] == "normal" and asset["status"] == "failed"
        failed = {r["rule"]: r["message"] for r in asset["rules"] if not r["passed"]}
        assert rule in failed and needle in failed[rule], (name, failed)


@pytest.mark.shared_assets
def test_real_directx_map_fails_under_the_opengl_default(tmp_path):
    found = sorted((ASSETS / "height_normal").glob("*/*NormalDX*"))
    if not found:
        pytest.skip("the ambientCG NormalDX maps are missing")
    result, doc = check_json(found[0])
    assert result.exit_code == 1
    failed = {r["rule"] for r in doc["assets"][0]["rules"] if not r["passed"]}
    assert failed == {"normal.convention"}
    assert run("check", found[0], "--normal-convention", "directx").exit_code == 0


def test_convert_warns_when_its_input_cube_fails_the_seam_check(tmp_path):
    cube = smooth_cube(N)
    write_cube(tmp_path / "good_{face}.exr", cube)
    cube[4] = np.rot90(cube[4])
    write_cube(tmp_path / "bad_{face}.exr", cube)
    good = run("convert", tmp_path / "good_{face}.exr", "-o", tmp_path / "good.exr")
    assert good.exit_code == 0 and "input cube" not in good.stderr
    bad = run("convert", tmp_path / "bad_{face}.exr", "-o", tmp_path / "bad.exr", "--json")
    assert bad.exit_code == 0  # a warning: the conversion itself is right
    line = next(x for x in bad.stderr.splitlines() if "input cube" in x)
    assert "fails its seam check" in line and "likely +Z rotated 90° counter-clockwise" in line
    assert json.loads(bad.stdout)["results"][0]["input_seam_check"].endswith("counter-clockwise")


def test_cube_codes_decode_as_the_reader_does(tmp_path):
    from envtool.io.cubes import read_cube
    from envtool.pipelines.check_assets import _read_cube_linear

    cube = smooth_cube(16)
    write_cube(tmp_path / "a_{face}.png", cube / cube.max(), bits=16)
    write_cube(tmp_path / "b_{face}.png", cube / cube.max(), bits=8)
    for name in ("a_{face}.png", "b_{face}.png"):
        fast = _read_cube_linear(str(tmp_path / name), colorspace="auto", layout=None)
        ref = read_cube(tmp_path / name, colorspace="auto")
        np.testing.assert_array_equal(fast.faces, ref.faces)


@pytest.mark.parametrize("ext", [".ktx2", ".dds"])
def test_ktx2_and_dds_cubes(tmp_path, ext):
    import importlib
    import importlib.util

    name = {".ktx2": "envtool.io.ktx2", ".dds": "envtool.io.dds"}[ext]
    if importlib.util.find_spec(name) is None:
        (tmp_path / f"sky{ext}").write_bytes(b"\0" * 16)
        result, doc = check_json(tmp_path / f"sky{ext}")
        assert result.exit_code == 0
        assert "no reader for it" in doc["assets"][0]["message"]
        pytest.skip(f"{name} is not in this tree: the container is skipped with the reason")
    writer = getattr(importlib.import_module(name), f"write_{ext[1:]}")
    cube = smooth_cube(N)
    rgba = np.concatenate([cube, np.ones(cube.shape[:3] + (1,), np.float32)], -1)
    writer(tmp_path / f"sky{ext}", [rgba, rgba[:, ::2, ::2]])
    broken = rgba.copy()
    broken[4] = np.rot90(broken[4])
    writer(tmp_path / f"rot{ext}", [broken])
    result, doc = check_json(tmp_path)
    status = {Path(a["path"]).name: (a["kind"], a["status"]) for a in doc["assets"]}
    assert status == {f"sky{ext}": ("cube", "passed"), f"rot{ext}": ("cube", "failed")}
    assert result.exit_code == 1 and "likely +Z rotated 90° counter-clockwise" in result.stderr
