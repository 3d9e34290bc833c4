"""Issue 14's whole-process targets in one run: wall time, CPU time and peak RSS.

Every workload runs as a fresh ``python -m envtool ...`` process (its
bytecode compiled beforehand, as an installed package has it), timed with
``os.wait4`` through ``_process.run_process`` (wall seconds, user + system
CPU seconds of every process of the run, the workers of ``--jobs`` included,
peak RSS of the largest). The commands of a group alternate, run by
run, so that a change of the machine's load hits both; the table gives
medians of ``--repeat`` runs and the load average before and after.

Inputs: generated here (a 4096 x 4096 16-bit PNG height map, the sample sky
at 4096 x 2048 as Radiance ``.hdr`` and float EXR, a folder of 64 small
assets), and where present the shared assets (ESO's 6000 x 3000 JPEG, the
Metal08 2K pair, the shared assets folder for ``check``).

    python benchmarks/bench_whole.py [--repeat 3] [--quick]

Writes ``docs/_perf_whole.md`` (``--quick``: ``benchmarks/_work/_perf_whole_quick.md``).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tests"))

from _machine import cpu_model  # noqa: E402
from _process import become_subreaper, run_process  # noqa: E402

WORK = ROOT / "benchmarks" / "_work" / "whole"
ASSETS = Path(os.environ.get("ENVTOOL_SHARED_ASSETS", ROOT.parent / "shared" / "assets"))
ESO = ASSETS / "equirect_ldr" / "eso0932a_milky_way_6000x3000.jpg"
METAL = ASSETS / "height_normal" / "cc0textures_Metal08_2K"
#: cmft, run beside envtool when a binary is found: ``ENVTOOL_CMFT`` names it,
#: else ``cmft`` on the PATH (build it from https://github.com/dariomanesku/cmft
#: with ``make linux-release64``; docs/performance.md says how this machine's was built)
CMFT = os.environ.get("ENVTOOL_CMFT") or shutil.which("cmft")
#: without one, cmft's figure is quoted: the median of 15 alternating runs beside
#: envtool on this machine, 2026-12-16 15:56 UTC (0.62-0.92 s; 226 MiB)
CMFT_QUOTED_SECONDS = 0.66
ENVTOOL = [sys.executable, "-m", "envtool"]


def environment() -> dict:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # users run compiled bytecode
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


def run_once(command: list[str], exits=(0,)) -> dict:
    """One process: wall and CPU seconds, peak RSS in MiB; refuses another exit code."""
    run = run_process(command, environment())
    if run.returncode not in exits:
        raise SystemExit(f"{' '.join(command)} failed ({run.returncode}): {run.stderr[-800:]}")
    return {"wall": run.wall, "cpu": run.cpu, "rss": run.rss}


def median_runs(commands: dict, repeat: int, before=None, exits=(0,)) -> dict:
    """Alternating runs of every command; the median of each measure."""
    runs = {name: [] for name in commands}
    for _ in range(repeat):
        for name, command in commands.items():
            if before is not None:
                before()
            runs[name].append(run_once(command, exits))
    return {
        name: {key: statistics.median(r[key] for r in rs) for key in ("wall", "cpu", "rss")}
        | {"walls": [r["wall"] for r in rs]}
        for name, rs in runs.items()
    }


def load() -> str:
    return " / ".join(f"{x:.2f}" for x in os.getloadavg())


def input_paths(quick: bool) -> dict:
    side, rows = (1024, 512) if quick else (4096, 2048)
    return {
        "height": WORK / f"height16_{side}.png",
        "hdr": WORK / f"sky_{2 * rows}x{rows}.hdr",
        "exr": WORK / f"sky_{2 * rows}x{rows}.exr",
        "folder": WORK / "check64",
    }


def make_inputs(quick: bool) -> None:
    """Write the generated inputs (run in a child process: the parent stays small,
    since Linux counts the RSS a child had before ``exec`` in its peak)."""
    import numpy as np

    from envtool.core import samples
    from envtool.io.images import write_image

    WORK.mkdir(parents=True, exist_ok=True)
    paths = input_paths(quick)
    if not paths["height"].exists():
        h = samples.height_field(1024 if quick else 4096)
        write_image(paths["height"], h.astype(np.float32), bits=16, colorspace="data")
    if not paths["hdr"].exists() or not paths["exr"].exists():
        sky = samples.sky_latlong(512 if quick else 2048)
        write_image(paths["hdr"], sky)
        write_image(paths["exr"], sky, float_type="float")
    if not paths["folder"].exists():
        from bench_check import make_assets

        make_assets(paths["folder"], 64)


def workloads(inputs: dict, quick: bool) -> list[dict]:
    """Each group: the issue's target, the commands, and how to judge them."""
    out = WORK / "out"
    faces = 256 if quick else 1024

    def fresh_output():
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir(parents=True)

    cmft_workload = envtool_faces_command(inputs["hdr"], out, faces)
    groups = [
        {
            "name": "`bake-normals` 4096^2 16-bit PNG -> 16-bit PNG",
            "target": "<= 3 s",
            "commands": {
                "envtool": [
                    *ENVTOOL,
                    "bake-normals",
                    str(inputs["height"]),
                    "-o",
                    str(out / "n.png"),
                    "--bits",
                    "16",
                    "--strength",
                    "20",
                    "--quiet",
                ],
            },
            "limit": {"wall": 3.0},
        },
        cmft_group(cmft_workload, inputs["hdr"], out, faces),
        {
            "name": "`convert` py360convert's workload: float EXR -> six 1024 half EXR",
            "target": "<= 0.5 x py360convert's script",
            "commands": {
                "envtool": [
                    *ENVTOOL,
                    "convert",
                    str(inputs["exr"]),
                    "-o",
                    str(out / "{face}.exr"),
                    "--size",
                    str(faces),
                    "-q",
                ],
                "py360convert script": [
                    sys.executable,
                    str(HERE / "_py360_e2c.py"),
                    str(inputs["exr"]),
                    str(out),
                    str(faces),
                ],
            },
            "ratio": ("envtool", "py360convert script", 0.5),
        },
    ]
    if ESO.exists():
        groups += [
            {
                "name": "`convert` ESO 6000x3000 JPEG -> six 1024 PNG",
                "target": "<= 4 s, 700 MiB",
                "commands": {
                    "envtool": [
                        *ENVTOOL,
                        "convert",
                        str(ESO),
                        "-o",
                        str(out / "{face}.png"),
                        "-q",
                    ],
                },
                "limit": {"wall": 4.0, "rss": 700},
            },
            {
                "name": "`check` of the ESO JPEG",
                "target": "<= 2 s, 600 MiB",
                "commands": {"envtool": [*ENVTOOL, "check", str(ESO), "-q"]},
                "limit": {"wall": 2.0, "rss": 600},
                "any_verdict": True,
            },
        ]
    for label, folder in (("64 generated assets", inputs["folder"]), ("the shared assets", ASSETS)):
        if folder.exists():
            groups.append(
                {
                    "name": f"`check` of {label}, `--jobs 2` against `--jobs 1`",
                    "target": ">= 1.6 x",
                    "commands": {
                        "--jobs 1": [*ENVTOOL, "check", str(folder), "--jobs", "1", "-q"],
                        "--jobs 2": [*ENVTOOL, "check", str(folder), "--jobs", "2", "-q"],
                    },
                    "speedup": ("--jobs 1", "--jobs 2", 1.6),
                    "any_verdict": True,
                }
            )
    if (METAL / "Metal08_nrm.jpg").exists():
        groups.append(
            {
                "name": "`preview normals` of the Metal08 2K pair",
                "target": "<= 6 s, 700 MiB",
                "commands": {
                    "envtool": [
                        *ENVTOOL,
                        "preview",
                        "normals",
                        str(METAL / "Metal08_nrm.jpg"),
                        "--height",
                        str(METAL / "Metal08_disp.jpg"),
                        "--normal-convention",
                        "directx",
                        "-o",
                        str(out / "sheet.png"),
                    ],
                },
                "limit": {"wall": 6.0, "rss": 700},
            }
        )
    groups.append(
        {
            "name": "`envtool --help` against `python -c pass`",
            "target": "<= 0.15 s above",
            "commands": {
                "envtool --help": [*ENVTOOL, "--help"],
                "python -c pass": [sys.executable, "-c", "pass"],
            },
            "above": ("envtool --help", "python -c pass", 0.15),
            "repeat": 7,
        }
    )
    for group in groups:
        group["before"] = fresh_output
    return groups


def cmft_group(cmft_workload: list[str], source: Path, out: Path, faces: int) -> dict:
    """cmft's workload: envtool against cmft run beside it, or against its quoted figure."""
    name = "`convert` cmft's workload: 4096x2048 `.hdr` -> six 1024 `.hdr`"
    commands = {
        "envtool": cmft_workload,
        # what the seam check (on by default) costs in this workload
        "envtool --no-check": [*cmft_workload, "--no-check"],
    }
    if CMFT is None:
        return {
            "name": name,
            "target": f"<= 1.0 x cmft ({CMFT_QUOTED_SECONDS} s, quoted), <= 300 MiB",
            "commands": commands,
            "limit": {"wall": CMFT_QUOTED_SECONDS, "rss": 300},
        }
    commands["cmft"] = cmft_command(source, out / "cmft", faces)
    return {
        "name": name,
        "target": "<= 1.0 x cmft run beside it, <= 300 MiB",
        "commands": commands,
        "ratio": ("envtool", "cmft", 1.0),
        "rss": 300,
    }


def envtool_faces_command(source: Path, folder: Path, faces: int) -> list[str]:
    """envtool on cmft's workload: six ``{face}.hdr`` faces in ``folder``."""
    return [
        *ENVTOOL,
        "convert",
        str(source),
        "-o",
        str(folder / "{face}.hdr"),
        "--size",
        str(faces),
        "-q",
    ]


def cmft_command(source: Path, prefix: Path, faces: int) -> list[str]:
    """cmft's own conversion, no filtering: six ``{prefix}_posx.hdr`` ... RGBE faces."""
    return [
        str(CMFT),
        "--input",
        str(source),
        "--filter",
        "none",
        "--srcFaceSize",
        "0",
        "--dstFaceSize",
        str(faces),
        "--outputNum",
        "1",
        "--output0",
        str(prefix),
        "--output0params",
        "hdr,rgbe,facelist",
    ]


#: envtool's face names and cmft's, face for face
CMFT_FACES = {"px": "posx", "nx": "negx", "py": "posy", "ny": "negy", "pz": "posz", "nz": "negz"}


def compare_with_cmft(source: Path, faces: int) -> str:
    """Both tools' faces of cmft's workload, compared in a child process: one sentence."""
    folder = WORK / "cmft_compare"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    for command in (
        envtool_faces_command(source, folder, faces),
        cmft_command(source, folder / "cmft", faces),
    ):
        subprocess.run(command, env=environment(), capture_output=True, check=True)
    child = [sys.executable, __file__, "--compare-faces", str(folder)]
    return subprocess.run(
        child, env=environment(), capture_output=True, text=True, check=True
    ).stdout.strip()


def compare_faces(folder: Path) -> str:
    """Per-texel relative difference of envtool's faces and cmft's, and their mean levels."""
    import numpy as np

    from envtool.io.images import read_image

    medians, p99s, levels = [], [], []
    for ours, theirs in CMFT_FACES.items():
        a = read_image(folder / f"{ours}.hdr").pixels.astype(np.float64)
        b = read_image(folder / f"cmft_{theirs}.hdr").pixels.astype(np.float64)
        relative = np.abs(a - b) / np.maximum(np.maximum(a, b), 1e-6)
        medians.append(np.median(relative))
        p99s.append(np.quantile(relative, 0.99))
        levels.append(b.mean() / a.mean() - 1.0)
    return (
        "The two tools' faces agree face for face (same orientation, same lat-long "
        f"convention): the median per-texel relative difference is {100 * min(medians):.1f}-"
        f"{100 * max(medians):.1f}% per face, the 99th percentile {100 * min(p99s):.0f}-"
        f"{100 * max(p99s):.0f}%, and cmft's face means differ from envtool's by "
        f"{100 * min(levels):+.1f}% to {100 * max(levels):+.1f}%. From cmft's source "
        "(`src/cmft/image.cpp`): it samples each face at texel corners (`2 x / N - 1`) and "
        "the lat-long on `[0, W - 1]` without wrapping around, half a texel from envtool's "
        "texel centres, which shows at sharp edges; its RGBE encoder scales the mantissas "
        "by `255 / 2^e` instead of `256 / 2^e` and truncates them, so that its values come "
        "out a little low. It writes flat RGBE (4 MiB a 1024 face), envtool run-length "
        "encoded RGBE."
    )


def judge(group: dict, result: dict) -> tuple[str, str]:
    """The measured cell and PASS/FAIL."""
    first = next(iter(result.values()))
    if "limit" in group:
        lim = group["limit"]
        ok = all(first[k] <= v for k, v in lim.items())
        text = f"{first['wall']:.2f} s ({first['cpu']:.2f} s CPU), {first['rss']:.0f} MiB"
        for name, other in list(result.items())[1:]:  # variants beside the judged command
            text += f"; `{name}` {other['wall']:.2f} s ({other['cpu']:.2f} s CPU)"
        if "rss" in lim and first["wall"] > lim["wall"] and first["rss"] <= lim["rss"]:
            return text, "FAIL on time"
        return text, "PASS" if ok else "FAIL"
    a, b, bound = group.get("ratio") or group.get("speedup") or group.get("above")
    ra, rb = result[a], result[b]
    if "ratio" in group:
        x = ra["wall"] / rb["wall"]
        if "rss" not in group:
            text = f"{ra['wall']:.2f} s against {rb['wall']:.2f} s: {x:.2f} x"
        else:  # a memory bound on the judged command as well
            text = (
                f"{ra['wall']:.2f} s ({ra['cpu']:.2f} s CPU), {ra['rss']:.0f} MiB against "
                f"{rb['wall']:.2f} s ({rb['cpu']:.2f} s CPU), {rb['rss']:.0f} MiB: {x:.2f} x"
            )
            for name, other in result.items():  # variants beside the two compared
                if name not in (a, b):
                    text += f"; `{name}` {other['wall']:.2f} s ({other['cpu']:.2f} s CPU)"
            if ra["rss"] > group["rss"]:
                return text, "FAIL on memory" if x <= bound else "FAIL"
        return text, "PASS" if x <= bound else "FAIL"
    if "speedup" in group:
        x = ra["wall"] / rb["wall"]
        text = (
            f"{ra['wall']:.2f} s against {rb['wall']:.2f} s: {x:.2f} x "
            f"(CPU of every process {ra['cpu']:.2f} s and {rb['cpu']:.2f} s)"
        )
        return text, "PASS" if x >= bound else "FAIL"
    d = ra["wall"] - rb["wall"]
    text = f"{ra['wall']:.2f} s against {rb['wall']:.2f} s: {d:.2f} s above"
    return text, "PASS" if d <= bound else "FAIL"


def warm_up() -> None:
    """Compile the bytecode once, as installing the package does."""
    subprocess.run([*ENVTOOL, "--help"], env=environment(), capture_output=True, check=True)
    subprocess.run(
        [sys.executable, "-m", "compileall", "-q", str(ROOT / "envtool")],
        env=environment(),
        check=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="small inputs, one run, a smoke test")
    parser.add_argument("--make-inputs", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--compare-faces", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.make_inputs:
        make_inputs(args.quick)
        return
    if args.compare_faces:
        print(compare_faces(args.compare_faces))
        return
    repeat = 1 if args.quick else args.repeat
    become_subreaper()
    warm_up()
    subprocess.run(
        [sys.executable, __file__, "--make-inputs", *(["--quick"] if args.quick else [])],
        env=environment(),
        check=True,
    )
    inputs = input_paths(args.quick)
    started = datetime.datetime.now(datetime.timezone.utc)
    rows = []
    load_before = load()
    for group in workloads(inputs, args.quick):
        group_load = load()
        exits = (0, 1) if group.get("any_verdict") else (0,)  # check exits 1 on a failed asset
        result = median_runs(group["commands"], group.get("repeat", repeat), group["before"], exits)
        measured, verdict = judge(group, result)
        print(f"{group['name']}: {measured} -> {verdict} (load {group_load})", flush=True)
        rows.append((group, result, measured, verdict, group_load))
    load_after = load()
    cmft_faces = (
        "" if CMFT is None else compare_with_cmft(inputs["hdr"], 256 if args.quick else 1024)
    )
    lines = [
        "## Whole processes: issue 14's targets in one run",
        "",
        f"Produced by `python benchmarks/bench_whole.py` on {started:%Y-%m-%d %H:%M} UTC: "
        f"{cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}; load "
        f"average (1 / 5 / 15 min) {load_before} before, {load_after} after. Every figure is "
        f"the median of {repeat} alternating runs (`--help`: of 7) of a fresh process with "
        "compiled bytecode, timed with `os.wait4` (the benchmark a child subreaper): wall "
        "seconds, CPU seconds (user + system of every process of the run, the workers "
        "included), peak RSS of the largest process. "
        + (
            f"cmft ran beside envtool in this run (`{CMFT}`)."
            if CMFT is not None
            else f"No cmft binary was found (`ENVTOOL_CMFT`, `cmft` on the PATH): its figure, "
            f"{CMFT_QUOTED_SECONDS} s, is quoted from 2026-12-16."
        ),
        "",
        "| workload | target | measured | load before | |",
        "|---|---|---|---|---|",
    ]
    for group, _, measured, verdict, group_load in rows:
        lines.append(
            f"| {group['name']} | {group['target']} | {measured} | {group_load} | {verdict} |"
        )
    if cmft_faces:
        lines += ["", cmft_faces]
    lines += ["", "Every run's wall seconds, in order:", ""]
    for group, result, *_ in rows:
        for name, r in result.items():
            walls = ", ".join(f"{w:.2f}" for w in r["walls"])
            lines.append(f"- {group['name']}, {name}: {walls}")
    text = "\n".join(lines) + "\n"
    target = (
        (WORK.parent / "_perf_whole_quick.md") if args.quick else ROOT / "docs" / "_perf_whole.md"
    )
    target.write_text(text)
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
