"""Figures: the ideal sliding responses (Fig. 1 of the paper), closed-loop results, the circle.

All functions return ``(fig, axes)`` and never call ``plt.show``; saving goes through
:func:`save_figure`, which writes atomically. Importing this module does not choose a
matplotlib backend (a notebook keeps its own); the command line picks Agg.
"""

from __future__ import annotations

import os
from typing import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backend_bases import FigureCanvasBase

from ._io import atomic_write

__all__ = ["plot_ideal", "plot_results", "plot_circle", "save_figure", "save_figures"]


def figure_format(path: str | os.PathLike) -> str:
    """The image format named by ``path``'s suffix; ``ValueError`` if matplotlib cannot write it."""
    fmt = os.path.splitext(os.fspath(path))[1].lstrip(".").lower()
    supported = FigureCanvasBase.get_supported_filetypes()
    if fmt not in supported:
        raise ValueError(f"figure file {os.fspath(path)!r} has suffix {('.' + fmt) if fmt else '(none)'}: "
                         f"must be one of {', '.join('.' + k for k in sorted(supported))}")
    return fmt


def save_figure(fig, path: str | os.PathLike, dpi: int = 130) -> None:
    """Save ``fig`` to ``path`` atomically, in the format its suffix names."""
    fmt = figure_format(path)
    atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight"))


def save_figures(fig, paths: Sequence[str | os.PathLike], dpi: int = 130) -> None:
    """Save ``fig`` to each of ``paths`` as :func:`save_figure` does, its layout computed once for all.

    Each save computes a constrained layout again: a PNG and a PDF of one figure computed it
    twice. Here it is computed once, at the saving dpi, and kept for the saves (the same PNG
    bytes; saving the paper's figures 1.2x faster, ``benchmarks/bench_reproduce.py``); the
    figure's own layout engine is back afterwards.
    """
    for path in paths:
        figure_format(path)   # a bad suffix is named before anything is drawn
    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    engine = fig.get_layout_engine()
    if engine is not None and not isinstance(engine, PlaceHolderLayoutEngine):
        old_dpi = fig.dpi
        fig.set_dpi(dpi)
        try:
            engine.execute(fig)
        finally:
            fig.set_dpi(old_dpi)
        fig.set_layout_engine("none")
    try:
        for path in paths:
            save_figure(fig, path, dpi)
    finally:
        if engine is not None:
            fig.set_layout_engine(engine)


def _mark_times(ax, times, label: bool) -> None:
    """Dotted vertical lines at the terminal times, one legend entry ('tf = 0.6 / 0.8 s (dotted)')."""
    text = "tf = " + " / ".join(f"{t:.4g}" for t in times) + " s (dotted)"
    for k, t in enumerate(times):
        ax.axvline(t, color="0.3", lw=0.9, ls=":", label=(text if label and k == 0 else None), zorder=1)


def plot_ideal(forcings: Sequence, labels: Sequence[str], T: float = 1.0, zoom: float | None = None,
               title: str | None = None):
    """e(t) and f(t) of ideal sliding motions, with a magnified view of e near tf (the paper's Fig. 1).

    Parameters
    ----------
    forcings : sequence of ForcingFunction
        Scalar (one-joint) forcing functions.
    labels : sequence of str
        Legend entry per forcing function (give units, e.g. ``"tn = 0.2 s"``).
    T : float
        Horizon [s].
    zoom : float, optional
        Half-width of the magnified window around the largest tf (default 0.1 T) [s].
    title : str, optional
        Figure title (default: the equation of the ideal motion).

    Returns
    -------
    fig, axes : Figure and ndarray of 3 Axes
        e(t) [rad], f(t) [rad/s], e(t) near tf [mrad]; one legend (top panel), every terminal time
        marked and labelled.
    """
    t = np.linspace(0.0, T, 2001)
    fig, axes = plt.subplots(3, 1, figsize=(7, 8.5), constrained_layout=True)
    tfs = sorted({float(v) for fn in forcings if hasattr(fn, "tf") for v in np.atleast_1d(fn.tf) if v <= T})
    for fn, lab in zip(forcings, labels):
        axes[0].plot(t, fn.error(t), label=lab)
        axes[1].plot(t, fn.value(t), label=lab)
    tz = max(tfs) if tfs else T
    half = zoom if zoom is not None else 0.1 * T
    tzoom = np.linspace(max(tz - half, 0.0), min(tz + half, T), 2001)
    for fn, lab in zip(forcings, labels):
        axes[2].plot(tzoom, 1e3 * np.asarray(fn.error(tzoom)), label=lab)
    for k, ax in enumerate(axes):
        _mark_times(ax, [x for x in tfs if ax is not axes[2] or tzoom[0] <= x <= tzoom[-1]], label=k == 0)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel("t [s]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("e(t) [rad]")
    axes[1].set_ylabel("f(t) [rad/s]")
    axes[2].set_ylabel("e(t) near tf [mrad]")
    axes[2].set_title(f"magnified: t in [{tzoom[0]:.3g}, {tzoom[-1]:.3g}] s", fontsize=9)
    axes[0].legend(fontsize=8)
    fig.suptitle(title if title else "Ideal sliding motion e' = -c e + f(t)", fontsize=10)
    return fig, axes


def _window(t, t_end):
    """Slice of samples with t <= t_end (at least two)."""
    k = int(np.searchsorted(t, t_end * (1 + 1e-12), side="right"))
    return slice(0, max(k, 2))


def _joint_panels(axes_row, t, y, label, t_end, **kw):
    w = _window(t, t_end)
    for j, ax in enumerate(axes_row):
        ax.plot(t[w], y[w, j], label=label, **kw)


def _counts_rad(res) -> float | None:
    """One encoder count [rad] of the run's hardware, if it has an encoder."""
    hw = getattr(res, "config", {}).get("hardware") if isinstance(getattr(res, "config", None), dict) else None
    cpr = getattr(hw, "counts_per_rev", None)
    return 2 * np.pi / cpr if cpr else None


def plot_results(results: Sequence, labels: Sequence[str], t_torque: float = 0.2, t_error: float = 1.0,
                 title: str | None = None, tf: Sequence[float] = (), nominal: str | None = None,
                 case_tf: Sequence[float | None] | None = None):
    """Closed-loop responses in the paper's layout, plus a magnified view of the final error.

    Rows: e1, e2 over [0, t_error]; u1, u2 over [0, t_torque]; sigma1, sigma2 over [0, t_error]
    (for more than three joints the layout is transposed: a row of four panels per joint);
    e1, e2 in mrad after convergence: each case from its own terminal time (``case_tf``; a case
    without one from the smallest tf, else over the last 40 %), scaled to +-max(6 counts, 1.5 x
    the largest |e| shown) with dashed lines at +-1 encoder count, where the few-count residual
    of the hardware loop is visible. Both legends name the same terminal times.

    Parameters
    ----------
    results : sequence of SimulationResult
        Runs of n-joint arms, arrays of shape (n_steps, n): one column of panels per joint.
    labels : sequence of str
        Legend entry per run.
    t_torque : float
        Torques are drawn over [0, t_torque] s (default 0.2, as in the paper).
    t_error : float
        Errors and sigma are drawn over [0, t_error] s (default 1).
    title : str, optional
    tf : sequence of float
        Terminal times [s] to mark (dotted, labelled) in the error, sigma and magnified panels.
    nominal : str, optional
        The label of the nominal case; its legend entry says "(nominal)".
    case_tf : sequence of float or None, optional
        Per result, the time after which its magnified error is drawn (its terminal time).

    Returns
    -------
    fig, axes : Figure and ndarray of Axes, shape (4, n)
    """
    if len(results) != len(labels):
        raise ValueError(f"plot_results: {len(results)} results but {len(labels)} labels")
    n = results[0].e.shape[1] if results else 2
    if n <= 3:  # the paper's layout: a column of panels per joint
        fig, axes = plt.subplots(4, n, figsize=(5 * n, 11), constrained_layout=True, squeeze=False)
    else:  # 6- and 7-joint arms: a row per joint, so that every panel keeps a legible size
        fig, grid = plt.subplots(n, 4, figsize=(15, 2.4 * n + 1), constrained_layout=True, squeeze=False)
        axes = grid.T  # axes[quantity, joint] either way
    t_end = min([t_error] + [float(r.t[-1]) for r in results]) if results else t_error
    tf = sorted({float(x) for x in tf if x <= t_end * (1 + 1e-12)})
    z0 = min(tf[0] if tf else 0.6 * t_end, 0.8 * t_end)  # the magnified window: from the first tf
    starts = list(case_tf) if case_tf is not None else [None] * len(results)
    if len(starts) != len(results):
        raise ValueError(f"plot_results: {len(results)} results but {len(starts)} case_tf")
    shown_max = np.zeros(n)
    for res, lab, start in zip(results, labels, starts):
        lab = f"{lab} (nominal)" if nominal is not None and lab == nominal else lab
        _joint_panels(axes[0], res.t, res.e, lab, t_error)
        _joint_panels(axes[1], res.t, res.u, lab, t_torque)
        sv = res.diagnostics.get("sigma", res.diagnostics.get("s"))  # laws without sigma: their s, or none
        if sv is not None:
            _joint_panels(axes[2], res.t, sv, lab, t_error)
        a = z0 if start is None else max(z0, float(start))  # each case after its own convergence
        w = (res.t >= a - 1e-12) & (res.t <= t_end * (1 + 1e-12))
        for j, ax in enumerate(axes[3]):
            ax.plot(res.t[w], 1e3 * res.e[w, j], label=lab)
            if np.any(w):
                shown_max[j] = max(shown_max[j], float(np.max(np.abs(res.e[w, j]))))
    count = _counts_rad(results[0]) if results else None
    # the magnified panels show the residual: +-max(6 counts, 1.1 x the largest |e| drawn): nothing clipped
    for j, ax in enumerate(axes[3]):
        half = 1e3 * max(6 * (count or 0.0), 1.1 * shown_max[j], 1e-3)
        ax.set_ylim(-half, half)
        ax.set_xlim(z0, t_end)
    for j in range(n):
        axes[0, j].set_ylabel(f"e{j + 1} [rad]")
        axes[1, j].set_ylabel(f"u{j + 1} [N m]")
        axes[2, j].set_ylabel(f"sigma{j + 1} [rad/s]")
        axes[3, j].set_ylabel(f"e{j + 1} [mrad]")
        at_end = [x for x in tf if x >= t_end * (1 - 1e-9)]
        axes[3, j].set_title("e after each case's tf, magnified" + (f" (tf = {at_end[0]:.3g} s: end of run)"
                             if at_end and case_tf is not None else ""), fontsize=9)
        if count is not None:
            for sgn in (1, -1):
                axes[3, j].axhline(sgn * 1e3 * count, color="0.4", lw=0.8, ls="--",
                                   label="+-1 encoder count" if sgn > 0 else None)
        for i in range(4):
            axes[i, j].set_xlabel("t [s]")
            axes[i, j].grid(True, alpha=0.3)
            axes[i, j].axhline(0.0, color="k", lw=0.6)
            if i != 1:  # the magnified panels only within their window
                _mark_times(axes[i, j], tf, label=(i == 0 and j == 0) or (i == 3 and j == 0))
    if results:
        axes[0, 0].legend(fontsize=8)
        if count is not None or tf:
            handles = [h for h, lab in zip(*axes[3, 0].get_legend_handles_labels())
                       if lab.startswith("+-1") or lab.endswith("(dotted)")]
            axes[3, 0].legend(handles=handles, fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig, axes


def plot_circle(results: Sequence, labels: Sequence[str], reference, l1: float, l2: float,
                t_torque: float = 0.2, t_error: float = 1.5, title: str | None = None,
                transient: float | None = None, threshold: float | None = None):
    """Circular-path runs: tip paths with the desired circle, contour error, joint errors, torques.

    Parameters
    ----------
    results : sequence of SimulationResult
    labels : sequence of str
    reference : CircleReference
        Gives the desired circle and the contour error.
    l1, l2 : float
        Link lengths [m] for the forward kinematics.
    t_torque, t_error : float
        Time windows [s] of the torque and joint-error panels.
    title : str, optional
    transient : float, optional
        End of the transient [s] (``metrics.contour_after``): a dotted line in the contour panel.
    threshold : float, optional
        The claim's bound on the contour error after the transient [m]: a dashed line.

    Returns
    -------
    fig, axes : Figure and ndarray of Axes, shape (3, 2)
        Row 0: tip paths in the vertical plane (x, y) and contour error against time;
        row 1: e1, e2; row 2: u1, u2.
    """
    from .trajectories import two_link_fk

    fig, axes = plt.subplots(3, 2, figsize=(10, 10), constrained_layout=True)
    th = np.linspace(0.0, 2 * np.pi, 721)
    xc, yc = reference.center
    ax = axes[0, 0]
    ax.plot([0.0], [0.0], "k^", ms=6, label="joint 1 (base)")
    for res, lab in zip(results, labels):
        tip = two_link_fk(res.q, l1, l2)
        line, = ax.plot(tip[:, 0], tip[:, 1], label=lab, lw=1.0, alpha=0.85)
        ax.plot(tip[0, 0], tip[0, 1], "o", color=line.get_color(), ms=4)
        axes[0, 1].semilogy(res.t, np.maximum(reference.contour_error(tip), 1e-7), label=lab, lw=1.0)
    # the desired circle on top of the paths (they lie on it after the transient)
    ax.plot(xc + reference.radius * np.cos(th), yc + reference.radius * np.sin(th), color="k", ls=(0, (4, 3)),
            lw=1.3, label="desired circle", zorder=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("tip path (o: start)", fontsize=9)
    axes[0, 1].set_xlabel("t [s]")
    axes[0, 1].set_ylabel("contour error [m]")
    if transient is not None:
        axes[0, 1].axvline(transient, color="0.3", lw=0.9, ls=":", label=f"end of transient ({transient:g} s)")
    if threshold is not None:
        axes[0, 1].axhline(threshold, color="r", lw=0.9, ls="--", label=f"claim: < {threshold * 1e3:g} mm after it")
    for res, lab in zip(results, labels):
        _joint_panels(axes[1], res.t, res.e, lab, t_error)
        _joint_panels(axes[2], res.t, res.u, lab, t_torque)
    for j in range(2):
        axes[1, j].set_ylabel(f"e{j + 1} [rad]")
        axes[2, j].set_ylabel(f"u{j + 1} [N m]")
        for i in (1, 2):
            axes[i, j].set_xlabel("t [s]")
            axes[i, j].axhline(0.0, color="k", lw=0.6)
    for a in axes.flat:
        a.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    if results:
        axes[0, 1].legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig, axes
