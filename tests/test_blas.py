"""The command-line tool runs numpy's BLAS on one thread unless told otherwise (envtool._blas)."""

import os
import subprocess
import sys

import pytest

#: runs ``setup``, then prints OPENBLAS_NUM_THREADS and how many threads numpy's
#: bundled OpenBLAS runs ("unknown" where its library or symbol is not found)
_PROBE = """
import ctypes, glob, os, sys
{setup}
import numpy
found = glob.glob(os.path.join(os.path.dirname(numpy.__file__), "..", "numpy.libs", "*openblas*"))
count = getattr(ctypes.CDLL(found[0]), "scipy_openblas_get_num_threads64_", None) if found else None
print(os.environ.get("OPENBLAS_NUM_THREADS"), count() if count else "unknown")
"""

_CLI = """
from click.testing import CliRunner
from envtool.cli.main import cli
assert "numpy" not in sys.modules
CliRunner().invoke(cli, [{command!r}, "--help"])
"""

_API = """
import envtool
envtool.convert, envtool.check  # imports numpy
"""


#: what OpenBLAS and MKL read, in this order (an earlier test may have set one here:
#: distributed sets OMP_NUM_THREADS in the environment of the process that starts it)
_THREAD_VARIABLES = (
    "OPENBLAS_NUM_THREADS",
    "GOTO_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
)


def _cores() -> int:
    # what OpenBLAS counts on Linux: the cores this process may run on
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return os.cpu_count() or 1


def _probe(setup: str, given: str | None) -> tuple[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in _THREAD_VARIABLES}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    out = subprocess.run(
        [sys.executable, "-c", _PROBE.format(setup=setup)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    variable, threads = out.stdout.split()
    return variable, threads


@pytest.mark.parametrize("command", ["convert", "check", "preview"])
@pytest.mark.parametrize("given, expected", [(None, "1"), ("2", "2")])
def test_commands_run_one_blas_thread_unless_told(command, given, expected):
    variable, threads = _probe(_CLI.format(command=command), given)
    assert variable == expected
    if threads != "unknown":  # set before numpy loaded OpenBLAS
        assert int(threads) == min(int(expected), _cores())


def test_the_python_api_keeps_its_own_blas_threads():
    variable, threads = _probe(_API, None)
    assert variable == "None"
    if threads != "unknown" and _cores() > 1:  # OpenBLAS's own default: more than one
        assert int(threads) > 1
