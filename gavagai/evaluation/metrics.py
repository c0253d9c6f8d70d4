"""Task-success metrics: did the learner group the tasks, and did each reproduction do the task?

The paper judged its reproductions by eye ("adequate", "drifts into the middle").
This module replaces the eye by measurements with written thresholds, one rule per
response kind, so that a run of the study ends in numbers that can be compared
between learners and seeds. The thresholds, and why a careful human rater would
draw the line there, are in ``docs/metrics.md``; the checks were calibrated on the
synthetic teacher's own demonstrations (which must pass) and on demonstrations of
other tasks (which must fail).

Three levels:

* :func:`grouping_scores` and :func:`framing_accuracy` score the learner's
  grouping of the unlabelled demonstrations and the framing it gave each group;
* :func:`reproduction_success` judges one reproduction against the task it should
  have performed, per response kind, and returns the metrics, the thresholds, the
  checks and ``success``;
* :func:`success_table` aggregates reproductions per task.

All coordinates are paper units in the robot frame unless said otherwise;
reproductions are sampled at ``rate_hz`` (20 Hz), start at rest at the hand start
and include the approach to the figure. Every returned value is a plain Python
``float``, ``int``, ``bool``, ``str``, ``None``, list or dict, so results go to JSON
as they are.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence

import numpy as np
from sklearn.metrics import adjusted_rand_score

from gavagai.errors import bad_argument
from gavagai.evaluation.shapes import as_path as _as_path
from gavagai.teacher.kinds import Attempt, Circle, Lasa, Push, Reach, Response, Square

__all__ = [
    "CIRCLE",
    "LASA",
    "POLYGON",
    "PUSH",
    "REACH",
    "equivalent_framings",
    "framing_accuracy",
    "grouping_scores",
    "policy_classes",
    "reproduction_success",
    "success_table",
]

# The thresholds live with each kind (gavagai/teacher/kinds/) and are copied into
# every result, so that a report says what it used; docs/metrics.md gives the
# reasons behind each number. Re-exported here for readers of the metrics.
CIRCLE, POLYGON, LASA, PUSH, REACH = (
    Circle.thresholds,
    Square.thresholds,
    Lasa.thresholds,
    Push.thresholds,
    Reach.thresholds,
)


# ------------------------------------------------------------------ grouping


def _as_labels(labels_pred, n: int) -> np.ndarray:
    pred = np.asarray(labels_pred)
    if pred.shape != (n,):
        raise bad_argument("labels_pred", f"expected shape ({n},), got {pred.shape}")
    if pred.size and not np.issubdtype(pred.dtype, np.integer):
        if not np.all(np.equal(np.mod(pred, 1), 0)):
            raise bad_argument("labels_pred", "group labels must be integers (-1: ungrouped)")
        pred = pred.astype(np.int64)
    if np.any(pred < -1):
        raise bad_argument("labels_pred", "group labels must be >= -1 (-1: ungrouped)")
    return pred.astype(np.int64)


def _singletons(pred: np.ndarray) -> np.ndarray:
    """Give every ungrouped (-1) demonstration a cluster label of its own."""
    out = pred.copy()
    free = np.flatnonzero(out < 0)
    base = int(out.max(initial=-1)) + 1
    out[free] = base + np.arange(free.size)
    return out


def policy_classes(tasks: Sequence) -> dict[str, str]:
    """Task name -> its policy class: the tasks that ask for the same policy share one.

    Two tasks share a class when their responses are equal once their nominal
    speeds are set aside and their true framings have the same name. Then the hand
    is asked to move in the same direction from every framed state, only faster or
    slower: policy similarity (directions, appendix VI-A) cannot tell them apart, a
    learner that groups by policy is right to give them one group triggered by both
    contexts, and each reproduction is still judged against its own task. Only this
    equality counts, never a resemblance (two reaches to the origin with different
    triggers do; a circle of radius 0.62 and one of 0.77 do not).

    Parameters
    ----------
    tasks : sequence of :class:`gavagai.teacher.spec.Task`

    Returns
    -------
    dict
        Each task's class name: its own name when no other task shares its policy,
        else the class's task names joined by ``" = "`` in spec order.
    """
    key_of = {t.name: (_path_key(t.response), t.framing) for t in tasks}
    members: dict[tuple[str, str], list[str]] = defaultdict(list)
    for name, key in key_of.items():
        members[key].append(name)
    label = {}
    for key, names in members.items():
        joined = " = ".join(names)
        while len(names) > 1 and joined in key_of:  # a task may be named "a = b"
            joined = f"({joined})"
        label[key] = joined
    return {name: label[key] for name, key in key_of.items()}


def _path_key(response: Response) -> str:
    """The response's kind and every field but its speed (``repr`` is exact for floats)."""
    fields = [(f.name, getattr(response, f.name)) for f in dataclasses.fields(response)]
    return repr((response.kind, [(k, v) for k, v in fields if k != "speed"]))


def grouping_scores(
    labels_true: Sequence[str],
    labels_pred: np.ndarray,
    classes: Mapping[str, str] | None = None,
) -> dict:
    """Score the learner's grouping of demonstrations against the true tasks.

    Parameters
    ----------
    labels_true : sequence of str
        The task of each demonstration (ground truth).
    labels_pred : array of int, shape (n,)
        The learner's group of each demonstration; ``-1`` means left out of every
        group (the paper's outliers below the membership cut-off).
    classes : mapping task -> policy class, optional
        From :func:`policy_classes`. The tasks of one class may be grouped together
        or apart, both are right: where the learner gave them one group (their
        ``group_of_task`` coincide), they are scored as one task (that group
        recovers each of them, and ``ari`` counts them as one), else as written.
        ``ari_as_written`` keeps the ARI against the tasks as written.

    Returns
    -------
    dict
        ``ari``: adjusted Rand index (scikit-learn), where each ungrouped
        demonstration counts as a cluster of its own, so that leaving a task out
        costs as much as splitting it into singletons, and leaving everything out
        scores 0 rather than looking like one perfect cluster; ``n_groups``: groups
        with at least two members; ``tasks_recovered``: tasks whose demonstrations
        are exactly the members of one group (no more, no fewer); ``n_tasks``;
        ``per_task``: task -> recovered; ``group_of_task``: task -> the group
        holding most of its demonstrations (ungrouped ones count as singletons),
        ``None`` when no group holds more than any other (a tie, or all ungrouped);
        ``ari_as_written``: the ARI against the tasks themselves; ``shared_policies``:
        the classes of more than one task, as lists of task names; ``scored_as``:
        task -> the label it was scored as (itself, or its class where merged).
    """
    labels_true = [str(x) for x in labels_true]
    written = _task_scores(labels_true, labels_pred)
    if classes is None:
        return written
    missing = sorted(set(labels_true) - set(classes))
    if missing:
        raise bad_argument("classes", f"no policy class for task {missing[0]!r}")
    tasks = list(dict.fromkeys(labels_true))
    by_class: dict[str, list[str]] = defaultdict(list)
    for t in tasks:
        by_class[classes[t]].append(t)
    scored_as = _scored_as(by_class, written["group_of_task"])
    merged = any(scored_as[t] != t for t in tasks)  # else the tasks as written: no rescoring
    scored = _task_scores([scored_as[t] for t in labels_true], labels_pred) if merged else written
    per_task = {t: scored["per_task"][scored_as[t]] for t in tasks}
    shared = [names for names in by_class.values() if len(names) > 1]
    return scored | {
        "ari_as_written": written["ari"],
        "shared_policies": shared,
        "scored_as": scored_as,
        "tasks_recovered": int(sum(per_task.values())),
        "n_tasks": len(tasks),
        "per_task": per_task,
        "group_of_task": {t: scored["group_of_task"][scored_as[t]] for t in tasks},
    }


def _scored_as(by_class: Mapping[str, list[str]], group_of_task: dict) -> dict:
    """Each task's label for scoring: its policy class where the learner gave the
    class's tasks one group (their majority groups coincide), else the task itself."""
    out = {}
    for cls, names in by_class.items():
        groups = {group_of_task[t] for t in names}
        merged = len(names) > 1 and len(groups) == 1 and None not in groups
        out |= {t: cls if merged else t for t in names}
    return out


def _task_scores(labels_true: list[str], labels_pred) -> dict:
    """:func:`grouping_scores` with every task its own class."""
    pred = _as_labels(labels_pred, len(labels_true))
    full = _singletons(pred)
    ari = float(adjusted_rand_score(labels_true, full)) if len(labels_true) else 1.0
    sizes = Counter(int(g) for g in pred if g >= 0)
    tasks = list(dict.fromkeys(labels_true))
    per_task: dict[str, bool] = {}
    group_of_task: dict[str, int | None] = {}
    for task in tasks:
        members = [i for i, t in enumerate(labels_true) if t == task]
        counts = Counter(int(full[i]) for i in members)
        best = counts.most_common()
        top, n_top = best[0]
        tie = len(best) > 1 and best[1][1] == n_top
        grouped = top in sizes  # a real group, not an ungrouped demo's singleton
        group_of_task[task] = top if grouped and not tie else None
        per_task[task] = bool(grouped and n_top == len(members) and sizes[top] == len(members))
    return {
        "ari": ari,
        "n_groups": int(sum(1 for n in sizes.values() if n >= 2)),
        "tasks_recovered": int(sum(per_task.values())),
        "n_tasks": len(tasks),
        "per_task": per_task,
        "group_of_task": group_of_task,
        "ari_as_written": ari,
        "shared_policies": [],
        "scored_as": {t: t for t in tasks},
    }


def majority_tasks(labels: np.ndarray, truth: Sequence[str]) -> dict[int, str | None]:
    """Group -> the true task most of its members show; ``None`` on a tie (scoring only).

    The one rule for "a group's task" (selection scores, figures, reports): it
    depends on the members alone, never on set or hash order.
    """
    out: dict[int, str | None] = {}
    labels = np.asarray(labels)
    for g in sorted({int(x) for x in labels if x >= 0}):
        best = Counter(str(truth[i]) for i in np.flatnonzero(labels == g)).most_common()
        tie = len(best) > 1 and best[1][1] == best[0][1]
        out[g] = None if tie else best[0][0]
    return out


#: A framing centred on a point, and the same framing turned towards the hand
#: start (its first axis through the start); the point each is centred on.
ROTATED_PARTNERS: dict[str, tuple[str, str]] = {
    "object": ("start-object", "object"),
    "start-object": ("object", "object"),
    "robot": ("start-origin", "origin"),
    "start-origin": ("robot", "origin"),
}


def _is_centre(point, ref: str) -> bool:
    """Whether ``point`` (a response's :class:`Point`) is exactly the named point."""
    if ref == "origin" and point.ref == "fixed":
        return tuple(point.xy) == (0.0, 0.0)
    return point.ref == ref and tuple(point.xy) == (0.0, 0.0)


def equivalent_framings(tasks: Sequence) -> dict[str, frozenset[str]]:
    """Task name -> the framings that are right for it: the true one and, where the
    teacher proves them the same, its rotated partner.

    A framing and its rotated partner (:data:`ROTATED_PARTNERS`: "object" and
    "start-object", "robot" and "start-origin") share their origin and differ by a
    rotation towards the hand start. When the response's demonstrations are
    unchanged in distribution by any rotation about that origin that turns the
    start with them (``rotation_symmetric``: a circle centred on it, a reach to
    it), both framings see the same movements, and both are right. A circle
    anywhere else, a square (symmetric under quarter turns only) or a reach to a
    fixed point off the origin keep their one framing.
    """
    right = {}
    for t in tasks:
        names = {t.framing}
        partner = ROTATED_PARTNERS.get(t.framing)
        resp = t.response
        if partner and resp.rotation_symmetric and resp.anchor_field:
            if _is_centre(getattr(resp, resp.anchor_field), partner[1]):
                names.add(partner[0])
        right[t.name] = frozenset(names)
    return right


def framing_accuracy(
    group_of_task: Mapping[str, int | None],
    group_framings: Sequence[str] | Mapping[int, str],
    true_framings: Mapping[str, str],
    equivalent: Mapping[str, frozenset[str]] | None = None,
) -> dict:
    """Fraction of tasks whose group carries the task's true framing.

    Parameters
    ----------
    group_of_task : mapping task -> group index or None
        As returned by :func:`grouping_scores` (recovered or majority group).
    group_framings : sequence or mapping group index -> framing name
        The framing the learner chose for each group.
    true_framings : mapping task -> framing name
        Ground truth from the spec.
    equivalent : mapping task -> set of framing names, optional
        The framings that count as right for a task besides the true one
        (:func:`equivalent_framings`); None: only the true one.

    Returns
    -------
    dict
        ``accuracy`` over all tasks (a task without a group counts as wrong),
        ``accuracy_assigned`` over the tasks that have a group (None if none has),
        ``n_tasks``, ``n_assigned``, ``per_task``: task -> correct, and
        ``predicted``: task -> the group's framing (None without a group).

    Notes
    -----
    Only a name match counts (with the true framing or one of ``equivalent``):
    "robot+object" for a "robot" task is wrong, although it contains the right
    coordinates, because the learner must then model a policy in twice as many
    dimensions, half of them irrelevant.
    """
    per_task: dict[str, bool] = {}
    predicted: dict[str, str | None] = {}
    for task, truth in true_framings.items():
        g = group_of_task.get(task)
        name = None
        if g is not None:
            try:
                name = str(group_framings[g])
            except (IndexError, KeyError):
                raise bad_argument("group_framings", f"no framing for group {g}") from None
        predicted[task] = name
        right = {truth} | set((equivalent or {}).get(task, ()))
        per_task[task] = bool(name is not None and name in right)
    n = len(per_task)
    assigned = [t for t, name in predicted.items() if name is not None]
    return {
        "accuracy": float(np.mean(list(per_task.values()))) if n else 1.0,
        "accuracy_assigned": float(np.mean([per_task[t] for t in assigned])) if assigned else None,
        "n_tasks": n,
        "n_assigned": len(assigned),
        "per_task": per_task,
        "predicted": predicted,
    }


def _plain(x):
    """Numpy scalars to Python ones, recursively, for JSON."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer | int):
        return int(x)
    if isinstance(x, np.floating | float):
        return float(x)
    return x


def reproduction_success(  # noqa: PLR0913 (keyword-only)
    response: Response,
    start: np.ndarray,
    object_initial: np.ndarray,
    hand: np.ndarray,
    object_path: np.ndarray | None = None,
    *,
    demos: Sequence[np.ndarray] | None = None,
    framed_hand: np.ndarray | None = None,
    rate_hz: float = 20.0,
    task: str | None = None,
) -> dict:
    """Judge one reproduction against the task it should have performed.

    Parameters
    ----------
    response : Response
        The true task's response (from the spec), of any registered kind: its
        ``judge`` measures the reproduction (``gavagai/teacher/kinds/``).
    start : array of shape (2,)
        The hand's start in this test context.
    object_initial : array of shape (2,)
        The object's position at the start of the reproduction.
    hand : array of shape (T, 2)
        The reproduced hand path, sampled at ``rate_hz``, from the start at rest,
        approach included.
    object_path : array of shape (T, 2), optional
        Where the object was at each sample; required for a push.
    demos : list of arrays (T_i, d), optional
        The true task's demonstrations in the task's true framing; required for
        LASA responses (the only kind without a fixed ideal figure: the 7 human
        strokes differ, so the reproduction is compared with the demonstrations).
    framed_hand : array of shape (T, d), optional
        The reproduction in the same framing as ``demos``; required for LASA.
    rate_hz : float
        Sampling rate of ``hand`` (for the reach's final speed).
    task : str, optional
        The task's name, copied into the result for :func:`success_table`.

    Returns
    -------
    dict
        ``task``, ``kind``, ``success`` (all checks passed), ``checks`` (name ->
        bool), ``failed`` (names of the failed checks), ``metrics`` (name -> float)
        and ``thresholds`` (name -> float, the values used). The rules per kind
        are in ``docs/metrics.md``.

    Raises
    ------
    ValueError
        For malformed arrays, or a push without ``object_path`` / a LASA
        response without ``demos`` and ``framed_hand`` (our code's bug, not
        user input: a traceback, exit 1).
    """
    start = _as_path(np.reshape(start, (1, -1)), "start")[0]
    obj = _as_path(np.reshape(object_initial, (1, -1)), "object_initial")[0]
    hand = _as_path(hand, "hand")
    if not rate_hz > 0:
        raise bad_argument("rate_hz", f"must be positive, got {rate_hz}")
    if not isinstance(response, Response):
        raise TypeError(f"not a response: {response!r}")
    attempt = Attempt(start, obj, hand, object_path, demos, framed_hand, rate_hz)
    metrics, checks, thresholds = response.judge(attempt)
    checks = {k: bool(v) for k, v in checks.items()}
    return _plain(
        {
            "task": task,
            "kind": response.kind,
            "success": all(checks.values()),
            "checks": checks,
            "failed": [k for k, v in checks.items() if not v],
            "metrics": metrics,
            "thresholds": thresholds,
        }
    )


def body_failure(task: str, kind: str, reason: str) -> dict:
    """The result of a reproduction the body stopped (a non-finite command, MuJoCo):
    unsuccessful, with the reason, in the shape of :func:`reproduction_success`."""
    return {
        "task": task,
        "kind": kind,
        "success": False,
        "checks": {"body": False},
        "failed": ["body"],
        "metrics": {},
        "thresholds": {},
        "body_failure": reason,
    }


def success_table(results: Sequence[dict]) -> dict:
    """Success per task over many reproductions, and over all of them.

    Parameters
    ----------
    results : list of dict
        Outputs of :func:`reproduction_success` with their ``task`` set.

    Returns
    -------
    dict
        ``per_task``: task -> ``n``, ``n_success``, ``rate``, ``kind``,
        ``failed`` (check name -> how many reproductions failed it) and
        ``metrics`` (mean of each metric over the task's reproductions, NaN-free
        metrics only); ``overall``: ``n``, ``n_success``, ``rate``.
    """
    by_task: dict[str, list[dict]] = defaultdict(list)
    for i, r in enumerate(results):
        name = r.get("task")
        if name is None:
            raise bad_argument(f"results[{i}].task", "missing: pass task= to the scorer")
        by_task[str(name)].append(r)
    per_task = {}
    for name, rs in by_task.items():
        keys = list(dict.fromkeys(k for r in rs for k in r["metrics"]))
        means = {}
        for k in keys:
            vals = [r["metrics"][k] for r in rs if k in r["metrics"]]
            vals = [float(v) for v in vals if v is not None and math.isfinite(float(v))]
            if vals:
                means[k] = float(np.mean(vals))
        fails = Counter(f for r in rs for f in r["failed"])
        n_ok = sum(bool(r["success"]) for r in rs)
        per_task[name] = {
            "kind": rs[0].get("kind"),
            "n": len(rs),
            "n_success": n_ok,
            "rate": n_ok / len(rs),
            "failed": dict(fails),
            "metrics": means,
        }
    n = sum(t["n"] for t in per_task.values())
    n_ok = sum(t["n_success"] for t in per_task.values())
    return {
        "per_task": per_task,
        "overall": {"n": n, "n_success": n_ok, "rate": n_ok / n if n else None},
    }
