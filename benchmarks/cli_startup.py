"""Start-up of the command line: ``aquarom --help``, ``aquarom version`` and each family's ``--help``.

Each is a fresh interpreter (``python -m aquarom.cli ...``), timed as a whole (median of ``--repeats``);
the baseline in the same run is an interpreter that imports only what the CLI cannot do without
(typer, its Rich help, ``import aquarom``). Modules counted with ``python -X importtime``.

    python benchmarks/cli_startup.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from _timing import timed

SRC = str(Path(__file__).resolve().parents[1] / "src")
FLOOR = "import typer, typer.main, typer.rich_utils, rich.markdown, aquarom"
CASES = [["--help"], ["version"], ["aqua", "--help"], ["swimmer", "--help"], ["quadruped", "--help"]]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([SRC, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _modules(argv: list[str]) -> int:
    r = subprocess.run([sys.executable, "-X", "importtime", *argv], capture_output=True, text=True, env=_env())
    return sum(1 for line in r.stderr.splitlines() if line.startswith("import time:") and "self [us]" not in line)


def main() -> None:
    ap = argparse.ArgumentParser(description="Start-up time and modules of the command line.")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()

    def run(argv: list[str]) -> None:
        subprocess.run([sys.executable, *argv], capture_output=True, env=_env(), check=True)

    floor_argv = ["-c", FLOOR]
    floor_s, _, _ = timed(lambda: run(floor_argv), a.repeats)
    floor_n = _modules(floor_argv)
    print(f"{'baseline (typer + rich help + aquarom)':40s} {floor_s:6.3f} s  {floor_n:4d} modules")
    for case in CASES:
        argv = ["-m", "aquarom.cli", *case]
        s, _, _ = timed(lambda argv=argv: run(argv), a.repeats)
        n = _modules(argv)
        label = "aquarom " + " ".join(case)
        print(f"{label:40s} {s:6.3f} s  {n:4d} modules  ({s / floor_s:4.2f}x baseline, {n - floor_n:+d} modules)")


if __name__ == "__main__":
    main()
