"""KTX2 cube mip chains: written by envtool, read back by ktx-parse (npm) and by envtool."""

import base64
import json
import math
import shutil
import struct
import subprocess

import numpy as np
import pytest
from _paths import TESTS

from envtool.errors import InvalidInputError
from envtool.io import ktx2


def _chain(n=16, channels=3, seed=0):
    rng = np.random.default_rng(seed)
    levels = []
    while n >= 1:
        levels.append((rng.random((6, n, n, channels)) * 8 - 1).astype(np.float32))
        n //= 2
    return levels


def _ktx_parse(path):
    if shutil.which("node") is None:
        pytest.skip("node is not installed: cannot run ktx-parse")
    if not (TESTS / "node_modules" / "ktx-parse").is_dir():
        pytest.fail("tests/node_modules/ktx-parse is missing: run `npm ci --prefix tests`")
    out = subprocess.run(
        ["node", str(TESTS / "ktx_parse_read.cjs"), str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.mark.parametrize("float32", [False, True])
def test_ktx_parse_reads_what_envtool_writes(tmp_path, float32):
    levels = _chain()
    path = tmp_path / "sky.ktx2"
    ktx2.write_ktx2(path, levels, float32=float32)
    seen = _ktx_parse(path)
    assert seen["vkFormat"] == (109 if float32 else 97)
    assert seen["typeSize"] == (4 if float32 else 2)
    assert (seen["pixelWidth"], seen["pixelHeight"], seen["pixelDepth"]) == (16, 16, 0)
    assert (seen["layerCount"], seen["faceCount"], seen["supercompressionScheme"]) == (0, 6, 0)
    assert seen["keyValue"]["KTXorientation"].rstrip("\0") == "rd"
    assert seen["keyValue"]["KTXwriter"].startswith("envtool")
    (dfd,) = seen["dataFormatDescriptor"]
    assert (dfd["colorModel"], dfd["colorPrimaries"], dfd["transferFunction"]) == (1, 1, 1)
    assert dfd["bytesPlane"][0] == 4 * seen["typeSize"]
    assert [s["channelType"] & 0x0F for s in dfd["samples"]] == [0, 1, 2, 15]
    assert all(s["channelType"] & 0xC0 == 0xC0 for s in dfd["samples"])  # signed float
    dtype = "<f4" if float32 else "<f2"
    assert len(seen["levels"]) == len(levels)
    for level, got in zip(levels, seen["levels"], strict=True):
        pixels = np.frombuffer(base64.b64decode(got["data"]), dtype).reshape(level.shape[:3] + (4,))
        np.testing.assert_allclose(
            pixels[..., :3], level, rtol=1e-3 if not float32 else 0, atol=1e-3
        )
        np.testing.assert_array_equal(pixels[..., 3], 1)


def test_levels_are_stored_smallest_first_and_aligned(tmp_path):
    for float32, alignment in ((False, 8), (True, 16)):
        path = tmp_path / f"a{float32}.ktx2"
        ktx2.write_ktx2(path, _chain(8), float32=float32)
        header = ktx2.read_ktx2_header(path)
        offsets = [offset for offset, _ in header["levels"]]
        assert offsets == sorted(offsets, reverse=True)  # level 0 last in the file
        assert all(o % alignment == 0 for o in offsets)
        assert alignment == math.lcm(4 * (4 if float32 else 2), 4)
        assert header["levels"][0][0] + header["levels"][0][1] == path.stat().st_size


def test_round_trip_and_bytes_are_reproducible(tmp_path):
    levels = _chain(channels=4)
    a, b = tmp_path / "a.ktx2", tmp_path / "b.ktx2"
    ktx2.write_ktx2(a, levels, float32=True)
    ktx2.write_ktx2(b, levels, float32=True)
    assert a.read_bytes() == b.read_bytes()
    for got, want in zip(ktx2.read_ktx2(a), levels, strict=True):
        np.testing.assert_array_equal(got, want)


def test_half_clamps_a_sun_instead_of_storing_infinity(tmp_path):
    levels = [np.full((6, 2, 2, 3), 1e5, np.float32), np.full((6, 1, 1, 3), 2.0, np.float32)]
    ktx2.write_ktx2(tmp_path / "s.ktx2", levels)
    got = ktx2.read_ktx2(tmp_path / "s.ktx2")
    assert np.all(got[0][..., :3] == 65504) and np.all(got[1][..., :3] == 2)


def test_bad_files_get_one_line_errors(tmp_path):
    path = tmp_path / "a.ktx2"
    ktx2.write_ktx2(path, _chain(8))
    data = path.read_bytes()
    (tmp_path / "short.ktx2").write_bytes(data[:-10])
    with pytest.raises(InvalidInputError, match="truncated"):
        ktx2.read_ktx2(tmp_path / "short.ktx2")
    (tmp_path / "png.ktx2").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
    with pytest.raises(InvalidInputError, match="not a KTX 2.0 file"):
        ktx2.read_ktx2(tmp_path / "png.ktx2")
    flat = bytearray(data)
    struct.pack_into("<I", flat, 12 + 4 * 6, 1)  # faceCount 1
    (tmp_path / "flat.ktx2").write_bytes(bytes(flat))
    with pytest.raises(InvalidInputError, match="not a cube map") as info:
        ktx2.read_ktx2(tmp_path / "flat.ktx2")
    assert "\n" not in str(info.value)
    with pytest.raises(InvalidInputError, match="level 1"):
        ktx2.write_ktx2(tmp_path / "bad.ktx2", [np.zeros((6, 8, 8, 3)), np.zeros((6, 2, 2, 3))])
    assert not (tmp_path / "bad.ktx2").exists()
