"""The experiment report: ``report.json``, ``report.md``, figures and videos.

The JSON is the machine-readable record (keys documented in ``docs/report.md``);
the Markdown shows the default learner and the paper's learner side by side, on
the same demonstrations, next to what the paper reports.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gavagai.evaluation.tables import markdown_table
from gavagai.evaluation.tracking import tracking_markdown
from gavagai.io import name_part

if TYPE_CHECKING:
    from gavagai.experiment import LearnerEvaluation

#: What the paper reports (section IV), for the side-by-side table.
PAPER_REPORTS = {
    "exp1": "5 groups of 4 found, all framings right; 18/20 reproductions adequate "
    "(two triangle runs drift into the middle)",
    "exp2": "6 of 7 tasks grouped (task 7 never); about 5% wrong selections on task 4",
}


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    return x


@dataclass(frozen=True)
class RunRecord:
    """One reproduction as ``report.json`` lists it: the test, the group the learner
    chose for it (and that group's majority task), and the judgement of the run
    (:func:`gavagai.evaluation.metrics.reproduction_success`'s dict)."""

    test: str
    task: str
    group: int
    group_task: str | None
    framing: str
    judged: dict

    @classmethod
    def of(cls, rep, group_framings: list, group_tasks: dict) -> RunRecord:
        """The record of ``rep`` (:class:`gavagai.experiment.Reproduction`)."""
        g = rep.group
        return cls(
            rep.test.id, rep.test.task, g, group_tasks.get(str(g)), group_framings[g], rep.success
        )

    @property
    def success(self) -> bool:
        return bool(self.judged["success"])

    def to_json(self) -> dict:
        return {
            "test": self.test,
            "task": self.task,
            "group": self.group,
            "group_task": self.group_task,
            "framing": self.framing,
            **self.judged,
        }


@dataclass(frozen=True)
class ReproductionSummary:
    """A learner's reproductions: success over all and per task, then every run."""

    runs: list[RunRecord]

    def to_json(self) -> dict:
        from gavagai.evaluation import metrics

        table = metrics.success_table([{"task": r.task, **r.judged} for r in self.runs])
        n_success = sum(r.success for r in self.runs)
        return {
            "success_rate": n_success / max(len(self.runs), 1),
            "n_success": n_success,
            "n": len(self.runs),
            "per_task": table["per_task"],
            "runs": [r.to_json() for r in self.runs],
        }


@dataclass(frozen=True)
class GroupSummary:
    """One found group (``group`` -1: the demonstrations no group kept).

    ``pieces``: how many of the grouping's groups the learner's regrouping by context
    joined into this one (1: none joined); ``split``: whether it is a part of a
    grouping's group that the regrouping split (:mod:`gavagai.learning.context_regroup`);
    ``split_by``: the rule of each split that made it (``"ends"`` or ``"route"``)
    and its separation; ``reassigned`` and ``adopted``: the members that the
    learner's reassignment moved here from another group, and that its adoption
    gave this group after the grouping had left them out.
    """

    group: int
    framing: str | None
    members: list[str]
    true_tasks: list[str]
    pieces: int = 1
    split: bool = False
    split_by: list[dict] = dataclasses.field(default_factory=list)
    reassigned: list[str] = dataclasses.field(default_factory=list)
    adopted: list[str] = dataclasses.field(default_factory=list)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LearnerSection:
    """One learner's section of ``report.json`` (``learners.<name>``, docs/report.md)."""

    evaluation: LearnerEvaluation
    groups: list[GroupSummary]
    reproduction: ReproductionSummary
    body_failures: dict[str, str]
    mujoco_warnings: int
    tracking: dict

    def to_json(self) -> dict:
        ev = self.evaluation
        return {
            "grouping": ev.grouping,
            "framing_accuracy": ev.framing_accuracy,
            "framing": ev.framing,
            "selection_accuracy": ev.selection_accuracy,
            "selection_per_task": ev.selection_per_task,
            "groups": [g.to_json() for g in self.groups],
            "reproduction": self.reproduction.to_json(),
            "body": {"failures": self.body_failures, "mujoco_warnings": self.mujoco_warnings},
            "tracking": {
                "reproduction_rms_mm": self.tracking["overall"].get("position_rms_mm"),
                "reproduction_max_mm": self.tracking["overall"].get("position_max_mm"),
                "reproduction": self.tracking,
            },
        }


#: Version of ``report.json``'s shape (docs/report.md); 2: any number of learners.
SCHEMA_VERSION = 2


def build_report(spec, demos, tests, results, evals, reps, replays) -> dict:
    """``report.json``: the run, then one section per learner (same demonstrations)."""
    from gavagai.evaluation.tracking import tracking_report

    tracking_replay = tracking_report(replays)

    report = {
        "schema_version": SCHEMA_VERSION,
        "experiment": spec.name,
        "seed": spec.seed,
        "main_learner": next(iter(results)),
        "n_demonstrations": len(demos),
        "n_tests": len(tests),
        "candidate_framings": list(spec.framings),
        "replay_mujoco_warnings": int(sum(r.warnings for r in replays.values())),
        "tracking": {
            "replay_rms_mm": tracking_replay["overall"].get("position_rms_mm"),
            "replay_max_mm": tracking_replay["overall"].get("position_max_mm"),
            "replay": tracking_replay,
        },
        "learners": {
            name: learner_section(res, evals[name], reps[name], demos).to_json()
            for name, res in results.items()
        },
        "paper_reports": PAPER_REPORTS.get(spec.name, ""),
    }
    return _jsonable(report)


def learner_section(result, ev: LearnerEvaluation, reps, demos) -> LearnerSection:
    """The section of one learner (``result``: :class:`gavagai.experiment.LearnerResult`)."""
    from gavagai.evaluation.tracking import tracking_report

    framings = result.learner.group_framings_
    return LearnerSection(
        evaluation=ev,
        groups=_groups(result, demos),
        reproduction=ReproductionSummary([RunRecord.of(r, framings, ev.group_tasks) for r in reps]),
        body_failures={r.test.id: r.run.failure for r in reps if r.run.failure is not None},
        mujoco_warnings=int(sum(r.run.warnings for r in reps)),
        tracking=tracking_report({r.test.id: r.run for r in reps if r.run.failure is None}),
    )


def _groups(result, demos) -> list[GroupSummary]:
    """The found groups in order, then the ungrouped demonstrations (if any)."""
    L = result.learner

    def summary(g: int, framing, members: np.ndarray) -> GroupSummary:
        ids, tasks = [demos[i].id for i in members], [demos[i].task for i in members]
        return GroupSummary(g, framing, ids, tasks, *origin(g), *moved(members))

    def moved(members: np.ndarray) -> list[list[str]]:
        """A group's members moved in by reassignment, then those adopted."""
        out = []
        for name in ("reassigned_", "adopted_"):
            rows = set(np.asarray(getattr(L, name, ()), int).tolist())
            out.append([demos[i].id for i in members if i in rows])
        return out

    def origin(g: int) -> tuple[int, bool, list[dict]]:
        """How many grouping groups this one joins, whether it is part of a split one,
        and the splits that made it."""
        if getattr(L, "regroup_", None) is None or g < 0:
            return 1, False, []
        first, here = np.asarray(L.grouping_.labels_), L.labels_ == g
        for name in ("reassigned_", "adopted_"):  # members that came after the regrouping
            here[np.asarray(getattr(L, name, ()), int)] = False
        sources = np.unique(first[here])
        rules = [
            {"rule": r["rule"], "separation": round(float(r["separation"]), 3)}
            for r in getattr(L.regroup_, "splits_of_", [[]] * L.n_groups_)[g]
        ]
        return len(sources), bool(np.any(np.isin(first, sources) & ~here)), rules

    out = [
        summary(g, L.group_framings_[g], np.flatnonzero(L.labels_ == g)) for g in range(L.n_groups_)
    ]
    ungrouped = np.flatnonzero(L.labels_ < 0)
    if len(ungrouped):
        out.append(summary(-1, None, ungrouped))
    return out


def _fmt(x, pct=False):
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if pct:
        return f"{100 * x:.0f}%"
    if isinstance(x, float):
        return f"{x:.3f}"
    return str(x)


def report_markdown(report: dict) -> str:
    """``report.md``: every learner side by side, then groups, tasks, runs, tracking."""
    L = report["learners"]
    lines = [
        f"# {report['experiment']}: report (seed {report['seed']})",
        "",
        f"{report['n_demonstrations']} unlabelled demonstrations, {report['n_tests']} test "
        f"contexts; candidate framings: {', '.join(report['candidate_framings'])}.",
        "",
        *_side_by_side(L),
    ]
    if report.get("paper_reports"):
        lines += [f"The paper reports: {report['paper_reports']}.", ""]
    lines += [
        "The paper learner is Algorithm 1 and the per-dimension Gaussian selection with "
        "the readings listed in docs/learners.md; the default learner's changes and the "
        "measurements behind them are listed there too.",
        "",
        "## Groups",
        "",
    ]
    for name, sec in L.items():
        lines += _groups_markdown(name, sec["groups"])
    for name, sec in L.items():
        lines += _per_task_markdown(name, sec)
    main = report["main_learner"]
    lines += _runs_markdown(main, L[main]["reproduction"]["runs"])
    lines += _tracking_markdown(report)
    lines += ["## Figures", ""]
    lines += [f"![{f}](figures/{f})" for f in report.get("figures", [])]
    timing = [(k, f"{v:.2f}") for k, v in report.get("timing_s", {}).items()]
    lines += ["", "## Timing (s)", "", *markdown_table(["stage", "seconds"], timing, "lr")]
    return "\n".join(lines) + "\n"


def _side_by_side(L: dict) -> list[str]:
    measures = [
        ("grouping ARI", lambda o: _fmt(o["grouping"]["ari"])),
        ("groups found", lambda o: str(o["grouping"]["n_groups"])),
        (
            "tasks recovered exactly",
            lambda o: f"{o['grouping']['tasks_recovered']}/{o['grouping']['n_tasks']}",
        ),
        ("framings right", lambda o: _fmt(o["framing_accuracy"], True)),
        ("group selection", lambda o: _fmt(o["selection_accuracy"], True)),
        (
            "reproduction success",
            lambda o: f"{o['reproduction']['n_success']}/{o['reproduction']['n']}",
        ),
    ]
    header = ["measure", *(f"{n} learner" for n in L)]
    rows = [[label, *(fn(sec) for sec in L.values())] for label, fn in measures]
    return [
        "## Learners side by side (same demonstrations)",
        "",
        *markdown_table(header, rows, "l" + "r" * len(L)),
        "",
        *_shared_policies_markdown(L),
    ]


def _shared_policies_markdown(L: dict) -> list[str]:
    """Which tasks were scored as one because they ask for the same policy."""
    shared = next(iter(L.values()), {}).get("grouping", {}).get("shared_policies", [])
    if not shared:
        return []
    classes = "; ".join(" and ".join(c) for c in shared)
    written = ", ".join(f"{n} {sec['grouping']['ari_as_written']:.3f}" for n, sec in L.items())
    return [
        f"Tasks that ask for the same policy (the same response up to its speed, in the "
        f"same framing): {classes}. No policy tells them apart, so one group for them "
        f"and one each are both scored right (docs/metrics.md). ARI against the tasks "
        f"as written: {written}.",
        "",
    ]


def _split_note(rules: list[dict]) -> str:
    """The label's note on the splits that made a group: rule and separation of each."""
    how = "; ".join(f"{r['rule']}, separation {r['separation']:.2f}" for r in rules)
    return f" (split by context: {how})" if how else " (split by context)"


def _groups_markdown(name: str, groups: list[dict]) -> list[str]:
    rows = []
    for gr in groups:
        label = "ungrouped" if gr["group"] < 0 else str(gr["group"])
        if gr.get("pieces", 1) > 1:
            label += f" (joined from {gr['pieces']} by context)"
        if gr.get("split"):
            label += _split_note(gr.get("split_by", []))
        marks = {m: " moved in" for m in gr.get("reassigned", [])}
        marks |= {m: " adopted" for m in gr.get("adopted", [])}
        members = ", ".join(
            f"{m} ({t}{marks.get(m, '')})"
            for m, t in zip(gr["members"], gr["true_tasks"], strict=True)
        )
        rows.append([label, gr["framing"] or "-", members])
    header = ["group", "framing", "members (true task)"]
    return [f"**{name} learner**", "", *markdown_table(header, rows, "r"), ""]


def _per_task_markdown(name: str, sec: dict) -> list[str]:
    per = sec["reproduction"]["per_task"]
    rows = []
    for task, rec in sec["grouping"]["per_task"].items():
        fr = sec["framing"].get("per_task", {}).get(task)
        row = per.get(task, {})
        rows.append(
            [
                task,
                _fmt(rec),
                _fmt(fr),
                _fmt(sec["selection_per_task"].get(task), True),
                f"{row.get('n_success', 0)}/{row.get('n', 0)}",
            ]
        )
    header = ["task", "recovered", "framing", "selection", "reproduction success"]
    return [f"## Per task ({name} learner)", "", *markdown_table(header, rows, "lllrr"), ""]


def _runs_markdown(name: str, runs: list[dict]) -> list[str]:
    rows = []
    for r in runs:
        m = {k: v for k, v in r.get("metrics", {}).items() if isinstance(v, int | float)}
        ms = ", ".join(f"{k}={v:.3g}" for k, v in list(m.items())[:5])
        if r.get("failed"):
            ms += "; failed: " + ", ".join(r["failed"])
        if r.get("body_failure"):
            ms += f" ({r['body_failure']})"
        group = f"{r['group']} ({r['group_task']})"
        rows.append([r["test"], r["task"], group, r["framing"], _fmt(bool(r["success"])), ms])
    header = ["test", "task", "selected group (its task)", "framing", "success", "metrics"]
    return [f"## Reproductions ({name} learner)", "", *markdown_table(header, rows), ""]


def _tracking_markdown(report: dict) -> list[str]:
    t = report["tracking"]
    lines = [
        "## Tracking",
        "",
        f"Kinesthetic replay of the demonstrations: position error RMS "
        f"{_fmt(t['replay_rms_mm'])} mm (max {_fmt(t['replay_max_mm'])} mm), after the "
        f"first {t['replay']['settle_s']} s.",
        "",
    ]
    for name, sec in report["learners"].items():
        r = sec["tracking"]
        lines.append(
            f"Closed-loop reproductions ({name} learner): RMS "
            f"{_fmt(r['reproduction_rms_mm'])} mm (max {_fmt(r['reproduction_max_mm'])} mm)."
        )
    lines += ["", "### Replays", "", tracking_markdown(t["replay"])]
    main = report["main_learner"]
    lines += [f"### Reproductions ({main} learner)", ""]
    lines += [tracking_markdown(report["learners"][main]["tracking"]["reproduction"])]
    return lines


def write_report(folder: Path, report: dict) -> None:
    from gavagai.io import write_text_atomic

    write_text_atomic(folder / "report.json", json.dumps(report, indent=1))
    write_text_atomic(folder / "report.md", report_markdown(report))


def write_figures(folder: Path, spec, demos, tests, results: dict, reps: dict) -> list[str]:
    """Every figure of the run (docs/report.md); returns the file names."""
    from gavagai.evaluation import figures

    folder.mkdir(parents=True, exist_ok=True)
    truth = [d.task for d in demos]
    names = []
    for name, res in results.items():
        names += _learner_figures(folder, spec, demos, tests, name, res)
    main = results[next(iter(results))]
    figures.context_channels(
        folder / "context.png",
        main.demo_contexts,
        main.encoder.names_,
        truth,
        title="context dimensions of the demonstrations (coloured by true task)",
    )
    names.append("context.png")
    for name, res in results.items():
        names.append(_reproductions_figure(folder, spec, name, res, reps[name]))
    return names


def _channel_columns(encoder, channel: str) -> list[int]:
    """The context columns of ``channel`` (none when the context lacks it)."""
    cols = encoder.columns_.get(channel)
    return [] if cols is None else list(range(cols.start, cols.stop))


def _learner_figures(folder: Path, spec, demos, tests, name: str, res) -> list[str]:
    from gavagai.evaluation import figures
    from gavagai.evaluation.metrics import majority_tasks
    from gavagai.perception.framings import get_framing

    L = res.learner
    truth = [d.task for d in demos]
    order = np.argsort([spec.task_names.index(t) for t in truth], kind="stable")
    framed = {
        f: [get_framing(f).states(d.perceived.hand, d.object, d.start) for d in demos]
        for f in spec.framings
    }
    maj = majority_tasks(L.labels_, truth)
    speech_idx = _channel_columns(res.encoder, "speech")
    gest_idx = _channel_columns(res.encoder, "gesture")
    figures.grouped_demonstrations(
        folder / f"groups_{name}.png",
        framed=framed,
        labels=L.labels_,
        group_framings=L.group_framings_,
        group_names=[f"group {g} (true: {maj.get(g) or 'tie'})" for g in range(L.n_groups_)],
        objects=np.array([d.object for d in demos]),
        speech=res.demo_contexts[:, speech_idx],
        starts=np.array([d.start for d in demos]),
        gestures=res.demo_contexts[:, gest_idx] if gest_idx else None,
        title=f"{spec.name}: grouped demonstrations ({name} learner)",
    )
    figures.affinity_matrix(
        folder / f"distances_{name}.png",
        L.delta_,
        list(spec.framings),
        order,
        truth,
        title=f"policy distance per framing ({name})",
    )
    names = [f"groups_{name}.png", f"distances_{name}.png"]
    if L.memberships_ is not None:
        figures.membership_matrix(
            folder / f"memberships_{name}.png",
            L.memberships_,
            order,
            truth,
            title=f"Algorithm 1 memberships ({name})",
        )
        names.append(f"memberships_{name}.png")
    for channel, idx, draw in (
        ("speech", speech_idx, figures.speech_projection),
        ("gesture", gest_idx, figures.gesture_projection),
    ):
        if idx:
            draw(
                folder / f"{channel}_{name}.png",
                np.concatenate([res.demo_contexts[:, idx], res.test_contexts[:, idx]]),
                truth + [f"test {t.task}" for t in tests],
                title=f"{channel} projection ({len(idx)}-D; first 3 shown) - {name}",
            )
            names.append(f"{channel}_{name}.png")
    return names


def _reproductions_figure(folder: Path, spec, name: str, res, reps) -> str:
    from gavagai.evaluation import figures
    from gavagai.teacher.responses import nominal_shape

    runs = [
        {
            "task": r.test.task,
            "hand": r.run.hand,
            "object0": r.test.object,
            "object_final": r.run.object[-1],
            "start": r.test.start,
            "selected": f"group {r.group}",
            "framing": res.learner.group_framings_[r.group],
            "success": bool(r.success["success"]),
            "ghost": nominal_shape(spec.task(r.test.task).response, r.test.start, r.test.object),
        }
        for r in reps
    ]
    fname = f"reproductions_{name}.png"
    figures.reproductions(
        folder / fname,
        runs,
        task_order=list(spec.task_names),
        title=f"{spec.name}: reproductions ({name} learner)",
    )
    return fname


def write_videos(folder: Path, spec, reps, main, progress=None) -> None:
    from gavagai.body.render import VideoSettings, render_video
    from gavagai.teacher.responses import nominal_shape

    settings = VideoSettings(spec.video.width, spec.video.height, spec.video.fps)
    for r in reps:
        task = spec.task(r.test.task)
        ghost = nominal_shape(task.response, r.test.start, r.test.object)
        ok = "ok" if r.success["success"] else "FAIL"
        title = (
            f"{r.test.id} task {r.test.task} -> group {r.group} "
            f"[{main.learner.group_framings_[r.group]}] {ok}"
        )
        name = f"{r.test.id}_{name_part(r.test.task)}.mp4"
        render_video(r.run, folder / name, settings, ghosts=[ghost], title=title)
        if progress is not None:
            progress.update(1)
