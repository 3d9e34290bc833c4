"""Running a one-file pipeline over many files: the part every batch command shares."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from envtool.errors import EnvtoolError

__all__ = ["run_file_batch", "FileTask"]

#: ``(input, output, settings)``: what crosses to a worker (paths and small options)
FileTask = tuple[str, str, Any]


def _guarded(args: tuple[Callable, str, str, Any]):
    """One batch item, in a worker: ``(result, None)`` or ``(None, one-line error)``."""
    func, source, output, settings = args
    try:
        return func(source, output, settings), None
    except EnvtoolError as exc:
        return None, str(exc)


def run_file_batch(
    func: Callable[[str, str, Any], Any],
    pairs: Sequence[tuple[str, str]],
    settings: Any,
    *,
    jobs: int,
    executor: str,
    scheduler: str | None,
    progress: bool,
    label: str,
) -> list[tuple[Any, str | None]]:
    """``func(input, output, settings)`` for each pair through :func:`envtool.batch.run_tasks`.

    ``func`` must be a module-level function (it is pickled by reference). An
    :class:`envtool.errors.EnvtoolError` of one file becomes its one-line message,
    the others go on; results come back in the order of ``pairs``.
    """
    from envtool.batch import Progress, run_tasks

    bar = Progress(len(pairs), label=label, enabled=None if progress else False)
    try:
        return run_tasks(
            _guarded,
            [(func, source, output, settings) for source, output in pairs],
            jobs=jobs,
            executor=executor,
            scheduler=scheduler,
            progress=bar,
        )
    finally:
        bar.close()
