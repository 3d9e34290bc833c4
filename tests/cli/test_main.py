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
