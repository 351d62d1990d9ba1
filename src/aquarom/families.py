"""The robot families of aquarom, and every model each one offers (the registry the contract test runs).

One name per family, everywhere: the package ``aquarom.<name>``, the CLI group
``aquarom <name>``, the reproduction target ``aquarom reproduce <name>``, and the
prefix of its model ids (``info["model"] == "<name>.<model>"``). Each family lists
its models in ``aquarom.<name>.catalog.MODELS`` (``{id: ModelSpec}``); this module
reaches them by import path, so importing it imports no model.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field

from .contract import ModelSpec
from .refs import AQUA, QUADRUPED, TRIDENT, Paper

__all__ = ["Family", "FAMILIES", "models", "family_of"]


@dataclass(frozen=True)
class Family:
    """One robot family.

    Attributes
    ----------
    name: the one name (package, CLI group, reproduction target, model-id prefix).
    paper: the paper it implements.
    description: one line.
    deprecated_names: old spellings still accepted for one release (CLI groups, targets, ids).
    """

    name: str
    paper: Paper
    description: str
    deprecated_names: tuple[str, ...] = field(default_factory=tuple)

    @property
    def package(self) -> str:
        """The family's package, ``aquarom.<name>``."""
        return f"aquarom.{self.name}"

    @property
    def catalog(self) -> str:
        """The module holding the family's model catalog, ``aquarom.<name>.catalog``."""
        return f"aquarom.{self.name}.catalog"

    def models(self) -> dict[str, ModelSpec]:
        """``{model id: ModelSpec}`` (imports the family's catalog, not its compiled kernels)."""
        specs = importlib.import_module(self.catalog).MODELS
        for key, spec in specs.items():
            if key != spec.id or not key.startswith(self.name + "."):
                raise ValueError(f"{self.catalog}: model {key!r} must be '{self.name}.<model>' and match its spec")
        return dict(specs)


FAMILIES: dict[str, Family] = {
    f.name: f
    for f in (
        Family("aqua", AQUA, "AQUA six-flipper robot: per-axis attitude model, characterisation, fitting to IMU logs"),
        Family(
            "swimmer",
            TRIDENT,
            "Trident N-link swimmer: slender-cylinder and potential-flow models, gaits",
            deprecated_names=("swim", "trident"),
        ),
        Family(
            "quadruped",
            QUADRUPED,
            "Seabed quadruped with 5R legs: kinematics, soil, actuators, joint loop, multibody gait",
            deprecated_names=("leg", "seabed", "actuator", "joint"),
        ),
    )
}


def models() -> dict[str, ModelSpec]:
    """Every model of every family, by id."""
    out: dict[str, ModelSpec] = {}
    for fam in FAMILIES.values():
        out.update(fam.models())
    return out


def family_of(model_id: str) -> Family:
    """The family a ``family.model`` id belongs to."""
    name = model_id.partition(".")[0]
    try:
        return FAMILIES[name]
    except KeyError:
        raise KeyError(f"no family {name!r}; known: {', '.join(FAMILIES)}") from None
