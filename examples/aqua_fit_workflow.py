"""The identification workflow without a robot: synthetic IMU logs -> files -> joint fit -> validation.

    .venv/bin/python examples/aqua_fit_workflow.py [OUTDIR]

Set AQUA_EXAMPLE_QUICK=1 for short logs.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from aquarom.aqua import compare_damping, fit, load_logs, preset, synthesize, write_log

quick = os.environ.get("AQUA_EXAMPLE_QUICK") == "1"
duration = 10.0 if quick else 30.0
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="aqua-fit-"))

truth = preset("pitch")  # pretend this is the robot
files = []
for seed, level in ((1, 100.0), (2, 50.0), (3, [25.0, 50.0, 100.0])):
    df = synthesize(
        truth,
        duration=duration,
        level=level,
        kind="levels" if isinstance(level, list) else "doublets",
        hold=(1.0, 2.0),
        rate_hz=100.0,
        seed=seed,
    )
    files.append(write_log(out / f"pitch_{seed}.csv", df))
print("wrote", *files)

est, val = load_logs(files[:2]), load_logs(files[2:])
# start from a guess 30 % off; I stays fixed (only ratios to I are identifiable)
start = truth.replace(
    **{"body.c1": 1.3 * truth.body.c1, "flipper.k1": 0.7 * truth.flipper.k1, "flipper.k2": 1.3 * truth.flipper.k2}
)
result = fit(est, start, validate=val)
for e in result.estimates:
    if e.free:
        print(f"{e.name:6s} = {e.value:9.4g} +- {e.se:.2g} {e.unit:14s} (95 % [{e.ci_low:.4g}, {e.ci_high:.4g}])")
for m in result.estimation + result.validation:
    print(
        f"{Path(m.name).name:12s} {m.role:10s} fit {m.fit_pct:5.1f} %  max error {m.max_error_deg:.2f} deg "
        f"({m.max_error_pct_of_range:.1f} % of range)"
    )
for w in result.warnings:
    print("warning:", w)

comp = compare_damping(est, result.model, validate=val)
print("damping models:", comp.preferred())
