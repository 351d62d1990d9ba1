"""Compare a motion-capture recording of the middle link with the SC and PF models, stroke by stroke.

The shipped recordings in ``examples/data/`` are synthetic (the SC model's
rowing stroke, 4x slower as the robot was, 300 Hz, 0.1 mm / 0.1 deg noise, 1 % dropouts,
a 0.2 s gap);
``make_recordings`` rebuilds them. With a real recording:

    aquarom swimmer compare my_run.csv --model sc --gait rowing --plot strokes.png --json

Run:  python examples/workbench_mocap_compare.py [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import aquarom.swimmer as sw
from aquarom.jsonutil import write_json_atomic
from aquarom.swimmer.workbench.compare import compare_recording, model_recording
from aquarom.swimmer.workbench.mocap import load_recording, plot_comparison, synthesize_recording

DATA = Path(__file__).parent / "data"


def make_recordings(folder: Path = DATA) -> list[Path]:
    """Synthetic pool recordings of the rowing gait (model x 1/4 + noise + dropouts + a 0.2 s gap)."""
    folder.mkdir(parents=True, exist_ok=True)
    m = model_recording(sw.TRIDENT, sw.GAITS["rowing"], model="sc", strokes=10)
    rec = synthesize_recording(
        m.t,
        m.x,
        m.y,
        m.yaw,
        rate_hz=300,
        scale=0.25,
        noise_m=1e-4,
        noise_deg=0.1,
        dropout_fraction=0.01,
        gaps=[(7.0, 0.2)],
        origin=(0.25, 0.6, -0.4),
        seed=42,
        source="synthetic rowing",
    )
    return [rec.save(folder / "workbench_rowing_sc.csv"), rec.save(folder / "workbench_rowing_sc.vicon.csv")]


def main(out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    path = DATA / "workbench_rowing_sc.csv"
    if not path.exists():
        make_recordings()
    rec = load_recording(path)
    results = {}
    for model in ("sc", "pf"):
        cmp = compare_recording(rec, sw.TRIDENT, sw.GAITS["rowing"], model=model, skip=1)
        plot_comparison(cmp, path=out / f"strokes_{model}.png")
        results[model] = {
            "speed_ratio": cmp.speed_ratio,
            "fit_percent": {c: f.get("fit_percent") for c, f in cmp.fit.items()},
        }
    print(results)
    write_json_atomic(out / "summary.json", results)
    return results


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("workbench_mocap_out"))
