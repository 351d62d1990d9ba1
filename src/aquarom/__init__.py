"""aquarom: fast, validated reduced-order models of underwater robot locomotion.

Robot families (one subpackage per paper):

* :mod:`aquarom.aqua` -- AQUA six-flipper robot, per-axis attitude model
  (Giguere, Prahacs & Dudek): simulate, characterise, fit to IMU logs.
* :mod:`aquarom.swimmer` -- Trident N-link swimmer: slender-cylinder and potential-flow models,
  gaits, motor limits, compiled batch simulation.
* :mod:`aquarom.quadruped` -- seabed-walking quadruped with 5R legs (Pérez Bayas et al.):
  leg kinematics, seabed contact and penetration, actuator sizing, PWM map, PID joint loop;
  :mod:`aquarom.quadruped.multibody` -- the whole robot walking in MuJoCo with the soil law.

Shared machinery beside them:

* :mod:`aquarom.params` -- frozen, self-validating parameter dataclasses, presets.
* :mod:`aquarom.results` -- :class:`~aquarom.results.SimResult` (one run) and
  :class:`~aquarom.results.BatchResult` (many), what was run and how it went; a failed run's
  :class:`~aquarom.results.Reason`.
* :mod:`aquarom.integrate` -- integrators, separate from the models, chosen by a solver options
  object (``Dopri5``, ``ScipyIVP``, ``FixedStep``); the one numba policy for compiled kernels.
* :mod:`aquarom.contract` -- the family contract's checks; :mod:`aquarom.families` -- every family
  and model (``docs/conventions.md``); :mod:`aquarom.claims` -- reproduction claims and their registries.
* :mod:`aquarom.metrics` -- fit %, RMSE, step-response metrics.
* :mod:`aquarom.dataio` -- CSV/Parquet logs against documented schemas.
* :mod:`aquarom.reproduce` -- the papers' claims beside ours (``aquarom reproduce``).
* :mod:`aquarom.sweeps` -- N-D parameter sweeps of any model: executors, resumable stores, heat maps.
* :mod:`aquarom.optimize` -- Nelder-Mead / CMA-ES on any model's metric; the hardware-in-the-loop trial store.

To cite aquarom and the papers: :func:`citation` (``aquarom cite``).

Importing :mod:`aquarom` imports no model, no plotting and no compiler.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .errors import AquaromError, DataFormatError, IntegrationError, ParameterError, WorkspaceError
from .params import Params, param
from .refs import citation
from .results import BatchResult, Reason, SimResult

try:
    __version__ = version("aquarom")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "__version__",
    "AquaromError",
    "DataFormatError",
    "IntegrationError",
    "ParameterError",
    "WorkspaceError",
    "Params",
    "param",
    "SimResult",
    "BatchResult",
    "Reason",
    "citation",
]
