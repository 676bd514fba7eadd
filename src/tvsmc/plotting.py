"""Figures: the ideal sliding responses (Fig. 1 of the paper) and closed-loop results.

All functions return ``(fig, axes)`` and never call ``plt.show``; saving goes through
:func:`save_figure`, which writes atomically.
"""

from __future__ import annotations

import os
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ._io import atomic_write  # noqa: E402

__all__ = ["plot_ideal", "save_figure"]


def save_figure(fig, path: str | os.PathLike, dpi: int = 130) -> None:
    """Save ``fig`` to ``path`` (format from the suffix) atomically."""
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, bbox_inches="tight"))


def plot_ideal(forcings: Sequence, labels: Sequence[str], T: float = 1.0, zoom: float | None = None):
    """e(t) and f(t) of ideal sliding motions, with a magnified view of e near tf.

    Parameters
    ----------
    forcings : sequence of ForcingFunction
        Scalar (one-joint) forcing functions.
    labels : sequence of str
    T : float
        Horizon [s].
    zoom : float, optional
        Half-width of the magnified window around the largest tf (default 0.1 T).
    """
    t = np.linspace(0.0, T, 2001)
    fig, axes = plt.subplots(3, 1, figsize=(7, 8.5), constrained_layout=True)
    tfs = [float(np.max(getattr(fn, "tf", T))) for fn in forcings]
    for fn, lab in zip(forcings, labels):
        axes[0].plot(t, fn.error(t), label=lab)
        axes[1].plot(t, fn.value(t), label=lab)
    tz = max(tfs)
    half = zoom if zoom is not None else 0.1 * T
    tzoom = np.linspace(max(tz - half, 0.0), min(tz + half, T), 2001)
    for fn, lab in zip(forcings, labels):
        axes[2].plot(tzoom, fn.error(tzoom), label=lab)
    axes[2].axvline(tz, color="k", lw=0.8, ls=":")
    axes[0].set_ylabel("e(t) [rad]")
    axes[1].set_ylabel("f(t) [rad/s]")
    axes[2].set_ylabel("e(t) near tf [rad]")
    axes[2].set_xlabel("t [s]")
    axes[0].set_title("Ideal sliding motion e' = -c e + f(t)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return fig, axes
