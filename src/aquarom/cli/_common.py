"""Moved to :mod:`aquarom.console` (core, below the families' CLI modules); re-exported here."""

from __future__ import annotations

from ..console import JsonFlag, PlotOption, SetOption, emit_json, err, out, print_table, progress

__all__ = ["JsonFlag", "PlotOption", "SetOption", "emit_json", "print_table", "progress", "err", "out"]
