"""Moved to :mod:`aquarom.console` (core, below the families' CLI modules); re-exported here."""

from __future__ import annotations

from ..console import (
    PLOT_SUFFIXES,
    TABLE_SUFFIXES,
    VIDEO_SUFFIXES,
    JsonFlag,
    PlotOption,
    SetOption,
    check_output,
    emit_json,
    err,
    out,
    output_option,
    print_table,
    progress,
    video_suffixes,
)

__all__ = [
    "JsonFlag",
    "PlotOption",
    "SetOption",
    "PLOT_SUFFIXES",
    "TABLE_SUFFIXES",
    "VIDEO_SUFFIXES",
    "check_output",
    "output_option",
    "video_suffixes",
    "emit_json",
    "print_table",
    "progress",
    "err",
    "out",
]
