"""Cube-map files: folders, {face} templates, layout images; atomic six-face writes."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS_ROOT

from envtool.core.conventions import FACE_TOKENS
from envtool.core.cube.layouts import LAYOUTS, pack_layout
from envtool.errors import ImageIOError, InvalidInputError, ParameterError
from envtool.io import cubes
from envtool.io.cubes import face_spec_paths, read_cube, write_cube
from envtool.io.images import read_image, write_image

ASSETS = _ASSETS_ROOT
RNG = np.random.default_rng(11)


def random_cube(n=8, c=3) -> np.ndarray:
    return RNG.random((6, n, n, c)).astype(np.float32) * 4.0


def test_face_spec_paths():
    assert face_spec_paths("out/{face}.exr") == [f"out/{t}.exr" for t in FACE_TOKENS]
    assert face_spec_paths("out/sky.exr") == [f"out/sky_{t}.exr" for t in FACE_TOKENS]
    assert face_spec_paths("a_{face}_b.png")[3] == "a_ny_b.png"


def test_faces_round_trip_float_exact(tmp_path):
    cube = random_cube()
    written = write_cube(tmp_path / "{face}.exr", cube, float_type="float")
    assert written == [str(tmp_path / f"{t}.exr") for t in FACE_TOKENS]
    for spec in (tmp_path, str(tmp_path / "{face}.exr")):
        back = read_cube(spec)
        np.testing.assert_array_equal(back.faces, cube)
        assert back.layout == "faces" and back.is_float and back.bits == 32
        assert back.paths == tuple(written) and back.size == 8


def test_without_face_token_suffix_goes_before_extension(tmp_path):
    written = write_cube(tmp_path / "sky.exr", random_cube(4))
    assert [Path(p).name for p in written] == [f"sky_{t}.exr" for t in FACE_TOKENS]
    assert read_cube(str(tmp_path / "sky_{face}.exr")).faces.shape == (6, 4, 4, 3)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_layout_round_trip_and_detection(tmp_path, layout):
    cube = random_cube(6, 4)  # RGBA: empty cells get alpha 0
    path = tmp_path / f"cube_{layout}.exr"
    assert write_cube(path, cube, layout=layout, float_type="float", alpha_channel=3) == [str(path)]
    stored = read_image(path).pixels
    np.testing.assert_array_equal(stored, pack_layout(cube, layout))
    back = read_cube(path)  # layout from the aspect ratio
    assert back.layout == layout and back.alpha_channel == 3
    np.testing.assert_array_equal(back.faces, cube)
    np.testing.assert_array_equal(read_cube(path, layout=layout).faces, cube)


def test_posx_and_png_names_and_srgb_metadata(tmp_path):
    cube = random_cube(4).clip(0, 1)
    names = ("posx", "negx", "posy", "negy", "posz", "negz")
    for f, name in enumerate(names):
        write_image(tmp_path / f"{name}.png", cube[f])
    (tmp_path / "notes.txt").write_text("not a face")
    back = read_cube(tmp_path)
    assert back.bits == 8 and not back.is_float and back.colorspace == "srgb"
    assert [Path(p).stem for p in back.paths] == list(names)
    np.testing.assert_allclose(back.faces, cube, atol=0.01)  # 8-bit sRGB quantisation
    tmpl = read_cube(str(tmp_path / "{face}.png"))  # template falls back to posx names
    np.testing.assert_array_equal(tmpl.faces, back.faces)


@pytest.mark.shared_assets
def test_real_cube_folder():
    folder = ASSETS / "cubemaps" / "citrus_orchard_puresky_512"
    if not folder.exists():
        pytest.skip(f"test asset {folder} is missing")
    cube = read_cube(folder)
    assert cube.faces.shape == (6, 512, 512, 3) and cube.faces.dtype == np.float32
    # the sky face is the brightest, the ground the darkest
    means = cube.faces.mean(axis=(1, 2, 3))
    assert means.argmax() == FACE_TOKENS.index("py")


# ------------------------------------------------------------------ errors


def test_missing_faces_are_named(tmp_path):
    for t in ("px", "nx", "py", "pz"):
        write_image(tmp_path / f"{t}.exr", np.ones((4, 4, 3), np.float32))
    with pytest.raises(
        InvalidInputError, match=r"lacks face\(s\) -Y \(ny.exr\), -Z \(nz.exr\)"
    ) as info:
        read_cube(tmp_path)
    assert info.value.path == str(tmp_path)
    with pytest.raises(InvalidInputError, match=r"ny\.exr.*nz\.exr"):
        read_cube(str(tmp_path / "{face}.exr"))


def test_two_cubes_in_one_folder(tmp_path):
    write_cube(tmp_path / "{face}.exr", random_cube(4))
    write_image(tmp_path / "posx.exr", np.ones((4, 4, 3), np.float32))
    assert read_cube(tmp_path).paths[0].endswith("px.exr")  # one stray posx is no second cube
    for t in ("negx", "posy", "negy", "posz", "negz"):
        write_image(tmp_path / f"{t}.exr", np.ones((4, 4, 3), np.float32))
    with pytest.raises(InvalidInputError, match=r"holds 2 cubes \(px.exr ..., posx.exr ...\)"):
        read_cube(tmp_path)


def test_faces_of_different_sizes_or_channels(tmp_path):
    write_cube(tmp_path / "{face}.exr", random_cube(4))
    write_image(tmp_path / "pz.exr", np.ones((8, 8, 3), np.float32))
    with pytest.raises(InvalidInputError, match="pz face is 8x8, but px.exr is 4x4") as info:
        read_cube(tmp_path)
    assert info.value.path.endswith("pz.exr")
    write_image(tmp_path / "pz.exr", np.ones((4, 4, 4), np.float32), alpha_channel=3)
    with pytest.raises(InvalidInputError, match="4 channels, but px.exr is 3 channels"):
        read_cube(tmp_path)


def test_non_square_face(tmp_path):
    write_cube(tmp_path / "{face}.exr", random_cube(4))
    write_image(tmp_path / "ny.exr", np.ones((4, 6, 3), np.float32))
    with pytest.raises(InvalidInputError, match="must be square; this ny face is 6x4"):
        read_cube(tmp_path)


def test_aspect_matching_no_layout(tmp_path):
    path = tmp_path / "pano.exr"
    write_image(path, np.ones((16, 32, 3), np.float32))
    with pytest.raises(InvalidInputError, match="32x16.*matches no cube layout") as info:
        read_cube(path)
    assert info.value.path == str(path)
    with pytest.raises(InvalidInputError, match="hcross image must be 4:3") as info:
        read_cube(path, layout="hcross")
    assert info.value.path == str(path)


def test_corrupt_face_file_is_named(tmp_path):
    write_cube(tmp_path / "{face}.png", random_cube(4).clip(0, 1))
    (tmp_path / "nz.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    with pytest.raises(ImageIOError) as info:
        read_cube(tmp_path)
    assert info.value.path.endswith("nz.png")


def test_layout_option_errors(tmp_path):
    with pytest.raises(ParameterError, match="unknown cube layout 'dice'"):
        read_cube(tmp_path, layout="dice")
    with pytest.raises(ParameterError, match="single image"):
        read_cube(tmp_path, layout="hcross")
    path = tmp_path / "x.exr"
    write_image(path, np.ones((12, 16, 3), np.float32))
    with pytest.raises(InvalidInputError, match="six face files"):
        read_cube(path, layout="faces")
    with pytest.raises(ParameterError):
        write_cube(tmp_path / "y.exr", random_cube(4), layout="dice")
    with pytest.raises(InvalidInputError, match=r"\(6, N, N, C\)"):
        write_cube(tmp_path / "y.exr", np.ones((6, 4, 5, 3)))


def test_failed_write_leaves_no_partial_set(tmp_path, monkeypatch):
    calls = []
    real = cubes.images.write_image

    def flaky(path, pixels, **kw):
        calls.append(path)
        if len(calls) == 4:
            raise ImageIOError("disk full", path=str(path))
        real(path, pixels, **kw)

    monkeypatch.setattr(cubes.images, "write_image", flaky)
    with pytest.raises(ImageIOError, match="disk full"):
        write_cube(tmp_path / "{face}.exr", random_cube(4))
    assert 4 <= len(calls) <= 6  # faces are written on threads: the others may run too
    assert sorted(os.listdir(tmp_path)) == []  # the three written are gone, no temporaries


def test_failed_rewrite_keeps_the_previous_faces(tmp_path, monkeypatch):
    old = random_cube(4)
    write_cube(tmp_path / "{face}.exr", old, float_type="float")
    before = {name: (tmp_path / name).read_bytes() for name in os.listdir(tmp_path)}
    calls = []
    real = cubes.images.write_image

    def flaky(path, pixels, **kw):
        calls.append(path)
        if len(calls) == 5:
            raise ImageIOError("disk full", path=str(path))
        real(path, pixels, **kw)

    monkeypatch.setattr(cubes.images, "write_image", flaky)
    with pytest.raises(ImageIOError, match="disk full"):
        write_cube(tmp_path / "{face}.exr", random_cube(4) + 1, float_type="float")
    after = {name: (tmp_path / name).read_bytes() for name in os.listdir(tmp_path)}
    assert after == before  # all six old faces, byte for byte, and no temporaries


def test_missing_folder_is_created_and_a_file_in_the_way_refused(tmp_path):
    paths = write_cube(tmp_path / "new" / "deeper" / "{face}.exr", random_cube(4))
    assert sorted(os.listdir(tmp_path / "new" / "deeper")) == sorted(
        os.path.basename(p) for p in paths
    )
    (tmp_path / "file").write_text("x")
    with pytest.raises(ImageIOError, match="not a folder"):
        write_cube(tmp_path / "file" / "{face}.exr", random_cube(4))


def test_writes_are_deterministic(tmp_path):
    cube = random_cube(8)
    a = write_cube(tmp_path / "a_{face}.exr", cube)
    b = write_cube(tmp_path / "b_{face}.exr", cube)
    for x, y in zip(a, b, strict=True):
        assert Path(x).read_bytes() == Path(y).read_bytes()


def test_face_writer_takes_the_faces_in_any_order_from_any_thread(tmp_path):
    import threading

    cube = random_cube(8)
    expected = write_cube(tmp_path / "a_{face}.exr", cube)
    started = []
    with cubes.face_writer(
        tmp_path / "b_{face}.exr", threads=2, start_after=lambda: started.append(1)
    ) as writer:
        handing = [
            threading.Thread(target=writer.write, args=(f, cube[f])) for f in (3, 0, 5, 1, 4, 2)
        ]
        for thread in handing:
            thread.start()
        for thread in handing:
            thread.join()
        assert not list(tmp_path.glob("b_*"))  # renamed into place only when the block ends
    assert len(started) == 6  # before every face
    assert writer.paths == face_spec_paths(tmp_path / "b_{face}.exr")
    for a, b in zip(expected, writer.paths, strict=True):
        assert Path(a).read_bytes() == Path(b).read_bytes()


def test_face_writer_missing_a_face_or_given_one_twice_writes_nothing(tmp_path):
    cube = random_cube(4)
    with pytest.raises(ParameterError, match="no pixels were handed over for .*nz.exr"):
        with cubes.face_writer(tmp_path / "{face}.exr") as writer:
            for face in range(5):
                writer.write(face, cube[face])
    assert os.listdir(tmp_path) == []
    with pytest.raises(ParameterError, match="handed over twice"):
        with cubes.face_writer(tmp_path / "{face}.exr") as writer:
            writer.write(0, cube[0])
            writer.write(0, cube[0])
    assert os.listdir(tmp_path) == []


def test_face_writer_interrupted_keeps_the_previous_faces(tmp_path):
    write_cube(tmp_path / "{face}.exr", random_cube(4), float_type="float")
    before = {name: (tmp_path / name).read_bytes() for name in os.listdir(tmp_path)}
    cube = random_cube(4) + 1
    with pytest.raises(KeyboardInterrupt):
        with cubes.face_writer(tmp_path / "{face}.exr", float_type="float") as writer:
            for face in range(3):
                writer.write(face, cube[face])
            raise KeyboardInterrupt
    after = {name: (tmp_path / name).read_bytes() for name in os.listdir(tmp_path)}
    assert after == before  # the old six, byte for byte, and no temporaries
