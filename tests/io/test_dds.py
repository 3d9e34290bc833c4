"""DDS cube mip chains with the DX10 header: read back by envtool and by NVIDIA's nvddsinfo."""

import shutil
import subprocess

import numpy as np
import pytest

from envtool.errors import InvalidInputError
from envtool.io import dds


def _chain(n=8, seed=1):
    rng = np.random.default_rng(seed)
    return [(rng.random((6, m, m, 4)) * 4).astype(np.float32) for m in (n, n // 2, n // 4, n // 8)]


@pytest.mark.parametrize("float32", [False, True])
def test_round_trip_face_major(tmp_path, float32):
    levels = _chain()
    path = tmp_path / "sky.dds"
    dds.write_dds(path, levels, float32=float32)
    header = dds.read_dds_header(path)
    assert header["dxgi_format"] == (2 if float32 else 10)
    assert (header["size"], header["level_count"], header["caps2"]) == (8, 4, 0xFE00)
    for got, want in zip(dds.read_dds(path), levels, strict=True):
        np.testing.assert_allclose(got, want, rtol=0 if float32 else 1e-3)
    # face-major: the bytes after the headers start with +X level 0, then +X level 1
    data = path.read_bytes()[148:]
    size = 4 if float32 else 2
    first = np.frombuffer(data[: 8 * 8 * 4 * size], "<f4" if float32 else "<f2").reshape(8, 8, 4)
    np.testing.assert_allclose(first, levels[0][0], rtol=1e-3)
    second = np.frombuffer(
        data[8 * 8 * 4 * size :][: 4 * 4 * 4 * size], "<f4" if float32 else "<f2"
    )
    np.testing.assert_allclose(second.reshape(4, 4, 4), levels[1][0], rtol=1e-3)


def test_nvddsinfo_reads_a_dx10_cube(tmp_path):
    tool = shutil.which("nvddsinfo")
    if tool is None:
        pytest.skip("nvddsinfo (Debian libnvtt-bin) is not installed")
    path = tmp_path / "sky.dds"
    dds.write_dds(path, _chain(), float32=False)
    out = subprocess.run([tool, str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert "DDSCAPS2_CUBEMAP_ALL_FACES" in text and "DDSCAPS_MIPMAP" in text
    assert "DXGI Format: 10" in text and "Mipmap count: 4" in text
    assert "Width: 8" in text and "Misc flag: 4" in text


def test_bad_files_get_one_line_errors(tmp_path):
    path = tmp_path / "a.dds"
    dds.write_dds(path, _chain())
    data = path.read_bytes()
    (tmp_path / "short.dds").write_bytes(data[:-4])
    with pytest.raises(InvalidInputError, match="truncated"):
        dds.read_dds(tmp_path / "short.dds")
    legacy = bytearray(data)
    legacy[84:88] = b"DXT1"
    (tmp_path / "legacy.dds").write_bytes(bytes(legacy))
    with pytest.raises(InvalidInputError, match="DX10"):
        dds.read_dds(tmp_path / "legacy.dds")
    (tmp_path / "x.dds").write_bytes(b"nope")
    with pytest.raises(InvalidInputError, match="not a DDS"):
        dds.read_dds(tmp_path / "x.dds")
