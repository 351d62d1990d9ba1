"""Accuracy of the quadruped multibody step against a fine reference step (what sets DT_ACCURATE and DT_MAX).

    python benchmarks/quadruped_multibody_dt_accuracy.py [--cycles 4] [--json out.json]

For each soil (the paper's firm mud, soft clay) and gait (the 0.2 m/s stride of the paper's
walking speed; the CLI's default ``walk_demo``), runs the implicit-contact multibody model
at dt in {0.25, 0.5, 1, 2, 3, 5, 10, 20, 50} ms and reports, against the dt = 0.25 ms run:

* the walking speed's relative error [%],
* the peak joint torque's relative error [%] (the largest |torque| of the eight joints),
* the peak joint speed's relative error [%],
* the largest loop-closure error [m], and the run's status.

Steps above the library's limits are run by bypassing ``StepOptions``' validation
(``object.__setattr__``, and ``check_step=False``, which turns the resolution-limit refusal of
``simulate`` into a warning): this script measures what the limits protect against. The
explicit limits ``2 sqrt(m/k)`` of the soil spring and the servo (``pi/2`` times the smaller is
the resolution limit above which ``simulate`` refuses, see :mod:`aquarom.quadruped.multibody.stepsize`)
are printed for each soil.

Measured (aquarom 0.2 dev, one core; largest relative error over the two soils and two gaits,
``--cycles 4`` and ``--cycles 12``; ``--dts 0.25,0.2,0.3,0.125`` for the fine steps):

=============  ============  ===========  ================
dt [ms]        speed [%]     torque [%]   joint speed [%]
=============  ============  ===========  ================
0.125-0.3      21.7          32.5         43.6             (the gait's own sensitivity)
0.5-2          30.9          24.8         10.7             (the accuracy band, DT_ACCURACY)
3-5            42.3          33.9         28.3             (warned)
10             132           17.0         19.5             (refused: above 4.6 ms)
20             36.7          19.3         27.8
50             --            --           --               (constraint_violated)
=============  ============  ===========  ================

Closure error at 1 ms 1.8e-6 m, 3 ms 1.5e-5 m, 10 ms 1.8e-4 m (about dt^2).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import warnings

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

DTS_MS = (0.25, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=4, help="analysed gait cycles after the one-period ramp")
    ap.add_argument("--soils", default="firm-mud,soft-clay")
    ap.add_argument("--json", default=None, help="also write the table as JSON here")
    ap.add_argument("--dts", default=",".join(map(str, DTS_MS)), help="steps [ms], the first is the reference")
    ap.add_argument("--gaits", default="speed_0.2,walk_demo")
    args = ap.parse_args()

    from aquarom.quadruped.gait import TRAJECTORY_PRESETS
    from aquarom.quadruped.multibody import RobotParams, StepOptions, simulate
    from aquarom.quadruped.multibody.contact import resolve_soil
    from aquarom.quadruped.multibody.setpoints import QuadrupedGait, stride_amplitude_for_speed

    base = TRAJECTORY_PRESETS["walk_demo"]
    amp = stride_amplitude_for_speed(0.2, base.frequency, 0.5)
    gaits = {
        "speed_0.2": QuadrupedGait(base, "walk", "speed_0.2").with_amplitude(amp_x=-amp),
        "walk_demo": QuadrupedGait(base, "walk", "walk_demo"),
    }
    robot = RobotParams()

    def opts(dt: float) -> StepOptions:
        o = StepOptions(dt=1e-3, log_dt=0.01)
        object.__setattr__(o, "dt", dt)  # bypass the hard limit on purpose: this measures it
        object.__setattr__(o, "log_dt", max(0.01, dt))
        object.__setattr__(o, "check_step", False)  # the resolution limit only warns: this measures past it
        return o

    rows = []
    dts = [float(v) for v in args.dts.split(",")]
    gaits = {k: gaits[k] for k in args.gaits.split(",")}
    for sname in args.soils.split(","):
        soil = resolve_soil(sname)
        for gname, gait in gaits.items():
            T = gait.period
            duration = T + args.cycles * T + 0.05
            ref = None
            for dt_ms in dts:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = simulate(robot, gait, soil=soil, duration=duration, solver=opts(dt_ms * 1e-3))
                row = {"soil": sname, "gait": gname, "dt_ms": dt_ms, "status": r.status, "reason": r.reason.label}
                if r.ok:
                    s = r.summary()
                    row.update(
                        speed=s["walking_speed_m_s"],
                        torque=s["peak_joint_torque_n_m"],
                        joint_speed=s["peak_joint_speed_rad_s"],
                        closure=s["max_closure_error_m"],
                        wall=r.info["wall_time_s"],
                    )
                    if ref is None:
                        ref = row
                    else:
                        for q in ("speed", "torque", "joint_speed"):
                            row[f"{q}_err_pct"] = 100.0 * abs(row[q] - ref[q]) / abs(ref[q])
                rows.append(row)
                print(_fmt(row), flush=True)
        lim = r.info.get("step_limits", {}).get("limits_s", {})
        print(
            f"# {sname}: explicit limits [s] spring {lim.get('soil_spring', math.nan):.3g}, "
            f"servo {lim.get('servo', math.nan):.3g}",
            flush=True,
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


def _fmt(row: dict) -> str:
    head = f"{row['soil']:>9} {row['gait']:>9} dt={row['dt_ms']:>5g} ms "
    if row["status"] != "success":
        return head + f"FAILED ({row['reason']})"
    errs = " ".join(f"{q}={row.get(q + '_err_pct', 0.0):6.1f}%" for q in ("speed", "torque", "joint_speed"))
    return head + f"v={row['speed']:.4f} m/s T={row['torque']:.3f} N m {errs} closure={row['closure']:.2e} m"


if __name__ == "__main__":
    main()
