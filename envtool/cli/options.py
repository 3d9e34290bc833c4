"""What several commands share: batch inputs, output templates, worker processes."""

from __future__ import annotations

import glob
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

from envtool.errors import ParameterError


def expand_inputs(inputs: tuple[str, ...] | list[str]) -> list[str]:
    """Inputs with globs expanded (sorted); a pattern that matches nothing is an error."""
    paths = []
    for item in inputs:
        if any(ch in item for ch in "*?[") and not os.path.exists(item):
            matches = sorted(glob.glob(item, recursive=True))
            if not matches:
                raise ParameterError(f"{item}: the pattern matches no file")
            paths.extend(matches)
        else:
            paths.append(item)
    return paths


def output_for(template: str, input: str) -> str:
    """``template`` with ``{stem}`` replaced by the input's name without extension."""
    name = os.path.basename(os.path.normpath(input.replace("{face}", "")))
    stem = os.path.splitext(name)[0].rstrip("_") or "cube"
    return template.replace("{stem}", stem)


def batch_outputs(inputs: list[str], template: str) -> list[tuple[str, str]]:
    """``(input, output)`` pairs of a batch; the template must hold ``{stem}``."""
    if "{stem}" not in template:
        raise ParameterError(
            f"-o {template}: with several inputs the output needs {{stem}} "
            "(the input's name), e.g. -o 'out/{stem}_{face}.exr'"
        )
    pairs = [(path, output_for(template, path)) for path in inputs]
    outputs = [out for _, out in pairs]
    if len(set(outputs)) != len(outputs):
        raise ParameterError(
            f"-o {template}: two inputs have the same name; their outputs would collide"
        )
    return pairs


def run_in_processes(task, items: list, jobs: int) -> list:
    """``task(item)`` for every item, in ``jobs`` processes; results in input order.

    Processes are spawned, not forked: OpenImageIO and the resamplers keep
    threads, and a forked child can inherit a lock held by one of them and hang.
    """
    if jobs == 1 or len(items) <= 1:
        return [task(item) for item in items]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)), mp_context=context) as pool:
        return list(pool.map(task, items))
