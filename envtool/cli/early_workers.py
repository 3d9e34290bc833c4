"""A batch command's fork server, started before the command's own imports.

``envtool check --jobs 2 assets/`` spends its first tenths of a second
importing click, numpy and the rules. The workers' fork server
(:func:`envtool.batch.start_workers`) needs about as long to import what a
worker needs; started here, from the raw command line, before the command's
module is imported, it does so on the other core at the same time, and the
first worker is ready about when the command has found its assets. Only the
command line is read: a value click will refuse later starts nothing that
matters (the server is idle until a pool asks for a worker).
"""

from __future__ import annotations

import importlib

#: command -> "module:attribute" naming the modules its workers import
PRELOADS = {"check": "envtool.pipelines.check_preload:WORKER_MODULES"}


def _value(args: list[str], long: str, short: str | None = None) -> str | None:
    # the value of an option as click would read it: "--jobs 2", "--jobs=2", "-j2", "-j 2"
    for i, arg in enumerate(args):
        if arg == "--":
            break
        if arg in (long, short) and i + 1 < len(args):
            return args[i + 1]
        if arg.startswith(long + "="):
            return arg.split("=", 1)[1]
        if short and arg.startswith(short) and arg[len(short) :].isdigit():
            return arg[len(short) :]
    return None


def start_early(args: list[str]) -> None:
    """Start the fork server when ``args`` (command name first) run local jobs >= 2."""
    if not args or args[0] not in PRELOADS:
        return
    options = list(args[1:])
    jobs = _value(options, "--jobs", "-j")
    if jobs is None or not jobs.isdigit() or int(jobs) < 2:
        return
    if _value(options, "--scheduler") or (_value(options, "--executor") or "local") != "local":
        return
    from envtool.batch import start_workers

    module, name = PRELOADS[args[0]].split(":")
    start_workers(int(jobs), preload=getattr(importlib.import_module(module), name))
