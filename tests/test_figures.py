"""Tests of the report figures: files, sizes, colours, atomic writing, determinism."""

from __future__ import annotations

import matplotlib as mpl
import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from scipy.stats import f_oneway

from gavagai.errors import InputError
from gavagai.evaluation import figures as F

DPI = 50  # small images keep the suite fast; sizes scale linearly with it


def _image(path):
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    return img[..., :3]


def _has_colour(img, colour, tol=0.03, min_pixels=3) -> bool:
    diff = np.abs(img - np.asarray(to_rgb(colour))[None, None]).max(axis=2)
    return int(np.sum(diff < tol)) >= min_pixels


@pytest.fixture(scope="module")
def demo_data():
    """Three tasks x two demonstrations; demo 4 is ungrouped; group 3 is empty."""
    rng = np.random.default_rng(0)
    n = 6
    objects = rng.uniform([-1, -1.25], [2, 2], (n, 2))
    starts = np.array([0.0, -1.4]) + rng.normal(0, 0.05, (n, 2))
    th = np.linspace(0, 2 * np.pi, 40)
    hands = []
    for i in range(n):
        centre = objects[i] if i in (2, 3) else np.array([0.5, 0.5])
        hands.append(centre + 0.3 * np.c_[np.cos(th), np.sin(th)])
    framed = {
        "robot": hands,
        "robot+object": [np.c_[h, h - o] for h, o in zip(hands, objects, strict=True)],
    }
    return {
        "framed": framed,
        "labels": np.array([0, 0, 1, 1, -1, 2]),
        "group_framings": ["robot", "robot+object", "robot+object", None],
        "group_names": ["group 0 (true: a)", "group 1 (true: b)", "group 2 (true: c)", "g3"],
        "objects": objects,
        "speech": rng.normal(size=(n, 3)),
        "starts": starts,
        "labels_true": ["a", "a", "b", "b", "c", "c"],
        "hands": hands,
    }


def _grouped(tmp_path, d, name="g.png", **over):
    kw = {k: d[k] for k in ("framed", "labels", "group_framings", "group_names", "objects")}
    kw |= {"speech": d["speech"], "starts": d["starts"], "dpi": DPI}
    kw |= over
    return F.grouped_demonstrations(tmp_path / name, **kw)


def _runs(d, success=(True, False, True, True, True)):
    out = []
    for i, ok in zip(range(5), success, strict=True):
        o0 = d["objects"][i]
        out.append(
            {
                "task": d["labels_true"][i],
                "hand": d["hands"][i],
                "object0": o0,
                "object_final": o0 + (np.array([0.4, 0.0]) if i == 2 else 0.0),
                "start": d["starts"][i],
                "selected": f"group {i // 2} ({d['labels_true'][i]})",
                "framing": "robot",
                "success": ok,
                "ghost": d["hands"][i] * 1.1 if i != 1 else None,
            }
        )
    return out


# ------------------------------------------------------------------ sizes and content
def test_grouped_demonstrations_size_follows_rows_and_columns(tmp_path, demo_data):
    d = demo_data
    p = _grouped(tmp_path, d)
    assert p == tmp_path / "g.png" and p.stat().st_size > 10_000
    img = _image(p)
    # 2 framings (one 4-D) + speech + positions; groups 0-2 + "ungrouped" (group 3 is empty)
    assert img.shape[1] == pytest.approx((F._PANEL_IN * 4 + 0.6) * DPI, abs=2)
    assert img.shape[0] == pytest.approx((F._PANEL_IN * 4 + 0.7) * DPI, abs=2)
    # every present group's colour is drawn, the empty group's is not needed
    for g in range(3):
        assert _has_colour(img, F.group_colour(g)), g
    # a gesture column adds one panel width; without the ungrouped demo one row goes
    labels = d["labels"].copy()
    labels[4] = 2
    other = _image(_grouped(tmp_path, d, "w.png", labels=labels, gestures=d["speech"][:, :2]))
    assert other.shape[1] - img.shape[1] == pytest.approx(F._PANEL_IN * DPI, abs=2)
    assert img.shape[0] - other.shape[0] == pytest.approx(F._PANEL_IN * DPI, abs=2)


def test_the_collector_is_paused_while_a_figure_draws_and_restored_after(
    tmp_path, demo_data, monkeypatch
):
    """Same bytes with the collector paused; its state is restored and the
    figure's cycles are freed after it (no figure objects left behind)."""
    import gc
    import weakref

    seen, figs = [], []
    save = F._save

    def spy(fig, path, dpi):
        seen.append(gc.isenabled())
        figs.append(weakref.ref(fig))
        return save(fig, path, dpi)

    monkeypatch.setattr(F, "_save", spy)
    a = _grouped(tmp_path, demo_data, "a.png").read_bytes()
    assert seen == [False] and gc.isenabled()
    assert figs[0]() is None  # its cycles were collected when it returned
    gc.disable()
    try:
        b = _grouped(tmp_path, demo_data, "b.png").read_bytes()
        assert not gc.isenabled()  # a caller's own pause is left as it was
    finally:
        gc.enable()

    def fails(fig, path, dpi):
        raise RuntimeError("disk full")

    monkeypatch.setattr(F, "_save", fails)
    with pytest.raises(RuntimeError, match="disk full"):
        _grouped(tmp_path, demo_data, "d.png")
    assert gc.isenabled()  # restored on an error too
    monkeypatch.setattr(F, "_save", save)
    plain = F.grouped_demonstrations.__wrapped__.__wrapped__  # neither deferred nor paused
    kw = {k: demo_data[k] for k in ("framed", "labels", "group_framings", "group_names")}
    kw |= {k: demo_data[k] for k in ("objects", "speech", "starts")}
    c = plain(tmp_path / "c.png", **kw, dpi=DPI).read_bytes()
    assert a == b == c


def test_grouped_demonstrations_draws_only_the_largest_groups(tmp_path, demo_data):
    """max_groups=2 of groups 0-2 (2, 2 and 1 members): groups 0 and 1 and the
    ungrouped row are drawn, group 2's colour nowhere, and the figure is one row
    shorter (plus the title's third line)."""
    d = demo_data
    full = _image(_grouped(tmp_path, d))
    capped = _image(_grouped(tmp_path, d, "c.png", max_groups=2))
    assert full.shape[0] - capped.shape[0] == pytest.approx((F._PANEL_IN - 0.2) * DPI, abs=2)
    assert _has_colour(capped, F.group_colour(0)) and _has_colour(capped, F.group_colour(1))
    assert not _has_colour(capped, F.group_colour(2))
    assert _has_colour(capped, F._NEUTRAL[F.UNGROUPED])
    with pytest.raises(ValueError, match="max_groups"):
        _grouped(tmp_path, d, "bad.png", max_groups=0)


def _drawn_figure(monkeypatch, draw):
    """The Figure a figure function saves (its axes, to read the ticks)."""
    seen = []
    save = F._save
    monkeypatch.setattr(F, "_save", lambda fig, path, dpi: seen.append(fig) or save(fig, path, dpi))
    draw()
    return seen[0]


def test_grouped_demonstrations_scale_only_on_the_bottom_row(tmp_path, demo_data, monkeypatch):
    """Every row of a column shares its window, so only the bottom row has ticks; the
    3-D context panels have none (their labels were unreadable; ticks cost time)."""
    fig = _drawn_figure(monkeypatch, lambda: _grouped(tmp_path, demo_data))
    grid = np.array(fig.axes).reshape(4, 4)  # 4 rows; robot, robot+object, speech, positions
    for row in grid[:-1]:
        for ax in row:
            assert len(ax.get_xticks()) == 0 and len(ax.get_yticks()) == 0
    for ax in grid[-1, [0, 1, 3]]:
        assert len(ax.get_xticks()) > 1 and len(ax.get_yticks()) > 1
        assert ax.get_xlabel() == "x (paper units)"
    assert all(ax.name == "3d" and len(ax.get_zticks()) == 0 for ax in grid[:, 2])


def test_membership_matrix(tmp_path, demo_data):
    rng = np.random.default_rng(1)
    m = rng.uniform(size=(6, 6))
    m /= m.sum(0)
    order = np.argsort(demo_data["labels_true"], kind="stable")
    p = F.membership_matrix(tmp_path / "m.png", m, order, demo_data["labels_true"], dpi=DPI)
    img = _image(p)
    assert img.shape[0] == pytest.approx((0.24 * 6 + 2.0) * DPI, abs=2)
    assert img.shape[1] == pytest.approx(6.0 * DPI, abs=2)
    assert img.std() > 0.05


@pytest.mark.parametrize("n", [F._MAX_INDEX_LABELS, F._MAX_INDEX_LABELS + 1])
def test_membership_axis_labels_each_demonstration_only_while_legible(n):
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    order = np.arange(n)[::-1]
    F._membership_axes(ax, np.full((3, n), 1 / 3), order)
    labels = [t.get_text() for t in ax.get_xticklabels()]
    if n <= F._MAX_INDEX_LABELS:
        assert labels == [str(i) for i in order]
    else:
        assert labels == [] and ax.get_xlabel().startswith(f"{n} demonstrations")


@pytest.mark.parametrize("g", [F._MAX_GROUP_LABELS, F._MAX_GROUP_LABELS + 1])
def test_membership_axis_labels_each_group_only_while_legible(g):
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    m = np.zeros((g, 4))
    m[1] = 1.0  # one group is every demonstration's likely home
    F._membership_axes(ax, m, np.arange(4))
    labels = [t.get_text() for t in ax.get_yticklabels()]
    if g <= F._MAX_GROUP_LABELS:
        assert labels == [f"g{i}" for i in range(g)]
    else:
        assert (
            labels == [] and ax.get_ylabel() == f"{g} candidate groups (1 with a membership ≥ 0.5)"
        )


def test_affinity_matrix(tmp_path, demo_data):
    rng = np.random.default_rng(2)
    delta = rng.uniform(0.01, 3.0, (3, 6, 6))
    for f in range(3):
        np.fill_diagonal(delta[f], 0.0)
    delta[1, 0, 1] = np.inf  # non-finite entries are drawn as missing, not an error
    order = np.arange(6)
    p = F.affinity_matrix(
        tmp_path / "a.png",
        delta,
        ["robot", "object", "r+o"],
        order,
        demo_data["labels_true"],
        dpi=DPI,
    )
    img = _image(p)
    assert img.shape[1] > 2.5 * img.shape[0]  # three panels side by side
    assert img.std() > 0.05


def test_distance_map_larger_than_its_panel_is_drawn_as_block_geometric_means():
    rng = np.random.default_rng(1)
    d = rng.uniform(0.1, 5.0, (5, 5))
    good = ~np.eye(5, dtype=bool)
    same, extent = F._display_blocks(d, good, max_px=5)  # fits: drawn as it is
    assert extent is None and np.array_equal(same.mask, ~good)
    shown, extent = F._display_blocks(d, good, max_px=2)  # k = 3: 2 x 2 blocks
    assert shown.shape == (2, 2) and extent == (-0.5, 5.5, 5.5, -0.5)
    top_left = d[:3, :3][good[:3, :3]]
    assert shown[0, 0] == pytest.approx(np.exp(np.log(top_left).mean()))
    assert shown[1, 1] == pytest.approx(np.exp(np.log([d[3, 4], d[4, 3]]).mean()))
    assert shown[0, 1] == pytest.approx(np.exp(np.log(d[:3, 3:]).mean()))
    none_good, _ = F._display_blocks(d, np.zeros((5, 5), bool), max_px=2)
    assert none_good.mask.all()


def test_reproductions_title_colours_mark_success(tmp_path, demo_data, monkeypatch):
    d = demo_data
    tasks = ["a", "b", "c"]
    mixed = _image(F.reproductions(tmp_path / "r.png", _runs(d), task_order=tasks, dpi=100))
    assert _has_colour(mixed, F._SUCCESS, tol=0.05) and _has_colour(mixed, F._FAILURE, tol=0.05)
    assert _has_colour(mixed, F._OBJECT, tol=0.05)
    fig = _drawn_figure(
        monkeypatch,
        lambda: F.reproductions(
            tmp_path / "r2.png", _runs(d, (True,) * 5), task_order=tasks, dpi=100
        ),
    )
    good = _image(tmp_path / "r2.png")
    assert not _has_colour(good, F._FAILURE, tol=0.05)
    # 3 task rows x 2 columns (task c has one run: the second panel is left empty):
    # every panel keeps its full width beside the row labels (the width once left
    # the labels out, and the panels shrank), the figure at least as wide as the
    # title and the legend
    w_in = fig.get_size_inches()[0]
    panels = [ax.get_position() for ax in fig.axes[:6]]  # as drawn; then the colour bar
    assert [p.width * w_in for p in panels] == pytest.approx([F._PANEL_IN] * 6, rel=1e-3)
    cells = [ax.get_position(original=True) for ax in fig.axes[:6]]
    assert [p.height for p in panels] == pytest.approx([c.height for c in cells], rel=1e-3)
    assert panels[0].x0 * w_in > 0.9  # the row labels' margin ("task a", two lines)
    assert w_in >= F._TEXT_WIDTH_IN and good.shape[1] == pytest.approx(w_in * 100, abs=2)
    assert good.shape[0] > good.shape[1]


def test_reproductions_scale_only_on_the_bottom_row(tmp_path, demo_data, monkeypatch):
    fig = _drawn_figure(
        monkeypatch,
        lambda: F.reproductions(tmp_path / "r.png", _runs(demo_data)[:4], task_order=["a", "b"]),
    )
    grid = np.array(fig.axes[:4]).reshape(2, 2)  # then the colour bar
    assert all(len(ax.get_xticks()) == len(ax.get_yticks()) == 0 for ax in grid[0])
    assert all(len(ax.get_xticks()) > 1 and len(ax.get_yticks()) > 1 for ax in grid[1])
    assert "scale on the bottom row" in fig.get_suptitle()


def test_reproductions_row_without_runs(tmp_path, demo_data):
    p = F.reproductions(
        tmp_path / "r.png", _runs(demo_data), task_order=["a", "b", "c", "z"], dpi=DPI
    )
    assert _image(p).shape[0] > 0


@pytest.mark.parametrize("k", [1, 2, 4])
def test_projections(tmp_path, k):
    rng = np.random.default_rng(k)
    x = rng.normal(size=(9, k))
    labels = ["a"] * 3 + ["b"] * 3 + ["test"] * 3
    for fn in (F.speech_projection, F.gesture_projection):
        img = _image(fn(tmp_path / f"{fn.__name__}{k}.png", x, labels, dpi=DPI))
        assert img.shape[:2] == (pytest.approx(5.2 * DPI, abs=2), pytest.approx(6.4 * DPI, abs=2))
        assert _has_colour(img, F.label_colours(labels)["a"], tol=0.05)


def test_context_channels(tmp_path, monkeypatch):
    rng = np.random.default_rng(3)
    labels = ["a"] * 4 + ["b"] * 4 + ["test"] * 2
    x = rng.normal(size=(10, 7))
    x[:8, 0] += np.repeat([0.0, 10.0], 4)
    names = ["object.x", "object.y"] + [f"speech.{j}" for j in range(5)]
    fig = _drawn_figure(
        monkeypatch,
        lambda: F.context_channels(tmp_path / "c.png", x, names, labels, dpi=DPI),
    )
    img = _image(tmp_path / "c.png")
    assert img.shape[0] == pytest.approx((2.1 * 2 + 0.9) * DPI, abs=2)  # 7 dims: 2 rows of 6
    # The task labels under the bottom panel of each column only (speech.4 sits under
    # object.x; object.y's column has no panel below it).
    labelled = [ax.get_title().split()[0] for ax in fig.axes if len(ax.get_xticks())]
    assert labelled == ["object.y", "speech.0", "speech.1", "speech.2", "speech.3", "speech.4"]
    assert [t.get_text() for t in fig.axes[-1].get_xticklabels()] == ["a", "b", "test"]


# ------------------------------------------------------------------ eta^2 and colours
def test_eta_squared_matches_anova_f():
    rng = np.random.default_rng(4)
    labels = np.repeat(np.array(["a", "b", "c"]), [5, 7, 6])
    values = rng.normal(size=18) + np.repeat([0.0, 0.8, -0.5], [5, 7, 6])
    eta = F._eta_squared(values, labels)
    k, n = 3, 18
    f_stat = f_oneway(*(values[labels == u] for u in "abc")).statistic
    assert (eta / (k - 1)) / ((1 - eta) / (n - k)) == pytest.approx(f_stat, rel=1e-10)
    assert F._eta_squared(np.repeat([1.0, 2.0], 3), np.repeat(["a", "b"], 3)) == pytest.approx(1.0)
    assert np.isnan(F._eta_squared(np.ones(6), np.repeat(["a", "b"], 3)))
    assert np.isnan(F._eta_squared(values, np.full(18, "a")))


def test_label_colours_stable_and_neutral():
    a = F.label_colours(["b", "a", "test", "a"])
    b = F.label_colours(["a", "test", "b"])
    assert a == b
    assert a["test"] == (0.0, 0.0, 0.0) and a["a"] != a["b"]
    assert F.group_colour(-1) == F.label_colours([F.UNGROUPED])[F.UNGROUPED]


# ------------------------------------------------------------------ files
def test_deterministic_bytes(tmp_path, demo_data):
    # one framing and two rows keep it quick; the 3-D speech panel is included
    small = {"framed": {"robot": demo_data["hands"]}, "group_framings": ["robot"] * 4}
    a = _grouped(tmp_path, demo_data, "a.png", **small).read_bytes()
    b = _grouped(tmp_path, demo_data, "b.png", **small).read_bytes()
    assert a == b
    runs = _runs(demo_data)
    r1 = F.reproductions(tmp_path / "r1.png", runs, task_order=["a", "b", "c"], dpi=DPI)
    r2 = F.reproductions(tmp_path / "r2.png", runs, task_order=["a", "b", "c"], dpi=DPI)
    assert r1.read_bytes() == r2.read_bytes()


def test_atomic_write_and_no_stray_files(tmp_path, demo_data, monkeypatch):
    out = tmp_path / "sub" / "speech.png"
    rc_before = dict(mpl.rcParams)
    F.speech_projection(out, demo_data["speech"], demo_data["labels_true"], dpi=DPI)
    assert mpl.rcParams == rc_before  # the fixed style does not leak into the caller's
    assert sorted(p.name for p in out.parent.iterdir()) == ["speech.png"]
    old = out.read_bytes()
    # overwriting replaces the file in place
    F.speech_projection(out, demo_data["speech"], demo_data["labels_true"], title="x", dpi=DPI)
    assert out.read_bytes() != old
    assert sorted(p.name for p in out.parent.iterdir()) == ["speech.png"]
    # a failure half-way through writing leaves the previous figure and no temporary file
    current = out.read_bytes()

    def broken(self, fh, **kw):
        fh.write(b"\x89PNG half")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(OSError, match="disk full"):
        F.speech_projection(out, demo_data["speech"], demo_data["labels_true"], dpi=DPI)
    assert out.read_bytes() == current
    assert sorted(p.name for p in out.parent.iterdir()) == ["speech.png"]


# ------------------------------------------------------------------ argument errors
def test_argument_errors_are_bugs_not_user_input(tmp_path, demo_data):
    """Figures get arrays from our own code: a wrong one is a ValueError with a
    traceback (exit 1), never the user-facing InputError (exit 2)."""
    d = demo_data
    with pytest.raises(ValueError) as e:
        F.speech_projection(tmp_path / "x.jpg", d["speech"], d["labels_true"])
    assert not isinstance(e.value, InputError)
    with pytest.raises(ValueError, match="PNG"):
        F.speech_projection(tmp_path / "x.jpg", d["speech"], d["labels_true"])
    with pytest.raises(ValueError, match="framed"):
        _grouped(tmp_path, d, framed={"robot": d["hands"][:5]})
    with pytest.raises(ValueError, match="group_framings"):
        _grouped(tmp_path, d, group_framings=["robot", "nowhere", "robot", None])
    with pytest.raises(ValueError, match="labels"):
        _grouped(tmp_path, d, labels=np.array([0, 0, 1, 1, 7, 2]))
    with pytest.raises(ValueError, match="order"):
        F.membership_matrix(tmp_path / "m.png", np.ones((2, 6)), np.zeros(6, int), d["labels_true"])
    with pytest.raises(ValueError, match="delta"):
        F.affinity_matrix(
            tmp_path / "a.png", np.ones((1, 6, 5)), ["r"], np.arange(6), d["labels_true"]
        )
    with pytest.raises(ValueError, match="task_order"):
        F.reproductions(tmp_path / "r.png", _runs(d), task_order=["a", "b"])
    with pytest.raises(ValueError, match="names"):
        F.context_channels(tmp_path / "c.png", np.ones((6, 2)), ["x"], d["labels_true"])
    assert not list(tmp_path.iterdir())  # nothing is written for bad input
