"""One look for Figs. 1-9: sizes at a journal's print widths, the same fonts everywhere.

Every figure is built at the size it is printed: one column (:data:`COLUMN_IN`, 8.6 cm) for
the single-panel figures (Figs. 1-3, 6, 7, 9), two columns (:data:`PAGE_IN`, 17.8 cm) for the
rows of pictures (Figs. 4, 5, 8).  At that size the text is :data:`FONT_PT` pt (axis labels,
titles) and :data:`SMALL_PT` pt (ticks, legends, annotations, captions), whatever the scene.
"""

from __future__ import annotations

import functools
import textwrap

COLUMN_IN = 3.4  # single journal column [in] (8.6 cm)
PAGE_IN = 7.0  # two columns [in] (17.8 cm)
FONT_PT = 8.0
SMALL_PT = 7.0

RC = {
    "font.size": FONT_PT,
    "axes.titlesize": FONT_PT,
    "axes.labelsize": FONT_PT,
    "xtick.labelsize": SMALL_PT,
    "ytick.labelsize": SMALL_PT,
    "legend.fontsize": SMALL_PT,
    "legend.title_fontsize": SMALL_PT,
    "figure.titlesize": FONT_PT,
    "axes.linewidth": 0.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.minor.width": 0.5,
    "ytick.minor.width": 0.5,
    "xtick.major.size": 3.0,
    "ytick.major.size": 3.0,
    "xtick.minor.size": 1.8,
    "ytick.minor.size": 1.8,
    "lines.linewidth": 1.0,
    "lines.markersize": 4.0,
    "legend.handlelength": 1.8,
    "legend.borderaxespad": 0.3,
    "legend.labelspacing": 0.3,
    "axes.titlepad": 3.0,
}


def styled(build):
    """Decorator: build the figure inside the shared rc settings (fonts are fixed when each
    artist is made, so the saved figure keeps them).

    Parameters
    ----------
    build : callable
        A function that builds and returns a figure.

    Returns
    -------
    callable
        ``build`` run inside ``matplotlib.pyplot.rc_context(RC)``, same signature and result.
    """

    @functools.wraps(build)
    def wrapper(*args, **kwargs):
        import matplotlib.pyplot as plt

        with plt.rc_context(RC):
            return build(*args, **kwargs)

    return wrapper


def wrap(text: str, width_in: float, fontsize: float = SMALL_PT) -> str:
    """``text`` broken into lines that fit ``width_in`` inches at ``fontsize`` points.

    Parameters
    ----------
    text : str
        The text.
    width_in : float
        Width available, in inches.
    fontsize : float
        Font size, in points (a character taken as 0.53 of it wide; at least 20 per line).

    Returns
    -------
    str
        ``text`` with newlines between the lines.
    """
    per_line = max(20, int(width_in * 72.0 / (0.53 * fontsize)))
    return "\n".join(textwrap.wrap(text, per_line, break_on_hyphens=False))


def caption(fig, text: str, width_in: float | None = None):
    """A caption under the figure (wrapped to its width, grey, :data:`SMALL_PT` pt).  It is
    placed below the canvas; saving with ``bbox_inches='tight'`` takes it in.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    text : str
        The caption.
    width_in : float, optional
        Width to wrap to, in inches (default: the figure's width).

    Returns
    -------
    matplotlib.text.Text
        The caption's text artist.
    """
    w = width_in or fig.get_figwidth()
    return fig.text(0.5, -0.01, wrap(text, w), ha="center", va="top", fontsize=SMALL_PT, color="0.25", linespacing=1.25)
