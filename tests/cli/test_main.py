"""The command group: every error is one line on stderr with the documented exit code."""

import subprocess
import sys

import pytest
from click.testing import CliRunner

from envtool.cli.main import cli


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["convert", "--size", "abc", "in.hdr", "-o", "x.exr"], "'--size': 'abc' is not a valid"),
        (["frob"], "No such command 'frob'"),
        (["convert"], "Missing argument"),
        (["preview", "frob"], "No such command 'frob'"),
        (["convert", "in.hdr", "-o", "x.exr", "--no-such-option"], "No such option"),
    ],
)
def test_usage_errors_are_one_line_with_exit_code_2(args, needle):
    result = CliRunner().invoke(cli, args, prog_name="envtool")
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("envtool: error: envtool"), lines
    assert needle in lines[0] and "--help" in lines[0]


def test_a_file_name_with_a_newline_stays_on_one_line(tmp_path):
    name = str(tmp_path / "a\nb.hdr")
    result = CliRunner().invoke(cli, ["convert", name, "-o", str(tmp_path / "x.exr")])
    assert result.exit_code == 1
    assert len(result.stderr.splitlines()) == 1 and "a\\nb.hdr" in result.stderr


def test_the_installed_command_exits_with_the_code():
    out = subprocess.run(
        [sys.executable, "-m", "envtool", "convert", "--size", "x", "a", "-o", "b.exr"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and out.stdout == ""


# end_process: the exit handlers run and the streams are flushed, the interpreter's
# teardown is skipped (a module global's __del__ would print during it), and with
# another thread still running the ordinary exit waits for it
END_PROCESS = """
import atexit, sys, threading, time
from envtool.cli.main import end_process

class Teardown:
    def __del__(self):
        print("teardown ran", flush=True)

kept = Teardown()
atexit.register(print, "handler ran")
if sys.argv[1] == "thread":
    threading.Thread(target=lambda: (time.sleep(0.2), print("thread ended"))).start()
print("buffered", end=" ")
sys.stderr.write("to stderr")
end_process(int(sys.argv[2]))
"""


@pytest.mark.parametrize("code", [0, 3])
def test_end_process_runs_the_exit_handlers_and_skips_the_teardown(code):
    run = subprocess.run(
        [sys.executable, "-c", END_PROCESS, "alone", str(code)], capture_output=True, text=True
    )
    assert run.returncode == code
    assert run.stdout == "buffered handler ran\n" and run.stderr == "to stderr"


def test_end_process_with_a_thread_running_exits_the_ordinary_way():
    run = subprocess.run(
        [sys.executable, "-c", END_PROCESS, "thread", "4"], capture_output=True, text=True
    )
    assert run.returncode == 4
    assert run.stdout.split("\n")[:3] == ["buffered thread ended", "handler ran", "teardown ran"]
