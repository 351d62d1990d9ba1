"""The one plotting helper of aquarom: figures without pyplot's global state, saved atomically.

Library code never calls ``matplotlib.use`` and never imports :mod:`matplotlib.pyplot`
at import time. :func:`subplots` builds a :class:`matplotlib.figure.Figure` directly
(the object-oriented API), so it works the same headless, in a notebook, in a thread or
under a user's own backend, and no figure leaks into pyplot's list of open figures.
:func:`save_figure` writes through :func:`aquarom.dataio.atomic_path`, so a figure file
is never seen half-written, and the file's suffix picks the format.

Importing this module does not import matplotlib; :func:`subplots` does.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from .dataio import atomic_path

if TYPE_CHECKING:  # pragma: no cover - annotations only; matplotlib is imported when a figure is made
    from matplotlib.figure import Figure

__all__ = ["subplots", "save_figure", "FIGURE_DPI"]

#: Resolution of saved figures [dots per inch].
FIGURE_DPI = 120


def subplots(
    nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] = (7.0, 4.5), **kwargs: Any
) -> tuple[Figure, Any]:
    """``(fig, axes)`` like :func:`matplotlib.pyplot.subplots`, without pyplot.

    ``figsize`` is in inches; the other keywords go to :meth:`matplotlib.figure.Figure.subplots`
    (``sharex``, ``gridspec_kw``, ``squeeze``, ...). The figure uses the constrained layout
    unless ``layout=`` says otherwise.
    """
    from matplotlib.figure import Figure

    layout = kwargs.pop("layout", "constrained")
    dpi = kwargs.pop("dpi", None)
    fig = Figure(figsize=figsize, layout=layout, dpi=dpi)
    axes = fig.subplots(nrows, ncols, **kwargs)
    return fig, axes


def save_figure(fig: Any, path: str | Path, *, dpi: int = FIGURE_DPI, tight: bool = True) -> Path:
    """Save ``fig`` to ``path`` atomically (format from the suffix) and return the path.

    A figure made with :mod:`matplotlib.pyplot` is closed after saving, so loops that make
    many figures do not accumulate them.
    """

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight" if tight else None, format=path.suffix.lstrip(".") or "png")
    _close_if_pyplot(fig)
    return path


def _close_if_pyplot(fig: Any) -> None:
    import sys

    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None and getattr(fig, "number", None) is not None and plt.fignum_exists(fig.number):
        plt.close(fig)
