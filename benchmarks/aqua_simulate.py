"""Benchmark: simulation throughput of one AQUA axis, compiled kernel against the plain-Python step loop.

.venv/bin/python benchmarks/aqua_simulate.py
"""

from __future__ import annotations

import numpy as np
from _timing import timed

from aquarom.aqua.model import pack, run_compiled, run_reference
from aquarom.aqua.params import preset
from aquarom.aqua.simulation import simulate, simulate_batch
from aquarom.aqua.synth import command_sequence


def main() -> None:
    m = preset("pitch")
    cmd = command_sequence(100.0, 30.0, seed=0)
    n = 30000
    simulate(m, cmd, duration=1.0)  # warm-up
    t_c = timed(lambda: simulate(m, cmd, duration=30.0), 7)[0]
    t_r = timed(lambda: simulate(m, cmd, duration=30.0, backend="reference"), 3)[0]
    print(f"30 s at 1 kHz ({n} steps), pitch preset, doublets:")
    print(f"  compiled   median {1e3 * t_c:8.2f} ms  ({1e9 * t_c / n:6.1f} ns/step)")
    print(f"  reference  median {1e3 * t_r:8.2f} ms  ({1e9 * t_r / n:6.1f} ns/step)")
    print(f"  ratio {t_r / t_c:.0f}x  (simulate(): includes command sampling, checks and the SimResult)")
    samples = cmd(np.arange(n) * m.filter.period)
    packed = pack(m)
    t_k = timed(lambda: run_compiled(packed, samples, record=False), 21)[0]
    t_kr = timed(lambda: run_reference(m, samples), 3)[0]
    print(
        f"  kernel only: compiled {1e3 * t_k:.2f} ms ({1e9 * t_k / n:.1f} ns/step), python step loop "
        f"{1e3 * t_kr:.1f} ms ({1e9 * t_kr / n:.0f} ns/step), ratio {t_kr / t_k:.0f}x"
    )
    cmds = np.repeat(np.linspace(5, 100, 64)[:, None], 5000, axis=1)
    t_b = timed(lambda: simulate_batch(m, cmds), 5)[0]
    print(f"batch of 64 step responses x 5 s: median {1e3 * t_b:.1f} ms ({1e9 * t_b / cmds.size:.1f} ns/step)")


if __name__ == "__main__":
    main()
