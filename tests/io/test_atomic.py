"""Atomic writes: nothing partial, nothing left behind, never onto an input."""

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from envtool.errors import ParameterError
from envtool.io import atomic


def test_a_failed_block_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic.atomic_path(target) as tmp:
        with open(tmp, "w") as f:
            f.write("half")
        raise RuntimeError("writer failed")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["out.txt"]
    assert not atomic._LIVE


def test_a_250_byte_name_is_writable(tmp_path):
    target = tmp_path / ("n" * 246 + ".exr")
    assert len(target.name) == 250
    with atomic.atomic_path(target) as tmp:
        assert len(os.path.basename(tmp).encode()) <= 255
        with open(tmp, "wb") as f:
            f.write(b"x")
    assert target.read_bytes() == b"x"


def test_outputs_onto_inputs_are_refused_links_included(tmp_path):
    src = tmp_path / "in.png"
    src.write_bytes(b"data")
    link = tmp_path / "link.png"
    link.symlink_to(src)
    hard = tmp_path / "hard.png"
    os.link(src, hard)
    for out in (src, link, hard, tmp_path / "." / "in.png"):
        with pytest.raises(ParameterError, match="destroy the input"):
            atomic.refuse_overwriting_inputs([out], [src])
    atomic.refuse_overwriting_inputs([tmp_path / "other.png"], [src])
    assert src.read_bytes() == b"data"


def test_sigterm_during_a_write_removes_the_temporary_file(tmp_path):
    code = textwrap.dedent(
        f"""
        import sys, time
        from envtool.io import atomic
        atomic.install_signal_cleanup()
        with atomic.atomic_path({str(tmp_path / "out.bin")!r}) as tmp:
            open(tmp, "wb").write(b"partial")
            print("ready", flush=True)
            time.sleep(30)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    assert any(n.startswith(".out.tmp-") for n in os.listdir(tmp_path))
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == -signal.SIGTERM
    assert os.listdir(tmp_path) == []
