"""The report's figures, after figures 5-8 and 10 of Cederborg & Oudeyer (2013).

The paper judges its learner largely by looking: the demonstrations of each found
group drawn in every candidate framing (a task looks coherent only in its own
framing, figs. 5 and 7), the membership of each demonstration in each group
(fig. 8), and the reproductions of each task next to what was asked (figs. 6
and 10). These functions draw the same views from plain arrays so that a run of
the study can be inspected at a glance, plus three views the paper does not
have: the policy-distance matrices the grouping works from, the projected speech
and gesture contexts, and every context dimension against the true task (which
dimensions could tell which tasks apart).

Every function writes one PNG and returns its path. The file is written to a
temporary name in the target folder and moved over the target in one
``os.replace``, so a reader (or a crash) never sees half a figure. Figures are
built on :class:`matplotlib.figure.Figure` with the Agg canvas and a fixed style
(matplotlib defaults plus the settings below), so they neither touch nor depend on
pyplot's global state, and the same inputs give the same bytes (the PNG carries no
software or date metadata), in whichever process they are drawn: every function is
:func:`gavagai.parallel.deferrable`, so a run draws its figures in worker processes.
The large grids (groups, distances, context, reproductions) are laid out by fixed
margins and the others by constrained layout run once; a figure costs about a
second of CPU, not several.

Spatial coordinates are paper units in the robot frame (x to the right, y away
from the robot) unless a panel says it shows another framing.
"""

from __future__ import annotations

import functools
import gc
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib as mpl
import matplotlib.style
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import LogNorm, Normalize, to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gavagai.io import atomic_file
from gavagai.learning.similarity import CHANCE_LEVEL
from gavagai.parallel import deferrable

__all__ = [
    "UNGROUPED",
    "affinity_matrix",
    "context_channels",
    "gesture_projection",
    "group_colour",
    "grouped_demonstrations",
    "label_colours",
    "membership_matrix",
    "reproductions",
    "speech_projection",
]

#: Row name of the demonstrations that no group kept (label -1).
UNGROUPED = "ungrouped"

#: Labels that are not tasks and get fixed neutral colours in every figure.
_NEUTRAL = {UNGROUPED: (0.45, 0.45, 0.45), "test": (0.0, 0.0, 0.0)}
_SUCCESS = "#1a7f37"
_FAILURE = "#c62828"
_OBJECT = "#e07b00"
_BACKGROUND = (0.82, 0.82, 0.82)

# Matplotlib's defaults (not the user's matplotlibrc, so that output is the same
# everywhere) with sizes chosen to stay legible at 100-150 dpi.
_STYLE = {
    "font.family": "DejaVu Sans",
    "font.size": 9.0,
    "axes.titlesize": 9.0,
    "axes.labelsize": 8.5,
    "xtick.labelsize": 7.5,
    "ytick.labelsize": 7.5,
    "legend.fontsize": 8.0,
    "figure.titlesize": 12.0,
    "figure.titleweight": "bold",
    "axes.linewidth": 0.8,
    "image.interpolation": "nearest",
    # A fixed title height: the automatic one measures every y tick label of the
    # axes to dodge an offset text no panel has (a third of a grid's drawing time).
    "axes.titley": 1.0,
    "svg.hashsalt": "gavagai",
}
_PANEL_IN = 2.3  # side of one spatial panel, inches
#: Rows of the grouped-demonstrations figure at most (about 40 inches of groups).
MAX_GROUP_ROWS = 16
_DEFAULT_DPI = 110


def _bad(source, field: str | None, problem: str) -> ValueError:
    """A wrong argument from our own code: a bug, not user input (so no InputError)."""
    return ValueError(": ".join(str(p) for p in (source, field, problem) if p))


# ------------------------------------------------------------------ helpers
def group_colour(g: int) -> tuple[float, float, float]:
    """Colour of inferred group ``g`` (tab10, cycling); ``-1`` is the ungrouped grey."""
    if g < 0:
        return _NEUTRAL[UNGROUPED]
    return tuple(mpl.colormaps["tab10"].colors[g % 10])


def label_colours(labels: Sequence[str]) -> dict[str, tuple[float, float, float]]:
    """One colour per distinct label, the same in every figure given the same label set.

    Task labels are sorted and coloured from tab10 (tab20 beyond ten tasks), so
    task ``a`` is drawn in the same colour in the speech, gesture and context
    figures; ``"test"`` is black and ``"ungrouped"`` grey.
    """
    names = sorted({str(x) for x in labels} - set(_NEUTRAL))
    cmap = mpl.colormaps["tab10" if len(names) <= 10 else "tab20"]
    out = {n: tuple(cmap.colors[i % len(cmap.colors)]) for i, n in enumerate(names)}
    for n in {str(x) for x in labels} & set(_NEUTRAL):
        out[n] = _NEUTRAL[n]
    return out


def _label_order(colours: Mapping[str, object]) -> list[str]:
    """Task labels sorted, then the neutral ones (ungrouped, test) last."""
    return sorted(k for k in colours if k not in _NEUTRAL) + [k for k in _NEUTRAL if k in colours]


def _shades(colour, m: int) -> list[tuple[float, float, float]]:
    """``m`` shades of one colour, darker to lighter, to tell a group's demos apart."""
    c = np.asarray(to_rgb(colour))
    out = []
    for t in np.linspace(-0.35, 0.35, m) if m > 1 else [0.0]:
        s = c * (1 + t) if t < 0 else c + (1 - c) * t
        out.append(tuple(np.clip(s, 0, 1)))
    return out


def _eta_squared(values: np.ndarray, labels: np.ndarray) -> float:
    """Fraction of the variance of ``values`` explained by ``labels`` (one-way ANOVA eta^2).

    ``nan`` when there is nothing to explain (fewer than two labels, or constant values).
    """
    ok = np.isfinite(values)
    values, labels = values[ok], labels[ok]
    uniq = np.unique(labels)
    if len(uniq) < 2:
        return float("nan")
    total = float(np.sum((values - values.mean()) ** 2))
    if total <= 1e-12 * max(1.0, float(np.sum(values**2))):
        return float("nan")
    between = sum(
        float(np.sum(labels == u)) * (float(values[labels == u].mean()) - float(values.mean())) ** 2
        for u in uniq
    )
    return between / total


def _new_figure(width_in: float, height_in: float) -> Figure:
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


#: The smallest panel of a fixed-margin grid (inches).
_MIN_CELL_IN = 1.0


def _grid_figure(
    width_in: float, height_in: float, n_rows: int, n_cols: int, margins: tuple, gaps: tuple
) -> Figure:
    """A figure for a grid of like panels, laid out by fixed margins (inches).

    ``margins`` are (left, right, top, bottom), ``gaps`` (between columns, between
    rows). Constrained layout measured every tick label of every panel twice and
    took a third of the time of the large grids; their panels are alike, so fixed
    margins sized for their labels give the same picture for nothing.
    """
    left, right, top, bottom = margins
    # Long labels widen the margins; the figure grows rather than its panels vanish
    # (matplotlib refuses a left edge right of the right one).
    width_in = max(width_in, left + right + gaps[0] * (n_cols - 1) + _MIN_CELL_IN * n_cols)
    height_in = max(height_in, top + bottom + gaps[1] * (n_rows - 1) + _MIN_CELL_IN * n_rows)
    fig = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(fig)
    cell_w = (width_in - left - right - gaps[0] * (n_cols - 1)) / n_cols
    cell_h = (height_in - top - bottom - gaps[1] * (n_rows - 1)) / n_rows
    fig.subplots_adjust(
        left=left / width_in,
        right=1 - right / width_in,
        top=1 - top / height_in,
        bottom=bottom / height_in,
        wspace=gaps[0] / cell_w,
        hspace=gaps[1] / cell_h,
    )
    return fig


def _suptitle(fig: Figure, text: str, **kwargs) -> None:
    """The figure title, a fixed distance below the top edge (fixed-margin figures)."""
    height = fig.get_size_inches()[1]
    fig.suptitle(text, y=1 - 0.08 / height, va="top", **kwargs)


def _check_png_path(path, source: str) -> Path:
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise _bad(source, "path", f"figures are written as PNG; got {str(path)!r}")
    return path


def _save(fig: Figure, path: Path, dpi: float) -> Path:
    """Write ``fig`` to ``path`` atomically: a temporary file beside it, then ``os.replace``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    # Lay out once, at the saving dpi, then save without a layout engine:
    # ``savefig`` would otherwise draw the whole figure once more (without
    # rendering) only to run the layout. Same positions, so the same bytes.
    fig.set_dpi(dpi)
    if fig.get_layout_engine() is not None:
        fig.get_layout_engine().execute(fig)
        fig.set_layout_engine("none")
    with atomic_file(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi, metadata={"Software": None})
    return path


def _style():
    return matplotlib.style.context(["default", _STYLE])


def _collector_paused(fn: Callable) -> Callable:
    """Draw ``fn``'s figure with Python's cyclic garbage collector paused.

    A figure makes tens of thousands of matplotlib objects, enough to start many
    collections, and each full (oldest-generation) collection scans every object
    the process holds (about 280,000 in a process holding exp2_beyond's run: its
    data, scikit-learn, matplotlib), none of which the figure frees. Paused,
    exp2_beyond's twelve figures drew on two workers in a median 3.81 s against
    4.38 s (0.87; fifteen draws of each, alternating); at N = 1000, whose figures
    are mostly arrays, no gain was visible (docs/results.md, twenty-first
    session). When the function returns, one collection of the youngest
    generation, which holds only what was made meanwhile, frees what the figure
    left in cycles (the collector, on again, would start one at the next
    allocation anyway; this makes it happen here, and only of that generation).
    After an error the traceback holds the figure until a later collection. The
    bytes are the same.
    """

    @functools.wraps(fn)
    def paused(*args, **kwargs):
        if not gc.isenabled():  # the caller's own pause: leave it as it is
            return fn(*args, **kwargs)
        try:
            gc.disable()  # inside the try: an interrupt right after it still re-enables
            return fn(*args, **kwargs)
        finally:
            gc.enable()
            gc.collect(0)

    return paused


def _array(x, source: str, field: str, ndim: int, cols: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as err:
        raise _bad(source, field, f"not a numeric array ({err})") from None
    if a.ndim != ndim or (cols is not None and a.shape[-1] != cols):
        want = f"{ndim}-D" + (f" with {cols} columns" if cols is not None else "")
        raise _bad(source, field, f"expected a {want} array, got shape {a.shape}")
    return a


def _rows(a: np.ndarray, n: int, source: str, field: str) -> np.ndarray:
    if len(a) != n:
        raise _bad(source, field, f"expected {n} rows (one per demonstration), got {len(a)}")
    return a


def _permutation(order, n: int, source: str) -> np.ndarray:
    order = np.asarray(order)
    if order.shape != (n,) or not np.issubdtype(order.dtype, np.integer):
        raise _bad(source, "order", f"expected {n} integer indices, got {order.shape}")
    if not np.array_equal(np.sort(order), np.arange(n)):
        raise _bad(source, "order", "must be a permutation of the demonstration indices")
    return order


def _square_limits(points: np.ndarray, margin: float = 0.08) -> tuple[tuple, tuple]:
    """Limits of a square window around ``points`` (k, 2), so equal-aspect panels match."""
    pts = points[np.all(np.isfinite(points), axis=1)]
    if len(pts) == 0:
        return (-1.0, 1.0), (-1.0, 1.0)
    lo, hi = pts.min(0), pts.max(0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 0.05)
    half *= 1 + margin
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half)


def _box_limits(points: np.ndarray, margin: float = 0.06) -> tuple[tuple, tuple]:
    pts = points[np.all(np.isfinite(points), axis=1)]
    if len(pts) == 0:
        return (-1.0, 1.0), (-1.0, 1.0)
    lo, hi = pts.min(0), pts.max(0)
    pad = np.maximum(hi - lo, 0.1) * margin
    return (lo[0] - pad[0], hi[0] + pad[0]), (lo[1] - pad[1], hi[1] + pad[1])


def _blocks(sorted_labels: Sequence[str]) -> list[tuple[str, int, int]]:
    """Runs of equal consecutive labels: (label, first index, last index + 1)."""
    out: list[tuple[str, int, int]] = []
    for i, lab in enumerate(sorted_labels):
        if out and out[-1][0] == lab:
            out[-1] = (lab, out[-1][1], i + 1)
        else:
            out.append((lab, i, i + 1))
    return out


def _context_panel(ax, data: np.ndarray, members: np.ndarray, colour, lims, what: str) -> None:
    """All demonstrations' context in light grey, the group's members in ``colour``."""
    k = data.shape[1]
    rest = ~members
    if k >= 3:
        ax.scatter(*data[rest, :3].T, s=7, color=_BACKGROUND, depthshade=False)
        ax.scatter(
            *data[members, :3].T,
            s=22,
            color=colour,
            edgecolors="k",
            linewidths=0.4,
            depthshade=False,
        )
        ax.set(xlim=lims[0], ylim=lims[1], zlim=lims[2])
        ax.view_init(elev=22, azim=-58)
        # Only the arrangement of the clouds matters here: tick labels on a small 3-D
        # panel are unreadable and crowd out the points, and without them the ticks
        # and their grid only cost time (a third of the groups figure at N = 1000).
        ax.set(xticks=[], yticks=[], zticks=[])
        ax.set_xlabel(f"{what} 1", fontsize=7, labelpad=-12)
        ax.set_ylabel(f"{what} 2", fontsize=7, labelpad=-12)
        ax.set_zlabel(f"{what} 3", fontsize=7, labelpad=-12)
        return
    x = data[:, 0]
    y = data[:, 1] if k == 2 else np.zeros(len(data))
    ax.scatter(x[rest], y[rest], s=9, color=_BACKGROUND)
    ax.scatter(x[members], y[members], s=24, color=colour, edgecolors="k", linewidths=0.4)
    ax.set_xlim(lims[0])
    ax.set_ylim(lims[1] if k == 2 else (-1, 1))
    ax.set_xlabel(f"{what} 1", fontsize=7)
    if k == 2:
        ax.set_ylabel(f"{what} 2", fontsize=7)
    else:
        ax.set_yticks([])


def _context_limits(data: np.ndarray) -> list[tuple[float, float]]:
    out = []
    for j in range(min(3, data.shape[1])):
        lo, hi = float(np.nanmin(data[:, j])), float(np.nanmax(data[:, j]))
        pad = max(hi - lo, 1e-9) * 0.08
        out.append((lo - pad, hi + pad))
    return out


# ------------------------------------------------------------------ figure 5 / 7
@deferrable
@_collector_paused
def grouped_demonstrations(  # noqa: PLR0913 (keyword-only panels)
    path: str | os.PathLike,
    *,
    framed: Mapping[str, Sequence[np.ndarray]],
    labels: np.ndarray,
    group_framings: Sequence[str | None],
    group_names: Sequence[str],
    objects: np.ndarray,
    speech: np.ndarray,
    starts: np.ndarray | None = None,
    gestures: np.ndarray | None = None,
    title: str = "",
    dpi: float = _DEFAULT_DPI,
    max_groups: int = MAX_GROUP_ROWS,
) -> Path:
    """The found groups, each drawn in every candidate framing, with their contexts (fig. 5/7).

    A task's demonstrations look like one policy only in the framing the task is
    defined in; drawing every group in every framing shows at a glance whether the
    grouping put the right demonstrations together and whether the starred framing
    (the one the learner chose) is the one in which they look alike. The context
    columns show what the learner has to trigger each group from.

    Parameters
    ----------
    path : path ending in ``.png``
    framed : mapping framing name -> N arrays (T_n, d)
        ``framed[f][n]`` is demonstration ``n``'s hand path in framing ``f``; one
        column per key, in order. For ``d > 2`` (e.g. ``"robot+object"``) the first
        two columns are drawn and the column title says so.
    labels : (N,) int
        Inferred group of each demonstration, ``-1`` for none (drawn as a last
        "ungrouped" row).
    group_framings : G framing names (or None)
        The framing the learner chose for each group: starred, with a thick frame.
    group_names : G str
        Row labels, e.g. ``"group 0 (true: a)"``. Groups with no demonstration are
        left out and listed in the figure title.
    objects : (N, 2)
        Object position at the start of each demonstration, robot frame.
    speech : (N, k)
        Projected speech context; the first three components are drawn in 3-D
        (first two in 2-D when ``k < 3``).
    starts : (N, 2), optional
        Hand start of each demonstration, drawn as triangles in the position column.
    gestures : (N, k), optional
        Projected gesture context: an extra column when given.
    title : str
    dpi : float
    max_groups : int
        At most this many groups get a row, the largest (ties: the lower index);
        the title counts the others and their demonstrations. A learner that
        splits 1000 demonstrations into a hundred groups would otherwise draw a
        figure 30,000 pixels tall.

    Returns
    -------
    Path of the written PNG.
    """
    src = "grouped_demonstrations"
    path = _check_png_path(path, src)
    labels, paths, dims = _check_grouping(src, framed, labels, group_framings, group_names)
    objects, speech, starts, gestures = _check_group_contexts(
        src, len(labels), objects, speech, starts, gestures
    )
    rows, empty = _group_rows(src, labels, len(group_names))
    rows, hidden = _largest_rows(src, rows, labels, max_groups)
    contexts: list[tuple[str, np.ndarray]] = [("speech", speech), ("positions", objects)]
    if gestures is not None:
        contexts.append(("gesture", gestures))
    grid = _GroupGrid.of(paths, dims, contexts, objects, starts)

    with _style():
        fig, axes = _group_grid(len(rows), list(paths), contexts, 0.2 if hidden else 0.0)
        for r, g in enumerate(rows):
            label = UNGROUPED if g < 0 else str(group_names[g])
            chosen = group_framings[g] if g >= 0 else None
            grid.draw_row(
                axes[r], r, r == len(rows) - 1, labels == g, group_colour(g), chosen, label
            )
        head = title or "Demonstrations grouped by the learner"
        sub = (
            "each group in every framing, one window per column (scale on the bottom row); "
            "★ = framing chosen for the group; ● = start"
        )
        if empty:
            sub += f"; empty groups not shown: {', '.join(str(g) for g in empty)}"
        if hidden:
            n_hidden = int(np.isin(labels, hidden).sum())
            sub += (
                f"\n{len(hidden)} smaller groups not shown ({n_hidden} demonstrations; "
                f"the {max_groups} largest are)"
            )
        _suptitle(fig, f"{head}\n{sub}", fontsize=11)
        return _save(fig, path, dpi)


def _check_group_contexts(src, n: int, objects, speech, starts, gestures) -> tuple:
    """The per-demonstration context arrays, checked: (N, 2), (N, k), optional ones None."""
    objects = _rows(_array(objects, src, "objects", 2, 2), n, src, "objects")
    speech = _rows(_array(speech, src, "speech", 2), n, src, "speech")
    if starts is not None:
        starts = _rows(_array(starts, src, "starts", 2, 2), n, src, "starts")
    if gestures is not None:
        gestures = _rows(_array(gestures, src, "gestures", 2), n, src, "gestures")
    return objects, speech, starts, gestures


def _group_rows(src, labels: np.ndarray, n_groups: int) -> tuple[list[int], list[int]]:
    """The groups drawn (those with members, then -1 if any is ungrouped) and the empty ones."""
    rows = [g for g in range(n_groups) if np.any(labels == g)]
    empty = [g for g in range(n_groups) if g not in rows]
    if np.any(labels == -1):
        rows.append(-1)
    if not rows:
        raise _bad(src, "labels", "no demonstrations to draw")
    return rows, empty


def _largest_rows(src, rows: list[int], labels: np.ndarray, max_groups) -> tuple[list, list]:
    """At most ``max_groups`` group rows, the largest, in their order; -1 stays last."""
    whole = isinstance(max_groups, int | np.integer) and not isinstance(max_groups, bool)
    if not whole or max_groups < 1:
        raise _bad(src, "max_groups", f"must be an integer >= 1, got {max_groups!r}")
    groups = [g for g in rows if g >= 0]
    if len(groups) <= max_groups:
        return rows, []
    by_size = sorted(groups, key=lambda g: (-int(np.sum(labels == g)), g))
    kept = set(by_size[:max_groups])
    return [g for g in rows if g < 0 or g in kept], sorted(set(groups) - kept)


@dataclass(frozen=True)
class _GroupGrid:
    """What every row of the grouped-demonstrations figure is drawn from: the paths per
    framing, the context columns, and the windows all rows share."""

    paths: dict[str, list[np.ndarray]]
    dims: dict[str, int]
    contexts: list[tuple[str, np.ndarray]]
    objects: np.ndarray
    starts: np.ndarray | None
    lims: dict[str, tuple]
    pos_lims: tuple
    ctx_lims: dict[str, list]

    @classmethod
    def of(cls, paths, dims, contexts, objects, starts) -> _GroupGrid:
        none = [np.zeros((0, 2))]
        lims = {
            f: _square_limits(np.concatenate([p for p in ps if len(p)] or none))
            for f, ps in paths.items()
        }
        pos = objects if starts is None else np.concatenate([objects, starts])
        ctx_lims = {name: _context_limits(data) for name, data in contexts if name != "positions"}
        return cls(paths, dims, contexts, objects, starts, lims, _square_limits(pos), ctx_lims)

    def draw_row(self, axes, r: int, last: bool, members, colour, chosen, label: str) -> None:
        """Row ``r``: the group's members in every framing, then its context columns."""
        for c, f in enumerate(self.paths):
            name = f if r or self.dims[f] <= 2 else f"{f}\n(dims 1-2 of {self.dims[f]})"
            shown = [self.paths[f][i] for i in np.flatnonzero(members)]
            _framing_panel(axes[c], shown, colour, self.lims[f], name, f == chosen, last)
            if c == 0:
                axes[c].set_ylabel(
                    f"{label}\n({members.sum()} demos)",
                    fontsize=9.5,
                    fontweight="bold",
                    color=colour,
                )
        for k, (name, data) in enumerate(self.contexts):
            ax = axes[len(self.paths) + k]
            if name == "positions":
                _positions_panel(
                    ax, self.objects, self.starts, members, colour, self.pos_lims, r, last
                )
                continue
            _context_panel(ax, data, members, colour, self.ctx_lims[name], name)
            first = f"\n(first {min(3, data.shape[1])} comp.)" if r == 0 else ""
            with mpl.rc_context({"axes.titley": None} if ax.name == "3d" else {}):
                ax.set_title(f"{name} context{first}", color="0.25")


def _check_grouping(src, framed, labels, group_framings, group_names):
    """Checked labels, the 2-D paths per framing, and each framing's dimension."""
    if not isinstance(framed, Mapping) or len(framed) == 0:
        raise _bad(src, "framed", "need a mapping with at least one framing")
    labels = np.asarray(labels)
    if labels.ndim != 1 or not np.issubdtype(labels.dtype, np.integer):
        raise _bad(src, "labels", f"expected a 1-D integer array, got {labels.shape}")
    n, n_groups = len(labels), len(group_names)
    if len(group_framings) != n_groups:
        raise _bad(src, "group_framings", f"expected {n_groups} (one per group name)")
    if n and (labels.min() < -1 or labels.max() >= n_groups):
        raise _bad(src, "labels", f"values must lie in -1..{n_groups - 1}")
    paths: dict[str, list[np.ndarray]] = {}
    dims: dict[str, int] = {}
    for f, demos in framed.items():
        if len(demos) != n:
            raise _bad(src, f"framed[{f!r}]", f"expected {n} demonstrations, got {len(demos)}")
        arrs = [_array(d, src, f"framed[{f!r}][{i}]", 2) for i, d in enumerate(demos)]
        for i, a in enumerate(arrs):
            if a.shape[1] < 2:
                raise _bad(src, f"framed[{f!r}][{i}]", "need at least 2 columns")
        paths[f] = [a[:, :2] for a in arrs]
        dims[f] = max((a.shape[1] for a in arrs), default=2)
    for g, f in enumerate(group_framings):
        if f is not None and f not in framed:
            raise _bad(src, f"group_framings[{g}]", f"{f!r} is not one of {list(framed)}")
    return labels, paths, dims


def _group_grid(n_rows: int, framing_names: list[str], contexts, extra_top: float = 0.0):
    """The figure and its axes: one row per group, framings then context columns
    (``extra_top`` inches more above them for a longer title)."""
    n_cols = len(framing_names) + len(contexts)
    fig = _grid_figure(
        _PANEL_IN * n_cols + 0.6,
        _PANEL_IN * n_rows + 0.7 + extra_top,
        n_rows,
        n_cols,
        margins=(0.85, 0.3, 0.95 + extra_top, 0.5),
        gaps=(0.5, 0.6),
    )
    axes = np.empty((n_rows, n_cols), dtype=object)
    for r in range(n_rows):
        for c in range(n_cols):
            ctx = contexts[c - len(framing_names)] if c >= len(framing_names) else None
            is_3d = ctx is not None and ctx[0] != "positions" and ctx[1].shape[1] >= 3
            # A 3-D panel's title clears its drawn box only with automatic placement.
            with mpl.rc_context({"axes.titley": None} if is_3d else {}):
                axes[r, c] = fig.add_subplot(
                    n_rows, n_cols, r * n_cols + c + 1, projection="3d" if is_3d else None
                )
    return fig, axes


def _framing_panel(ax, paths, colour, lims, name: str, chosen: bool, bottom: bool) -> None:
    """One group's demonstrations in one framing; the chosen framing starred and framed."""
    # One collection for the paths and one for their starts: a Line2D per
    # demonstration made this panel's drawing cost grow with the group's size.
    shown = [(shade, p) for shade, p in zip(_shades(colour, len(paths)), paths, strict=True)]
    shown = [(shade, p) for shade, p in shown if len(p)]
    if shown:
        shades = [shade for shade, _ in shown]
        ax.add_collection(
            LineCollection([p for _, p in shown], colors=shades, linewidths=1.2), autolim=False
        )
        starts = np.array([p[0] for _, p in shown])
        ax.scatter(*starts.T, s=3.5**2, color=shades, edgecolors="k", linewidths=0.4, zorder=3)
    ax.set_xlim(lims[0])
    ax.set_ylim(lims[1])
    ax.set_aspect("equal", adjustable="box")
    if chosen:
        ax.set_title("★ " + name, color=colour, fontweight="bold")
        for spine in ax.spines.values():
            spine.set_linewidth(2.6)
            spine.set_edgecolor(colour)
    else:
        ax.set_title(name, color="0.25")
    _bottom_row_scale(ax, bottom)


def _bottom_row_scale(ax, bottom: bool) -> None:
    """Ticks and the x label on the bottom row only: every row of a column shares its
    window, and ticks on each of 100-odd panels were most of the figure's drawing time."""
    if bottom:
        ax.set_xlabel("x (paper units)")
    else:
        ax.set(xticks=[], yticks=[])


def _positions_panel(ax, objects, starts, members, colour, lims, r: int, bottom: bool) -> None:
    """Object positions (and hand starts) of the group's members against all the others."""
    rest = ~members
    marked = dict(color=colour, edgecolors="k", linewidths=0.4, s=30)
    ax.scatter(*objects[rest].T, s=12, color=_BACKGROUND)
    ax.scatter(*objects[members].T, label="object", **marked)
    if starts is not None:
        ax.scatter(*starts[rest].T, s=12, marker="^", color=_BACKGROUND)
        ax.scatter(*starts[members].T, marker="^", label="hand start", **marked)
    ax.set_xlim(lims[0])
    ax.set_ylim(lims[1])
    ax.set_aspect("equal", adjustable="box")
    what = "object ● / hand start ▲" if starts is not None else "object position"
    ax.set_title(what + ("\n(robot frame)" if r == 0 else ""), color="0.25")
    _bottom_row_scale(ax, bottom)


# ------------------------------------------------------------------ figure 8
#: Above this many demonstrations (columns) or groups (rows) the membership figure,
#: 0.24 inches per label up to 18 x 12 inches, cannot print every label legibly;
#: a thousand tick labels also took 6 s to draw.
_MAX_INDEX_LABELS = 60
_MAX_GROUP_LABELS = 40


def _membership_axes(ax, m: np.ndarray, order: np.ndarray) -> None:
    """Demonstration indices along x, groups along y (grey: no member's likely home)."""
    n_groups, n = m.shape
    if n <= _MAX_INDEX_LABELS:
        ax.set_xticks(np.arange(n))
        ax.set_xticklabels([str(i) for i in order], fontsize=6.5, rotation=90 if n > 20 else 0)
        ax.set_xlabel("demonstration (index; sorted by true task)")
    else:
        ax.set_xticks([])
        ax.set_xlabel(f"{n} demonstrations, sorted by true task")
    if n_groups > _MAX_GROUP_LABELS:
        ax.set_yticks([])
        homes = int(np.sum(m.max(axis=1) >= 0.5))
        ax.set_ylabel(f"{n_groups} candidate groups ({homes} with a membership ≥ 0.5)")
        return
    ax.set_yticks(np.arange(n_groups))
    ax.set_yticklabels([f"g{g}" for g in range(n_groups)], fontsize=6.5 if n_groups > 20 else 7.5)
    for g, tick in enumerate(ax.get_yticklabels()):
        if m[g].max() < 0.5:
            tick.set_color("0.65")  # no demonstration has this group as a likely home
    ax.set_ylabel("group (grey: no membership ≥ 0.5)")


@deferrable
@_collector_paused
def membership_matrix(
    path: str | os.PathLike,
    memberships: np.ndarray,
    order: np.ndarray,
    labels_true: Sequence[str],
    title: str = "",
    dpi: float = _DEFAULT_DPI,
) -> Path:
    """Membership of every demonstration in every group as a heat map (fig. 8).

    With the demonstrations sorted by true task, a correct grouping shows as one
    bright block per task in its own row; a task split over groups, or a task
    whose demonstrations no group holds (the paper's task 7), stands out.

    Parameters
    ----------
    path : path ending in ``.png``
    memberships : (G, N) in [0, 1]
        ``memberships[m, t]``: membership of demonstration ``t`` in group ``m``
        (the paper's algorithm has one candidate group per demonstration, G = N).
    order : (N,) int
        Permutation giving the left-to-right order of the demonstrations (e.g. a
        stable sort by true task).
    labels_true : N str
        True task of each demonstration, in the original order.
    """
    src = "membership_matrix"
    path = _check_png_path(path, src)
    m = _array(memberships, src, "memberships", 2)
    n_groups, n = m.shape
    if len(labels_true) != n:
        raise _bad(src, "labels_true", f"expected {n} labels (one per column)")
    order = _permutation(order, n, src)
    sorted_labels = [str(labels_true[i]) for i in order]
    colours = label_colours(sorted_labels)
    blocks = _blocks(sorted_labels)

    width = float(np.clip(0.24 * n + 2.8, 6.0, 18.0))
    height = float(np.clip(0.24 * n_groups + 2.0, 3.2, 12.0))
    with _style():
        fig = _new_figure(width, height)
        ax = fig.add_subplot()
        im = ax.imshow(
            m[:, order], aspect="auto", cmap="Blues", vmin=0.0, vmax=1.0, interpolation="nearest"
        )
        for _, lo, _hi in blocks[1:]:
            ax.axvline(lo - 0.5, color="0.3", lw=1.0)
        _membership_axes(ax, m, order)
        top = ax.secondary_xaxis("top")
        top.set_xticks([(lo + hi - 1) / 2 for _, lo, hi in blocks])
        top.set_xticklabels([lab for lab, _, _ in blocks], fontweight="bold")
        for tick, (lab, _, _) in zip(top.get_xticklabels(), blocks, strict=True):
            tick.set_color(colours[lab])
        top.set_xlabel("true task")
        bar = fig.colorbar(im, ax=ax, shrink=0.9, pad=0.01)
        bar.set_label("membership")
        fig.suptitle(title or "Group membership of each demonstration")
        return _save(fig, path, dpi)


# ------------------------------------------------------------------ distances
@deferrable
@_collector_paused
def affinity_matrix(
    path: str | os.PathLike,
    delta: np.ndarray,
    framings: Sequence[str],
    order: np.ndarray,
    labels_true: Sequence[str],
    title: str = "",
    dpi: float = _DEFAULT_DPI,
) -> Path:
    """Policy distance between every pair of demonstrations, one heat map per framing.

    This is what the grouping sees: a task defined in framing ``f`` should be a
    bright (low-distance) block on the diagonal of ``f``'s map and look like
    chance elsewhere. All maps share one logarithmic colour scale, so framings can
    be compared; the chance level ``pi^2/3`` is marked on the colour bar and each
    panel's title gives the median distance within and between true tasks.
    Zero and non-finite entries (the diagonal) are drawn light grey. Where there are
    more demonstrations than a panel has pixels, each drawn cell is the geometric
    mean of a square block of pairs (:func:`_display_blocks`).

    Parameters
    ----------
    delta : (F, N, N)
        Policy distance, e.g. :func:`gavagai.learning.similarity.similarity_tensor`.
    framings : F str
    order : (N,) int
        Permutation of the demonstrations for both axes.
    labels_true : N str
    """
    src = "affinity_matrix"
    path = _check_png_path(path, src)
    d, sorted_labels = _sorted_distances(src, delta, framings, order, labels_true)
    n_f, n = d.shape[:2]
    colours = label_colours(list(sorted_labels))
    blocks = _blocks(list(sorted_labels))
    good = np.isfinite(d) & (d > 0)
    vmin, vmax = _distance_range(d[good])
    norm = LogNorm(vmin=vmin, vmax=vmax)
    cmap = mpl.colormaps["viridis_r"].with_extremes(bad=(0.9, 0.9, 0.9))
    same = sorted_labels[:, None] == sorted_labels[None, :]
    off_diag = ~np.eye(n, dtype=bool)

    n_cols = min(n_f, 3)
    n_rows = -(-n_f // n_cols)
    side = float(np.clip(0.09 * n + 2.2, 3.0, 5.0))
    width, height = side * n_cols + 1.2, side * n_rows + 0.7
    labels_in = 0.55 + 0.08 * max(len(lab) for lab, _, _ in blocks)  # y axis label and ticks
    with _style():
        fig = _grid_figure(
            width,
            height,
            n_rows,
            n_cols,
            margins=(labels_in, 1.5, 0.85, 0.55),
            gaps=(labels_in + 0.1, 1.05),
        )
        axes = [fig.add_subplot(n_rows, n_cols, i + 1) for i in range(n_f)]
        max_px = int(side * dpi)  # at most what a panel can show
        for f, ax in enumerate(axes):
            shown, extent = _display_blocks(d[f], good[f], max_px)
            im = ax.imshow(shown, cmap=cmap, norm=norm, interpolation="nearest", extent=extent)
            ax.set_xlim(-0.5, n - 0.5)
            ax.set_ylim(n - 0.5, -0.5)
            _task_blocks(ax, blocks, colours)
            within = d[f][same & off_diag & np.isfinite(d[f])]
            between = d[f][~same & np.isfinite(d[f])]
            ax.set_title(
                f"{framings[f]}\nmedian Δ within task {_median(within)}, between {_median(between)}"
            )
            ax.set_xlabel("demonstration (by true task)")
            ax.set_ylabel("demonstration (by true task)")
        _distance_colorbar(fig, im, width, vmin, vmax)
        _suptitle(fig, title or "Policy distance between demonstrations, per framing")
        return _save(fig, path, dpi)


def _display_blocks(d: np.ndarray, good: np.ndarray, max_px: int) -> tuple:
    """The (n, n) map as drawn, and its extent in demonstration units.

    Where ``n`` exceeds the panel's pixels, the geometric mean of the good entries
    of each k x k block (k the smallest that fits): drawn whole, matplotlib would
    show one entry in k and still resample all of them (N = 1000: 1.4 s a figure).
    """
    n = d.shape[0]
    k = -(-n // max(max_px, 1))
    if k == 1:
        return np.ma.masked_where(~good, d), None
    m = -(-n // k)
    logs = np.full((m * k, m * k), np.nan)
    logs[:n, :n] = np.where(good, np.log(np.where(good, d, 1.0)), np.nan)
    cells = logs.reshape(m, k, m, k)
    count = np.isfinite(cells).sum(axis=(1, 3))
    total = np.where(np.isfinite(cells), cells, 0.0).sum(axis=(1, 3))
    mean = np.where(count > 0, np.exp(total / np.maximum(count, 1)), np.nan)
    return np.ma.masked_invalid(mean), (-0.5, m * k - 0.5, m * k - 0.5, -0.5)


def _sorted_distances(src, delta, framings, order, labels_true) -> tuple[np.ndarray, np.ndarray]:
    """``delta`` checked and permuted by ``order`` on both axes, and the labels in that order."""
    d = _array(delta, src, "delta", 3)
    n_f, n, n2 = d.shape
    if n != n2:
        raise _bad(src, "delta", f"last two axes must be equal, got {d.shape}")
    if len(framings) != n_f:
        raise _bad(src, "framings", f"expected {n_f} names (one per slice of delta)")
    if len(labels_true) != n:
        raise _bad(src, "labels_true", f"expected {n} labels")
    order = _permutation(order, n, src)
    return d[:, order][:, :, order], np.array([str(labels_true[i]) for i in order])


def _distance_range(values: np.ndarray) -> tuple[float, float]:
    """The log colour scale's range: the positive finite distances, at most 10^6 wide."""
    if not len(values):
        return 1e-3, 1.0
    vmax = float(values.max())
    vmin = max(float(values.min()), vmax * 1e-6)
    return (vmax / 10 if vmin >= vmax else vmin), vmax


def _median(a: np.ndarray) -> str:
    return f"{np.median(a):.2g}" if len(a) else "–"


def _task_blocks(ax, blocks, colours) -> None:
    """White lines between the true tasks' blocks; each block's task as its tick label."""
    for _, lo, _hi in blocks[1:]:
        ax.axvline(lo - 0.5, color="w", lw=0.8)
        ax.axhline(lo - 0.5, color="w", lw=0.8)
    centres = [(lo + hi - 1) / 2 for _, lo, hi in blocks]
    ax.set_xticks(centres)
    ax.set_xticklabels([lab for lab, _, _ in blocks], fontweight="bold")
    ax.set_yticks(centres)
    ax.set_yticklabels([lab for lab, _, _ in blocks], fontweight="bold")
    for tick in [*ax.get_xticklabels(), *ax.get_yticklabels()]:
        tick.set_color(colours[tick.get_text()])


def _distance_colorbar(fig: Figure, im, width: float, vmin: float, vmax: float) -> None:
    """The shared colour bar right of the grid, the chance level marked when in range."""
    grid = fig.subplotpars
    cax = fig.add_axes((1 - 1.3 / width, grid.bottom, 0.2 / width, grid.top - grid.bottom))
    bar = fig.colorbar(im, cax=cax)
    chance = vmin <= CHANCE_LEVEL <= vmax
    bar.set_label(
        "policy distance Δ (rad², log scale; bright = similar)", labelpad=20 if chance else 4
    )
    if chance:
        bar.ax.axhline(CHANCE_LEVEL, color="r", lw=1.2)
        bar.ax.text(
            1.6,
            CHANCE_LEVEL,
            "chance",
            color="r",
            fontsize=7,
            transform=bar.ax.get_yaxis_transform(),
            va="center",
        )


# ------------------------------------------------------------------ figure 6 / 10
_RUN_KEYS = ("task", "hand", "object0", "object_final", "start", "selected", "framing", "success")


def _empty_panel(ax, col: int) -> None:
    """A task with fewer tests than the widest row: say so in the first panel only."""
    if col:
        ax.set_axis_off()
        return
    ax.text(0.5, 0.5, "no test run", transform=ax.transAxes, ha="center", va="center", color="0.5")
    ax.set_xticks([])
    ax.set_yticks([])


def _reproduction_panel(ax, r: dict, time_cmap, time_norm) -> None:
    """One reproduction: the asked figure ghosted, the hand coloured by time, the object."""
    if r["ghost"] is not None:
        ax.plot(*r["ghost"].T, "--", color="0.55", lw=1.3, zorder=1)
    hand = r["hand"]
    if len(hand) >= 2:
        seg = np.stack([hand[:-1], hand[1:]], axis=1)
        lc = LineCollection(seg, cmap=time_cmap, norm=time_norm, linewidths=1.6, zorder=3)
        lc.set_array(np.linspace(0.0, 1.0, len(seg)))
        ax.add_collection(lc)
    o0, o1 = r["object0"], r["object_final"]
    ax.plot(*o0, "o", ms=9, color=_OBJECT, mec="k", mew=0.6, zorder=2)
    if np.linalg.norm(o1 - o0) > 0.02:
        ax.plot([o0[0], o1[0]], [o0[1], o1[1]], ":", color=_OBJECT, lw=1.0, zorder=2)
        ax.plot(*o1, "o", ms=9, mfc="none", mec=_OBJECT, mew=1.6, zorder=2)
    ax.plot(*r["start"], "^", ms=7, color="k", zorder=4)
    ax.set_title(
        f"{'✓' if r['success'] else '✗'} {r['selected']}\nframing: {r['framing']}",
        color=_SUCCESS if r["success"] else _FAILURE,
        fontweight="bold",
        fontsize=8.5,
    )


@deferrable
@_collector_paused
def reproductions(
    path: str | os.PathLike,
    runs: Sequence[Mapping],
    *,
    task_order: Sequence[str],
    title: str = "",
    dpi: float = _DEFAULT_DPI,
) -> Path:
    """The learner's responses to the test contexts, one row per task (figs. 6 and 10).

    Each panel is one test: the hand path coloured by time (so the direction of a
    circle or a figure's end shows), the hand start, the object before (filled)
    and after (hollow, if it moved) and, faint and dashed, the figure the task asks
    for. The title says which group the learner selected, the framing it drove in
    and whether the reproduction succeeded (green ✓ / red ✗). All panels share one
    robot-frame window, so positions can be compared across panels; its scale is on
    the bottom row.

    Parameters
    ----------
    runs : sequence of dicts
        Keys ``task``, ``hand`` (T, 2), ``object0`` (2,), ``object_final`` (2,),
        ``start`` (2,), ``selected`` (str), ``framing`` (str), ``success`` (bool)
        and optionally ``ghost`` (M, 2): the nominal figure in the robot frame.
    task_order : str
        Row order; every run's task must be listed. A listed task without runs gets
        an empty row that says so.
    """
    src = "reproductions"
    path = _check_png_path(path, src)
    task_order = [str(t) for t in task_order]
    if not task_order:
        raise _bad(src, "task_order", "no tasks")
    parsed = [_parse_run(src, i, run, task_order) for i, run in enumerate(runs)]
    by_task = {t: [r for r in parsed if r["task"] == t] for t in task_order}
    n_cols = max(1, max(len(v) for v in by_task.values()))
    n_rows = len(task_order)
    xlim, ylim = _runs_window(parsed)
    aspect = (ylim[1] - ylim[0]) / (xlim[1] - xlim[0])
    panel_w = _PANEL_IN
    panel_h = float(np.clip(panel_w * aspect, 1.2, 3.5))  # the window's shape
    time_norm = Normalize(0.0, 1.0)
    time_cmap = mpl.colormaps["viridis"]

    with _style():
        # Bold row labels, rotated: a long name wraps onto more lines, each a line's
        # height more on the left.
        lines = max(len(_row_label(t).split("\n")) for t in task_order)
        chars = min(max(len(f"task {t}") for t in task_order), _ROW_LABEL_CHARS)
        left = 0.55 + 0.075 * chars + 0.17 * (lines - 1)
        # Cells of exactly the panel's size, so that the equal aspect shrinks none
        # (the height once left out the margins and gaps); the figure at least as
        # wide as the title and legend (one test a task cut them), panels centred.
        (gap_w, gap_h), (right, top, bottom) = (0.35, 0.55), (1.0, 0.9, 0.85)
        natural = left + panel_w * n_cols + gap_w * (n_cols - 1) + right
        width = max(natural, _TEXT_WIDTH_IN)
        height = top + bottom + panel_h * n_rows + gap_h * (n_rows - 1)
        pad = (width - natural) / 2
        fig = _grid_figure(
            width,
            height,
            n_rows,
            n_cols,
            margins=(left + pad, right + pad, top, bottom),
            gaps=(gap_w, gap_h),
        )
        axes = np.array(
            [
                [fig.add_subplot(n_rows, n_cols, r * n_cols + c + 1) for c in range(n_cols)]
                for r in range(n_rows)
            ]
        )
        for row, task in enumerate(task_order):
            bottom = row == n_rows - 1
            _reproduction_row(
                axes[row], task, by_task[task], (xlim, ylim), bottom, time_cmap, time_norm
            )
        fig.colorbar(
            ScalarMappable(norm=time_norm, cmap=time_cmap),
            cax=fig.add_axes((1 - 0.8 / width, 0.25, 0.14 / width, 0.5)),
            label="time (start → end)",
        )
        _reproductions_legend(fig, height)
        head = title or "Reproductions in the test phase (robot frame)"
        _suptitle(fig, f"{head}\none window for every panel (scale on the bottom row)")
        return _save(fig, path, dpi)


def _parse_run(src: str, i: int, run: Mapping, task_order: list[str]) -> dict:
    """Run ``i`` of :func:`reproductions`, checked, its arrays as float arrays."""
    missing = [k for k in _RUN_KEYS if k not in run]
    if missing:
        raise _bad(src, f"runs[{i}]", f"missing keys {missing}")
    task = str(run["task"])
    if task not in task_order:
        raise _bad(src, f"runs[{i}].task", f"{task!r} is not in task_order")
    ghost = run.get("ghost")
    return {
        "task": task,
        "hand": _array(run["hand"], src, f"runs[{i}].hand", 2, 2),
        "object0": _array(run["object0"], src, f"runs[{i}].object0", 1, 2),
        "object_final": _array(run["object_final"], src, f"runs[{i}].object_final", 1, 2),
        "start": _array(run["start"], src, f"runs[{i}].start", 1, 2),
        "ghost": None if ghost is None else _array(ghost, src, f"runs[{i}].ghost", 2, 2),
        "selected": str(run["selected"]),
        "framing": str(run["framing"]),
        "success": bool(run["success"]),
    }


def _runs_window(parsed: list[dict]) -> tuple[tuple, tuple]:
    """The one robot-frame window every panel shares: all hands, objects, starts, ghosts."""
    pts = [np.zeros((0, 2))]
    for r in parsed:
        pts += [r["hand"], r["object0"][None], r["object_final"][None], r["start"][None]]
        if r["ghost"] is not None:
            pts.append(r["ghost"])
    return _box_limits(np.concatenate(pts))


#: The width the reproductions' title and legend need (inches).
_TEXT_WIDTH_IN = 6.6

#: Characters per line of a reproduction row's label before it wraps.
_ROW_LABEL_CHARS = 24


def _row_label(task: str) -> str:
    """``task <name>``, wrapped at :data:`_ROW_LABEL_CHARS` (long names break)."""
    import textwrap

    return "\n".join(textwrap.wrap(f"task {task}", _ROW_LABEL_CHARS, break_long_words=True))


def _reproduction_row(axes, task: str, tests: list[dict], window, bottom: bool, cmap, norm) -> None:
    """One task's row: its tests' panels, then empty panels up to the widest row."""
    n_ok = sum(r["success"] for r in tests)
    for col, ax in enumerate(axes):
        ax.set_xlim(window[0])
        ax.set_ylim(window[1])
        ax.set_aspect("equal", adjustable="box")
        if col == 0:
            summary = f"{n_ok}/{len(tests)} ✓" if tests else "no test"
            ax.set_ylabel(f"{_row_label(task)}\n({summary})", fontsize=9.5, fontweight="bold")
        _bottom_row_scale(ax, bottom)
        if col >= len(tests):
            _empty_panel(ax, col)
        else:
            _reproduction_panel(ax, tests[col], cmap, norm)


def _reproductions_legend(fig: Figure, height: float) -> None:
    """The markers' legend along the bottom edge."""
    handles = [
        Line2D([], [], marker="^", ls="", color="k", ms=7, label="hand start"),
        Line2D([], [], marker="o", ls="", color=_OBJECT, mec="k", ms=9, label="object (start)"),
        Line2D(
            [],
            [],
            marker="o",
            ls="",
            mfc="none",
            mec=_OBJECT,
            mew=1.6,
            ms=9,
            label="object (end, if moved)",
        ),
        Line2D([], [], ls="--", color="0.6", label="figure asked for"),
    ]
    fig.legend(
        handles=handles,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.04 / height),
        ncols=4,
        frameon=False,
    )


# ------------------------------------------------------------------ context views
def _projection(path, data, labels, title, what: str, dpi: float) -> Path:
    src = f"{what}_projection"
    path = _check_png_path(path, src)
    data = _array(data, src, what, 2)
    if len(labels) != len(data):
        raise _bad(src, "labels", f"expected {len(data)} labels (one per row)")
    if data.shape[1] == 0:
        raise _bad(src, what, "no components")
    labels = np.array([str(x) for x in labels])
    colours = label_colours(list(labels))
    k = data.shape[1]
    with _style():
        fig = _new_figure(6.4, 5.2)
        ax = fig.add_subplot(projection="3d" if k >= 3 else None)
        for lab in _label_order(colours):
            sel = labels == lab
            style = (
                {"marker": "x", "s": 40, "linewidths": 1.2}
                if lab == "test"
                else {"marker": "o", "s": 36, "edgecolors": "k", "linewidths": 0.4}
            )
            cols = [data[sel, j] for j in range(min(k, 3))]
            if k == 1:
                cols.append(np.zeros(sel.sum()))
            if k >= 3:
                style["depthshade"] = False
            ax.scatter(*cols, color=colours[lab], label=f"{lab} ({int(sel.sum())})", **style)
        ax.set_xlabel(f"{what} 1")
        if k >= 2:
            ax.set_ylabel(f"{what} 2")
        else:
            ax.set_yticks([])
        if k >= 3:
            ax.set_zlabel(f"{what} 3")
            ax.view_init(elev=22, azim=-58)
        ax.legend(title="label (n)", loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
        shown = f"first {min(k, 3)} of {k} components"
        fig.suptitle((title or f"Perceived {what} contexts") + f"\n({shown})")
        return _save(fig, path, dpi)


@deferrable
@_collector_paused
def speech_projection(
    path: str | os.PathLike,
    speech: np.ndarray,
    labels: Sequence[str],
    title: str = "",
    dpi: float = _DEFAULT_DPI,
) -> Path:
    """Projected speech contexts, coloured by label: do the task words form clusters?

    ``speech`` is (n, k); the first three components are drawn in 3-D (fewer in
    2-D). ``labels`` are true task names or ``"test"`` (black crosses).
    """
    return _projection(path, speech, labels, title, "speech", dpi)


@deferrable
@_collector_paused
def gesture_projection(
    path: str | os.PathLike,
    gestures: np.ndarray,
    labels: Sequence[str],
    title: str = "",
    dpi: float = _DEFAULT_DPI,
) -> Path:
    """Projected gesture contexts, coloured by label; as :func:`speech_projection`."""
    return _projection(path, gestures, labels, title, "gesture", dpi)


def _strips(ax, pos, values, labels, cats, colours) -> None:
    """One strip panel: a faint band per label, the tasks' dots, the tests' crosses.

    Two scatters per panel whatever the number of labels (points sorted by label,
    so they stack as one scatter per label would), the bands one collection.
    """
    bands = [[(ci, 0.0), (ci, 1.0)] for ci in range(len(cats))]
    ax.add_collection(
        LineCollection(
            bands, colors="0.93", linewidths=6, zorder=0, transform=ax.get_xaxis_transform()
        ),
        autolim=False,
    )
    for is_test in (False, True):
        sel = np.flatnonzero((labels == "test") == is_test)
        if not len(sel):
            continue
        sel = sel[np.argsort([cats.index(v) for v in labels[sel]], kind="stable")]
        style = {"marker": "x", "linewidths": 0.9} if is_test else {"edgecolors": "k"}
        ax.scatter(
            pos[sel],
            values[sel],
            s=14,
            color=[colours[v] for v in labels[sel]],
            **({"linewidths": 0.3} | style),
        )


def _channel_axes(ax, name: str, eta: float, cats: list[str], colours, rotated, bottom) -> None:
    """A strip panel's title (its eta^2, bold from 0.5) and, on a column's bottom
    panel, its labels' coloured ticks (every panel has the same labels, in the same
    places: a tick label per label on every panel was a third of the drawing time)."""
    eta_s = "–" if not np.isfinite(eta) else f"{eta:.2f}"
    ax.set_title(
        f"{name}   η² = {eta_s}",
        fontweight="bold" if np.isfinite(eta) and eta >= 0.5 else "normal",
    )
    ax.set_xlim(-0.6, len(cats) - 0.4)
    if not bottom:
        ax.set_xticks([])
        return
    ax.set_xticks(np.arange(len(cats)))
    ax.set_xticklabels(cats, rotation=45 if rotated else 0, fontsize=7)
    for tick, lab in zip(ax.get_xticklabels(), cats, strict=True):
        tick.set_color(colours[lab])


@deferrable
@_collector_paused
def context_channels(
    path: str | os.PathLike,
    contexts: np.ndarray,
    names: Sequence[str],
    labels: Sequence[str],
    title: str = "",
    dpi: float = _DEFAULT_DPI,
) -> Path:
    """Every context dimension against the label, one strip plot per dimension.

    Shows which channels (object position, speech or gesture component, hand
    start) tell which tasks apart, i.e. what a group's context model could key on.
    Each panel title gives eta^2, the fraction of the dimension's variance that the
    task labels explain (one-way ANOVA; ``"test"`` points are left out of it):
    near 1, the dimension alone separates the tasks; near 0, it carries nothing
    about them.

    Parameters
    ----------
    contexts : (n, D)
    names : D str, e.g. ``"object.x"``, ``"speech.3"``
    labels : n str, true task names or ``"test"``
    """
    src = "context_channels"
    path = _check_png_path(path, src)
    x = _array(contexts, src, "contexts", 2)
    n, n_dims = x.shape
    if n_dims == 0:
        raise _bad(src, "contexts", "no dimensions")
    if len(names) != n_dims:
        raise _bad(src, "names", f"expected {n_dims} names (one per column)")
    if len(labels) != n:
        raise _bad(src, "labels", f"expected {n} labels (one per row)")
    labels = np.array([str(v) for v in labels])
    colours = label_colours(list(labels))
    cats = _label_order(colours)
    rng = np.random.default_rng(0)
    jitter = rng.uniform(-0.22, 0.22, n)
    pos = np.array([cats.index(v) for v in labels]) + jitter
    tasks = labels != "test"
    n_cols = min(n_dims, 6)
    n_rows = -(-n_dims // n_cols)
    panel_w = float(np.clip(0.32 * len(cats) + 1.0, 1.9, 3.2))
    rotated = len(cats) > 5
    ticks_in = 0.14 + 0.04 * max(map(len, cats)) if rotated else 0.25  # tick labels' depth
    with _style():
        fig = _grid_figure(
            panel_w * n_cols + 0.4,
            2.1 * n_rows + 0.9,
            n_rows,
            n_cols,
            margins=(0.55, 0.12, 0.8, ticks_in + 0.05),
            gaps=(0.55, 0.45),
        )
        for j in range(n_dims):
            ax = fig.add_subplot(n_rows, n_cols, j + 1)
            _strips(ax, pos, x[:, j], labels, cats, colours)
            eta = _eta_squared(x[tasks, j], labels[tasks])
            bottom = j + n_cols >= n_dims  # nothing below it in its column
            _channel_axes(ax, names[j], eta, cats, colours, rotated, bottom)
        head = title or "Context dimensions by task"
        _suptitle(
            fig,
            f"{head}\nη²: share of a dimension's variance explained by the task (bold: ≥ 0.5)",
            fontsize=11,
        )
        return _save(fig, path, dpi)
