"""Old spellings kept readable for one release (the unit-suffix rename ``_N_m`` -> ``_n_m``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...contract import deprecated

__all__ = ["RenamedKeys", "OLD_KEYS"]

#: old key -> new key, for the dicts of :meth:`QuadrupedResult.summary` and :class:`Envelope`
OLD_KEYS: dict[str, str] = {
    "underwater_weight_N": "underwater_weight_n",
    "peak_joint_torque_N_m": "peak_joint_torque_n_m",
    "peak_torque_N_m": "peak_torque_n_m",
    "rms_torque_N_m": "rms_torque_n_m",
    "torque_N_m": "torque_n_m",
    "peak_power_W": "peak_power_w",
    "power_W": "power_w",
}


class RenamedKeys(dict[str, Any]):
    """A dict with the new keys; an old key still reads (``d["torque_N_m"]``), with a deprecation warning.

    Only the new keys are stored (iteration, ``json.dumps`` and ``==`` see those).
    """

    def __init__(self, data: Mapping[str, Any], where: str) -> None:
        super().__init__(data)
        self._where = where

    def __missing__(self, key: str) -> Any:
        new = OLD_KEYS.get(key)
        if new is None or new not in self:
            raise KeyError(key)
        deprecated(f"{self._where}[{key!r}]", f"{self._where}[{new!r}]", stacklevel=4)
        return self[new]
