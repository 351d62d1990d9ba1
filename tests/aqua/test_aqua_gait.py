"""Eq. (1) for six flippers and the command maps of section II-B."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.aqua.gait import FLIPPERS, MiddleOffsetGait, amplitudes_and_offsets, flipper_angles
from aquarom.errors import ParameterError

G = MiddleOffsetGait()


def test_middle_pair_in_antiphase_with_no_command():
    t = np.linspace(0, 2, 401)
    th = flipper_angles(t, G)
    i = {n: k for k, n in enumerate(FLIPPERS)}
    assert np.allclose(th[:, i["middle_left"]], -th[:, i["front_left"]], atol=1e-12)
    assert np.allclose(th[:, i["rear_right"]], th[:, i["front_left"]], atol=1e-12)
    assert np.max(th[:, 0]) == pytest.approx(G.amplitude, rel=1e-3)


def test_pitch_offsets_front_and_rear_oppositely():
    amp, off = amplitudes_and_offsets(G, pitch_pct=50.0)
    expect = 0.5 * G.pitch_offset_max
    assert off.tolist() == pytest.approx([expect, 0.0, -expect, expect, 0.0, -expect])
    assert np.allclose(amp, G.amplitude)


def test_roll_offsets_left_and_right_oppositely_and_yaw_changes_amplitudes():
    _, off = amplitudes_and_offsets(G, roll_pct=-100.0)
    r = G.roll_offset_max
    assert off.tolist() == pytest.approx([-r, -r, -r, r, r, r])
    amp, off = amplitudes_and_offsets(G, yaw_pct=100.0)
    assert np.allclose(off, 0)
    assert amp.tolist() == pytest.approx([2 * G.amplitude] * 3 + [0.0] * 3)
    assert G.command_for_outer_amplitude(math.radians(50.0)) == pytest.approx(100 * 20 / 30)


def test_array_commands_and_bad_input():
    t = np.linspace(0, 1, 11)
    th = flipper_angles(t, G, pitch_pct=np.linspace(0, 100, 11))
    assert th.shape == (11, 6)
    with pytest.raises(ParameterError, match=r"pitch command = 120 % is outside the valid range \[-100, 100\]"):
        flipper_angles(t, G, pitch_pct=120.0)
    with pytest.raises(ParameterError, match="yaw_amplitude_change_max"):
        MiddleOffsetGait(amplitude=math.radians(20), yaw_amplitude_change_max=math.radians(30))
    assert G.surface_angle_max("yaw") == G.yaw_amplitude_change_max
