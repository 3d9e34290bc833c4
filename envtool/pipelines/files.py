"""Running a one-file pipeline over many files: the part every batch command shares."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from envtool.errors import EnvtoolError, ParameterError

__all__ = [
    "run_file_batch",
    "FileTask",
    "FileFailure",
    "FileBatchReport",
    "split_outcomes",
    "input_paths",
    "batch_pairs",
]


def input_paths(inputs, what: str) -> list[str]:
    """``inputs`` (a path or a sequence of paths and globs) as paths, globs expanded.

    Raises :class:`~envtool.errors.ParameterError` naming ``what`` ("height map",
    "mesh", ...) when there is none.
    """
    from envtool.batch import expand_inputs

    items = [inputs] if isinstance(inputs, (str, os.PathLike)) else list(inputs)
    if not items:
        raise ParameterError(f"give at least one {what}")
    return expand_inputs([os.fspath(p) for p in items])


def batch_pairs(
    paths: Sequence[str], output: str, *, also_inputs: Sequence[str] = ()
) -> list[tuple[str, str]]:
    """``(input, output)`` of a batch from a ``{stem}`` template, none onto an input.

    ``also_inputs`` are files the command reads besides ``paths`` (a reference map).
    """
    from envtool.batch import batch_outputs
    from envtool.io.atomic import refuse_overwriting_inputs

    pairs = batch_outputs(list(paths), output)
    refuse_overwriting_inputs([o for _, o in pairs], [*paths, *also_inputs])
    return pairs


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


@dataclass(frozen=True)
class FileFailure:
    """One input of a batch that failed (nothing was written for it)."""

    input: str
    output: str
    message: str

    def as_dict(self) -> dict[str, Any]:
        return {"input": self.input, "output": self.output, "error": self.message}


@dataclass(frozen=True)
class FileBatchReport:
    """What a one-file-per-input command did; ``as_dict()`` is what ``--json`` prints.

    One schema for one input and for a batch: ``{"results": [...], "errors":
    [...], "failed": N}``; each result has ``as_dict()`` and ``summary()``.
    """

    results: list[Any]
    errors: list[FileFailure]

    @property
    def failed(self) -> int:
        return len(self.errors)

    def as_dict(self) -> dict[str, Any]:
        return {
            "results": [r.as_dict() for r in self.results],
            "errors": [e.as_dict() for e in self.errors],
            "failed": self.failed,
        }


def split_outcomes(
    pairs: Sequence[tuple[str, str]], outcomes: Sequence[tuple[Any, str | None]]
) -> tuple[list[Any], list[FileFailure]]:
    """The results and the failures of :func:`run_file_batch`, in input order."""
    results, failures = [], []
    for (source, output), (result, message) in zip(pairs, outcomes, strict=True):
        if message is not None:
            failures.append(FileFailure(source, output, message))
        else:
            results.append(result)
    return results, failures
