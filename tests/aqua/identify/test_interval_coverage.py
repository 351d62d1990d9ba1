"""Calibration: coverage of the 95 % intervals over many synthetic logs with coloured noise.

Stated levels: pitch preset, 10 s logs at 100 Hz, AR(1) angle noise with lag-1 coefficient
0.8 per sample (time constant 45 ms) and standard deviation 0.1 deg, one log per seed, the
five default free parameters. The bootstrap is the fit's default: AR-sieve resampling, one
Gauss-Newton step per resample with the Jacobian at the estimates' spread.

The full study (``benchmarks/aqua_interval_coverage.py --logs 100``, every interval method from
the same fits, with the Monte-Carlo error) measured 0.926 for these intervals (MC SE 0.012 over
the 500 intervals, 0.026 counting each log as one draw) against 0.468 for the white-noise ones
and 0.850 for the moving-block bootstrap with the local Jacobian (the old default); see the
CHANGELOG (#14).

Reduced test: N = 40 logs (200 intervals). The five intervals of one log are correlated (C1,
K1, K2 move together), so they count as about 80 independent ones (between 40 and 200); the
binomial SE at 0.926 is then 0.029, and the band [0.85, 0.99] is the measured level -2.6/+2.2
SE (a chance failure of the lower bound has probability about 0.005 even at n = 80, about 0.03
at the conservative n = 40), while the old default (0.85) would sit on the bound. The white-noise
intervals must stay below 0.75 (0.468 measured; 9 SE at n = 80).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.aqua.identify import fit
from aquarom.aqua.params import preset
from aquarom.aqua.synth import ImuNoise

from ..conftest import make_experiment

N_LOGS = 40
NOISE = ImuNoise(angle_noise=math.radians(0.1), angle_ar1=0.8)


def coverage(n_logs: int, noise: ImuNoise, seed0: int = 1000) -> tuple[float, float]:
    """(white-noise coverage, bootstrap coverage) of the 95 % intervals over ``n_logs`` logs."""
    m = preset("pitch")
    truth = {"c1": m.body.c1, "k1": m.flipper.k1, "k2": m.flipper.k2, "t_sat": m.flipper.t_sat, "m_off": 0.0}
    white, boot = [], []
    for s in range(n_logs):
        r = fit(
            [make_experiment(m, seed0 + s, duration=10.0, noise=noise)],
            m,
            multistart=False,
            bootstrap=100,
            bootstrap_seed=s,
        )
        for n, tv in truth.items():
            e = r.estimate(n)
            white.append(e.ci_low <= tv <= e.ci_high)
            boot.append(e.boot_low <= tv <= e.boot_high)
    return float(np.mean(white)), float(np.mean(boot))


@pytest.mark.slow
def test_default_bootstrap_intervals_cover_white_noise_ones_do_not():
    white, boot = coverage(N_LOGS, NOISE)
    assert 0.85 <= boot <= 0.99, (white, boot)
    assert white < 0.75, (white, boot)


DRIFT_NOISE = ImuNoise(angle_noise=math.radians(0.1), angle_ar1=0.8, angle_walk=math.radians(0.03))


@pytest.mark.slow
def test_default_options_with_drift_keep_their_measured_coverage():
    """The drift case with the fit's default options (single shooting): the same 40 logs plus a
    random-walk drift of 0.03 deg/s^0.5 (0.095 deg after 10 s, about the noise level). The full study
    (``benchmarks/aqua_interval_coverage.py --logs 40 --case ar1+drift --segment none``, seeds 1000-1039)
    measured 0.755 for the default bootstrap intervals (0.735 with ``segment_s="auto"``, whose drift test
    fired on 6 of 40; 0.875 with 2.5 s multiple shooting) and 0.335 for the white-noise ones. At n = 80
    effective intervals the binomial SE at 0.755 is 0.048: the band [0.60, 0.87] is -3.2/+2.4 SE; the
    white-noise intervals must stay below 0.6 (5 SE). A drift this small is below what 10 s of data can
    tell from coloured noise, so the intervals stay under the nominal 95 % (see the CHANGELOG, #14)."""
    white, boot = coverage(N_LOGS, DRIFT_NOISE)
    assert 0.60 <= boot <= 0.87, (white, boot)
    assert white < 0.6, (white, boot)
