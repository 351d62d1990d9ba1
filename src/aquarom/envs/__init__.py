"""Gymnasium environments of aquarom's models (needs the ``envs`` extra: ``pip install aquarom[envs]``).

:func:`register_envs` registers them under the ``aquarom/`` namespace (``aquarom/TridentSwim-v0``,
with the vector entry point :class:`~aquarom.envs.swimmer.TridentSwimVector`).
"""

from __future__ import annotations

__all__ = ["register_envs"]


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent)."""
    import gymnasium

    if "aquarom/TridentSwim-v0" not in gymnasium.registry:
        gymnasium.register(
            "aquarom/TridentSwim-v0",
            entry_point="aquarom.envs.swimmer:TridentSwimEnv",
            vector_entry_point="aquarom.envs.swimmer:TridentSwimVector",
            max_episode_steps=1000,
        )
