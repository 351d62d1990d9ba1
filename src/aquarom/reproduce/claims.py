"""Moved to :mod:`aquarom.claims` (core, so families can register claims); re-exported here."""

from __future__ import annotations

from ..claims import Claim, ClaimStatus, compare_exact, compare_number, compare_range, inconsistent

__all__ = ["Claim", "compare_number", "compare_range", "compare_exact", "inconsistent", "ClaimStatus"]
