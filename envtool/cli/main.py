"""The ``envtool`` command group and the one place errors become exit codes.

Exit codes: 0 success, 1 failed check or bad input, 2 usage error (click's own
and :class:`envtool.errors.ParameterError`). An :class:`envtool.errors.EnvtoolError`
prints one line ``envtool: error: <file>: <problem>`` on stderr, no traceback;
so does a usage error click finds while parsing (``envtool: error: <command>:
<problem> (see 'envtool <command> --help')``), instead of click's three-line
usage block. Any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import importlib
import sys

import click

from envtool.errors import EnvtoolError

#: subcommand name -> "module:attribute", imported only when the command runs
COMMANDS = {
    "convert": "envtool.cli.convert:convert",
    "check": "envtool.cli.check:check",
    "bake-normals": "envtool.cli.bake_normals:bake_normals",
    "normals": "envtool.cli.normals:normals",
    "tangents": "envtool.cli.tangents:tangents",
    "preview": "envtool.cli.preview:preview",
    "ibl": "envtool.cli.ibl:ibl",
}


#: what ``envtool --help`` lists, so that it imports no command (and no numpy)
SUMMARIES = {
    "convert": "Convert lat-long, sphere and angular maps to cube maps, and back.",
    "check": "Check assets: cube maps, lat-long maps, normal maps and meshes.",
    "bake-normals": "Bake a tangent-space normal map from a height map.",
    "normals": "Convert normal maps: OpenGL/DirectX green, renormalise, two channels.",
    "tangents": "Compute MikkTSpace (or Lengyel) tangents of a mesh.",
    "preview": "Render assets on the CPU and report how they look.",
}


class LazyGroup(click.Group):
    """A group whose subcommands are imported on first use (fast start-up)."""

    def format_commands(self, ctx, formatter):
        rows = [(name, SUMMARIES.get(name, "")) for name in self.list_commands(ctx)]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

    def list_commands(self, ctx):
        return sorted(name for name in COMMANDS if _module_exists(COMMANDS[name]))

    def get_command(self, ctx, name):
        target = COMMANDS.get(name)
        if target is None or not _module_exists(target):
            return None
        module, attr = target.split(":")
        return getattr(importlib.import_module(module), attr)

    def resolve_command(self, ctx, args):
        from envtool._allocator import keep_freed_memory
        from envtool._blas import one_blas_thread

        keep_freed_memory()  # before the command allocates anything large
        one_blas_thread()  # before the command imports numpy
        return super().resolve_command(ctx, args)

    def make_context(self, info_name, args, parent=None, **extra):
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as exc:
            raise _one_line_usage(exc) from None

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:
            raise _one_line_usage(exc) from None
        except EnvtoolError as exc:
            click.echo(f"envtool: error: {one_line(str(exc))}", err=True)
            ctx.exit(exc.exit_code)


class OneLineUsageError(click.ClickException):
    """A usage error click found while parsing, shown on one line (exit code 2)."""

    exit_code = 2

    def show(self, file=None):
        click.echo(f"envtool: error: {one_line(self.message)}", err=True)


def _one_line_usage(exc: click.UsageError) -> click.ClickException:
    if isinstance(exc, click.exceptions.NoArgsIsHelpError):
        return exc
    where = exc.ctx.command_path if exc.ctx is not None else "envtool"
    return OneLineUsageError(f"{where}: {exc.format_message()} (see '{where} --help')")


def one_line(message: str) -> str:
    """``message`` on one line: line breaks (from a file name, say) shown as ``\\n``."""
    return message.replace("\r", "\\r").replace("\n", "\\n")


def _module_exists(target: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(target.split(":")[0]) is not None


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="envtool")
def cli():
    """envtool: environment maps, normal maps and tangents for real-time engines.

    Exit codes: 0 ok, 1 failed check or bad input, 2 usage error.
    """
    from envtool.io.atomic import install_signal_cleanup

    install_signal_cleanup()


def main() -> None:
    """The console entry (``envtool`` and ``python -m envtool``): run the command, then end.

    The interpreter's teardown after the command (every module's objects
    freed one by one, numpy's, OpenImageIO's and click's among them) takes
    30-60 ms that no user waits for gladly, so the process ends with
    :func:`os._exit` instead, once the exit handlers have run and the standard
    streams are flushed. Whenever anything is still running (a thread of a
    library, say) the ordinary exit is taken.
    """
    try:
        cli.main()
    except SystemExit as exc:
        code = exc.code
    else:  # pragma: no cover - click's standalone mode always exits
        code = 0
    end_process(code)


def end_process(code) -> None:
    """Exit with ``code`` (as :func:`sys.exit` takes it), skipping the interpreter's teardown.

    The teardown is skipped only when this thread is the last one and
    :mod:`atexit` can run its handlers here (envtool's own removes unfinished
    temporary files); otherwise, or if flushing the standard streams fails
    (a closed pipe), :func:`sys.exit` ends the process the ordinary way.
    """
    import atexit
    import os
    import threading

    from envtool._streams import flush_standard_streams

    run_exit_handlers = getattr(atexit, "_run_exitfuncs", None)
    if run_exit_handlers is None or threading.active_count() > 1:
        sys.exit(code)
    if code is None:
        status = 0
    elif isinstance(code, int):
        status = code & 0xFF
    else:  # sys.exit("message") semantics
        print(code, file=sys.stderr)
        status = 1
    run_exit_handlers()
    if not flush_standard_streams():  # let the ordinary exit report it
        sys.exit(code)
    os._exit(status)
