"""Closed-form toy models for the sweep tests (importable by worker processes and subprocesses)."""

from __future__ import annotations

import os
import time

import numpy as np


def bowl(a, b):
    """f = (a - 1)^2 + 3 (b + 2)^2, and it 'fails' for a > 2.5 and b > -1 (a model blow-up)."""
    if a > 2.5 and b > -1:
        raise FloatingPointError("integration blew up")
    return {"f": (a - 1) ** 2 + 3 * (b + 2) ** 2, "g": a * b}


def bowl_batch(points):
    a, b = points["a"], points["b"]
    bad = (a > 2.5) & (b > -1)
    f = np.where(bad, np.nan, (a - 1) ** 2 + 3 * (b + 2) ** 2)
    g = np.where(bad, np.nan, a * b)
    return {"f": f, "g": g}, ~bad, ["integration blew up" if x else "" for x in bad]


def slow_logged_batch(points):
    """bowl_batch that sleeps and logs each evaluated chunk's first value to $TOY_LOG."""
    time.sleep(float(os.environ.get("TOY_SLEEP", "0.05")))
    log = os.environ.get("TOY_LOG")
    if log:
        with open(log, "a") as fh:
            fh.write(f"{points['a'][0]!r} {points['b'][0]!r} {len(points['a'])}\n")
    return bowl_batch(points)


def bowl_reasons(points):
    """bowl_batch returning the core BatchResult with two causes of failure.

    ``blow_up`` where a > 2.5 and b > -1 (as bowl_batch), ``max_steps`` where a < -2.5 and b < -3.5.
    """
    from aquarom.results import BatchResult, Reason

    a, b = points["a"], points["b"]
    blow = (a > 2.5) & (b > -1)
    steps = (a < -2.5) & (b < -3.5)
    bad = blow | steps
    reason = np.where(blow, Reason.BLOW_UP, np.where(steps, Reason.MAX_STEPS, Reason.SUCCESS))
    message = [
        Reason.BLOW_UP.describe("state beyond max_abs")
        if x
        else Reason.MAX_STEPS.describe("step budget spent")
        if y
        else ""
        for x, y in zip(blow, steps)
    ]
    f = np.where(bad, np.nan, (a - 1) ** 2 + 3 * (b + 2) ** 2)
    g = np.where(bad, np.nan, a * b)
    return BatchResult({"f": f, "g": g}, reason, tuple(message), info={"model": "toy.bowl"})
