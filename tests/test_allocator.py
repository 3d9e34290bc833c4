"""envtool._allocator: freed memory is reused instead of faulted in again (glibc only)."""

import ctypes
import os
import subprocess
import sys
import textwrap

import pytest
from _paths import ROOT

GLIBC = sys.platform.startswith("linux") and hasattr(ctypes.CDLL(None), "gnu_get_libc_version")

# Two 4 MiB blocks allocated, touched and freed, 20 times: glibc's default
# thresholds give the 8 MiB free at the top of the heap back each time, and
# the next round faults every page in again.
ROUNDS = textwrap.dedent(
    """
    import ctypes, resource, sys
    from envtool._allocator import keep_freed_memory

    applied = keep_freed_memory() if sys.argv[1] == "keep" else None
    libc = ctypes.CDLL(None)
    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = (ctypes.c_size_t,)
    libc.free.argtypes = (ctypes.c_void_p,)
    size = 4 << 20

    def one_round():
        a, b = libc.malloc(size), libc.malloc(size)
        ctypes.memset(a, 1, size)
        ctypes.memset(b, 1, size)
        libc.free(b)
        libc.free(a)

    one_round()
    one_round()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(20):
        one_round()
    print(applied, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
    """
)


def _python(code: str, *args: str, **env: str) -> list[str]:
    # a fresh interpreter without the caller's allocator settings, plus ``env``
    environment = {
        k: v for k, v in os.environ.items() if not k.startswith(("MALLOC_", "GLIBC_TUNABLES"))
    }
    environment.update(env, PYTHONPATH=str(ROOT))
    run = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=environment
    )
    assert run.returncode == 0, run.stderr
    return run.stdout.split()


def _faults(mode: str, **env) -> tuple[str, int]:
    applied, faults = _python(ROUNDS, mode, **env)
    return applied, int(faults)


@pytest.mark.skipif(not GLIBC, reason="the settings are glibc's; other C libraries are left alone")
def test_freed_blocks_are_reused_without_page_faults():
    applied, kept = _faults("keep")
    assert applied == "True"
    pages = 20 * 2 * (4 << 20) // 4096  # what 20 rounds touch
    assert kept < pages // 20
    _, default = _faults("default")
    if default < pages // 2:
        pytest.skip("this glibc keeps the blocks by default: nothing to compare")
    assert kept < default // 20


@pytest.mark.skipif(not GLIBC, reason="the settings are glibc's")
def test_a_users_malloc_setting_wins():
    applied, _ = _faults("keep", MALLOC_TRIM_THRESHOLD_="131072")
    assert applied == "False"
    applied, _ = _faults("keep", GLIBC_TUNABLES="glibc.malloc.trim_threshold=131072")
    assert applied == "False"


def test_the_cli_applies_it_and_the_api_does_not():
    probe = textwrap.dedent(
        """
        import envtool, envtool._allocator as a
        envtool.convert  # the API, lazily: no allocator change
        before = a._applied
        from click.testing import CliRunner
        from envtool.cli.main import cli
        CliRunner().invoke(cli, ["check", "--help"])
        print(before, a._applied)
        """
    )
    assert _python(probe) == ["None", str(GLIBC)]
