"""Checks of written figures that fail when the figure is wrong (helpers for the figure tests).

* :func:`check_png` decodes the file (matplotlib's PNG reader) and checks its pixel size against
  the Figure's own size at the dpi of :func:`tvsmc.plotting.save_figure` (tight bounding box:
  within 25 %), that it is not blank (enough non-white pixels, pixel variance) and, optionally,
  that lines of given colours are drawn (the data, not only the axes and the text).
* :class:`FigureSpy` records the Figure object of every :func:`tvsmc.plotting.save_figure` call
  (the one route every writer of the package takes), so that a test can check the plotted data:
  its axes, lines and labels.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.colors as mcolors
import matplotlib.image as mimage
import numpy as np

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
DPI = 130  # tvsmc.plotting.save_figure's default


def check_png(path, fig=None, colours=(), dpi: float = DPI) -> np.ndarray:
    """Decode the PNG at ``path`` and check it is a real figure; return the RGB array (H, W, 3).

    Parameters
    ----------
    fig : matplotlib.figure.Figure, optional
        The saved Figure: the image must be its size at ``dpi`` (tight bounding box: 0.75-1.25).
    colours : sequence of matplotlib colours
        Each must cover at least 200 pixels (within 0.03 per channel): the lines are drawn.
    """
    path = Path(path)
    assert path.read_bytes()[:8] == PNG_MAGIC, f"{path} is not a PNG"
    img = mimage.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4), img.shape
    rgb = img[..., :3].astype(float)
    h, w = rgb.shape[:2]
    assert w >= 300 and h >= 200, (w, h)
    if fig is not None:
        fw, fh = fig.get_size_inches() * dpi
        assert 0.75 <= w / fw <= 1.25 and 0.75 <= h / fh <= 1.25, ((w, h), (fw, fh))
    ink = rgb.min(axis=2) < 0.9                      # not white
    assert 0.01 < ink.mean() < 0.7, f"{path}: {ink.mean():.3%} of the pixels are not white"
    assert rgb.std() > 0.05, f"{path}: pixel standard deviation {rgb.std():.3g}: a blank image"
    for c in colours:
        target = np.array(mcolors.to_rgb(c))
        hits = int((np.abs(rgb - target).max(axis=2) < 0.03).sum())
        assert hits >= 200, f"{path}: colour {c} covers {hits} pixels: its line is not drawn"
    return rgb


def data_lines(ax):
    """The labelled data lines of an axes (no reference lines such as axhline/axvline, no helpers)."""
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("_") and len(ln.get_xdata()) > 2]


class FigureSpy:
    """Record ``(figure, path)`` of every ``tvsmc.plotting.save_figure`` call (while patched)."""

    def __init__(self, monkeypatch) -> None:
        from tvsmc import plotting

        self.saved: list = []
        original = plotting.save_figure

        def spy(fig, path, *args, **kwargs):
            self.saved.append((fig, Path(path)))
            return original(fig, path, *args, **kwargs)

        monkeypatch.setattr(plotting, "save_figure", spy)

    def figure(self, path):
        """The Figure saved to ``path`` (exactly one)."""
        figs = [f for f, p in self.saved if p == Path(path)]
        assert len(figs) == 1, (path, [str(p) for _, p in self.saved])
        return figs[0]


def check_comparison_figure(folder, name: str, spy: FigureSpy, data: dict, n_joints: int) -> None:
    """``<name>.png`` / ``.pdf`` of ``tvsmc compare`` are real figures with every law's curve drawn;
    the Figure's error panels (first row) hold one line per law, legend = the table's labels, all
    from the same e(0) != 0, and each tuned law's plotted error stays inside 5 % of |e(0)| after
    the settling time (5 %) that the table (``data``, metrics.json) reports for it."""
    folder = Path(folder)
    assert (folder / f"{name}.pdf").read_bytes()[:5] == b"%PDF-"
    fig = spy.figure(folder / f"{name}.png")
    labels = [law["label"] for law in data["laws"]]
    check_png(folder / f"{name}.png", fig, colours=[f"C{k}" for k in range(min(len(labels), 10))])
    axes = np.array(fig.axes).reshape(3, n_joints)
    for j in range(n_joints):
        lines = data_lines(axes[0, j])
        # a law that cannot be tuned to the target keeps its label and says why: "CT (no gain settles ...)"
        assert [ln.get_label().split(" (")[0] for ln in lines] == labels, j
        e0 = lines[0].get_ydata()[0]
        assert abs(e0) > 1e-3, (j, e0)
        for ln, law in zip(lines, data["laws"]):
            t, e = np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata())
            assert t[0] == 0.0 and abs(e[0] - e0) <= 1e-12 * abs(e0), (law["label"], j)
            ts = law["joints"][j]["settling_time"]
            if law["tuned"] and ts is not None and ts < t[-1]:
                assert np.abs(e[t > ts + 1e-9]).max() <= 0.05 * abs(e0) * (1 + 1e-9), (law["label"], j, ts)
