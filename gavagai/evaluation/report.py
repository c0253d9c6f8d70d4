"""The experiment report: ``report.json``, ``report.md``, figures and videos.

The JSON is the machine-readable record (keys documented in ``docs/report.md``);
the Markdown shows the default learner and the paper's learner side by side, on
the same demonstrations, next to what the paper reports.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gavagai.evaluation.tracking import tracking_markdown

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


def _reproduction_summary(reps, result, group_tasks) -> dict:
    from gavagai.evaluation import metrics

    table = metrics.success_table([{"task": r.test.task, **r.success} for r in reps])
    n_success = sum(bool(r.success["success"]) for r in reps)
    return {
        "success_rate": n_success / max(len(reps), 1),
        "n_success": n_success,
        "n": len(reps),
        "per_task": table["per_task"],
        "runs": [
            {
                "test": r.test.id,
                "task": r.test.task,
                "group": r.group,
                "group_task": group_tasks.get(str(r.group)),
                "framing": result.learner.group_framings_[r.group],
                **r.success,
            }
            for r in reps
        ],
    }


def build_report(
    spec,
    demos,
    tests,
    main,
    other,
    evals,
    reps,
    tracking_replay,
    tracking_repro,
    timing,
    reps_other=None,
):
    ev_main, ev_other = evals[main.variant], evals[other.variant]
    report = {
        "experiment": spec.name,
        "seed": spec.seed,
        "learner": main.variant,
        "n_demonstrations": len(demos),
        "n_tests": len(tests),
        "candidate_framings": list(spec.framings),
        "grouping": ev_main["grouping"],
        "framing_accuracy": ev_main["framing_accuracy"],
        "framing": ev_main["framing"],
        "selection_accuracy": ev_main["selection_accuracy"],
        "selection_per_task": ev_main["selection_per_task"],
        "groups": _groups(main, demos),
        "reproduction": _reproduction_summary(reps, main, ev_main["group_tasks"]),
        "tracking": {
            "replay_rms_mm": tracking_replay["overall"].get("position_rms_mm"),
            "replay_max_mm": tracking_replay["overall"].get("position_max_mm"),
            "reproduction_rms_mm": tracking_repro["overall"].get("position_rms_mm"),
            "reproduction_max_mm": tracking_repro["overall"].get("position_max_mm"),
            "replay": tracking_replay,
            "reproduction": tracking_repro,
        },
        other.variant: {
            "grouping": ev_other["grouping"],
            "framing_accuracy": ev_other["framing_accuracy"],
            "framing": ev_other["framing"],
            "selection_accuracy": ev_other["selection_accuracy"],
            "selection_per_task": ev_other["selection_per_task"],
            "groups": _groups(other, demos),
            **(
                {"reproduction": _reproduction_summary(reps_other, other, ev_other["group_tasks"])}
                if reps_other is not None
                else {}
            ),
        },
        "paper_reports": PAPER_REPORTS.get(spec.name, ""),
        "timing_s": timing,
    }
    return _jsonable(report)


def _groups(result, demos) -> list[dict]:
    L = result.learner
    out = []
    for g in range(L.n_groups_):
        members = np.flatnonzero(L.labels_ == g)
        out.append(
            {
                "group": g,
                "framing": L.group_framings_[g],
                "members": [demos[i].id for i in members],
                "true_tasks": [demos[i].task for i in members],
            }
        )
    ungrouped = np.flatnonzero(L.labels_ < 0)
    if len(ungrouped):
        out.append(
            {
                "group": -1,
                "framing": None,
                "members": [demos[i].id for i in ungrouped],
                "true_tasks": [demos[i].task for i in ungrouped],
            }
        )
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
    main = report["learner"]
    other = "paper" if main == "default" else "default"
    o = report[other]
    g, og = report["grouping"], o["grouping"]
    lines = [
        f"# {report['experiment']}: report (seed {report['seed']})",
        "",
        f"{report['n_demonstrations']} unlabelled demonstrations, {report['n_tests']} test "
        f"contexts; candidate framings: {', '.join(report['candidate_framings'])}.",
        "",
        "## Learners side by side (same demonstrations)",
        "",
        f"| measure | {main} learner | {other} learner |",
        "|---|---:|---:|",
        f"| grouping ARI | {_fmt(g['ari'])} | {_fmt(og['ari'])} |",
        f"| groups found | {g['n_groups']} | {og['n_groups']} |",
        f"| tasks recovered exactly | {g['tasks_recovered']}/{g['n_tasks']} | "
        f"{og['tasks_recovered']}/{og['n_tasks']} |",
        f"| framings right | {_fmt(report['framing_accuracy'], True)} | "
        f"{_fmt(o['framing_accuracy'], True)} |",
        f"| group selection | {_fmt(report['selection_accuracy'], True)} | "
        f"{_fmt(o['selection_accuracy'], True)} |",
        f"| reproduction success | {report['reproduction']['n_success']}/"
        f"{report['reproduction']['n']} | "
        + (
            f"{o['reproduction']['n_success']}/{o['reproduction']['n']} |"
            if "reproduction" in o
            else "(not run) |"
        ),
        "",
    ]
    if report.get("paper_reports"):
        lines += [f"The paper reports: {report['paper_reports']}.", ""]
    lines += [
        "The paper learner is Algorithm 1 and the per-dimension Gaussian selection with "
        "the readings listed in docs/learners.md; the default learner's changes and the "
        "measurements behind them are listed there too.",
        "",
    ]
    lines += ["## Groups", ""]
    for name, groups in ((main, report["groups"]), (other, o["groups"])):
        lines += [
            f"**{name} learner**",
            "",
            "| group | framing | members (true task) |",
            "|---:|---|---|",
        ]
        for gr in groups:
            label = "ungrouped" if gr["group"] < 0 else str(gr["group"])
            members = ", ".join(
                f"{m} ({t})" for m, t in zip(gr["members"], gr["true_tasks"], strict=True)
            )
            lines.append(f"| {label} | {gr['framing'] or '-'} | {members} |")
        lines.append("")
    lines += [
        "## Per task",
        "",
        "| task | recovered | framing | selection | reproduction success |",
        "|---|---|---|---:|---:|",
    ]
    per = report["reproduction"]["per_task"]
    for task, rec in g["per_task"].items():
        fr = report["framing"].get("per_task", {}).get(task)
        row = per.get(task, {})
        lines.append(
            f"| {task} | {_fmt(rec)} | {_fmt(fr)} | "
            f"{_fmt(report['selection_per_task'].get(task), True)} | "
            f"{row.get('n_success', 0)}/{row.get('n', 0)} |"
        )
    lines += [
        "",
        "## Reproductions",
        "",
        "| test | task | selected group (its task) | framing | success | metrics |",
        "|---|---|---|---|---|---|",
    ]
    for r in report["reproduction"]["runs"]:
        m = {k: v for k, v in r.get("metrics", {}).items() if isinstance(v, int | float)}
        ms = ", ".join(f"{k}={v:.3g}" for k, v in list(m.items())[:5])
        if r.get("failed"):
            ms += "; failed: " + ", ".join(r["failed"])
        lines.append(
            f"| {r['test']} | {r['task']} | {r['group']} ({r['group_task']}) | "
            f"{r['framing']} | {_fmt(bool(r['success']))} | {ms} |"
        )
    t = report["tracking"]
    lines += [
        "",
        "## Tracking",
        "",
        f"Kinesthetic replay of the demonstrations: position error RMS "
        f"{_fmt(t['replay_rms_mm'])} mm (max {_fmt(t['replay_max_mm'])} mm); closed-loop "
        f"reproductions: RMS {_fmt(t['reproduction_rms_mm'])} mm (max "
        f"{_fmt(t['reproduction_max_mm'])} mm), after the first "
        f"{t['replay']['settle_s']} s.",
        "",
        "### Replays",
        "",
        tracking_markdown(t["replay"]),
        "### Reproductions",
        "",
        tracking_markdown(t["reproduction"]),
        "## Figures",
        "",
    ]
    for f in report.get("figures", []):
        lines.append(f"![{f}](figures/{f})")
    lines += ["", "## Timing (s)", "", "| stage | seconds |", "|---|---:|"]
    for k, v in report["timing_s"].items():
        lines.append(f"| {k} | {v:.2f} |")
    return "\n".join(lines) + "\n"


def write_report(folder: Path, report: dict) -> None:
    (folder / "report.json").write_text(json.dumps(report, indent=1))
    (folder / "report.md").write_text(report_markdown(report))


def write_figures(
    folder: Path, spec, demos, tests, main, other, reps, reps_other=None
) -> list[str]:
    from gavagai.evaluation import figures
    from gavagai.perception.framings import get_framing
    from gavagai.teacher.responses import nominal_shape

    folder.mkdir(parents=True, exist_ok=True)
    names = []
    truth = [d.task for d in demos]
    order = np.argsort([spec.task_names.index(t) for t in truth], kind="stable")
    for res in (main, other):
        L = res.learner
        framed = {
            f: [get_framing(f).states(d.perceived["hand"], d.object, d.start) for d in demos]
            for f in spec.framings
        }
        maj = {}
        for g in range(L.n_groups_):
            m = [truth[i] for i in np.flatnonzero(L.labels_ == g)]
            maj[g] = max(set(m), key=m.count)
        group_names = [f"group {g} (true: {maj[g]})" for g in range(L.n_groups_)]
        enc = res.encoder
        cols = enc.names_
        speech_idx = [i for i, n in enumerate(cols) if n.startswith("speech.")]
        gest_idx = [i for i, n in enumerate(cols) if n.startswith("gesture.")]
        figures.grouped_demonstrations(
            folder / f"groups_{res.variant}.png",
            framed=framed,
            labels=L.labels_,
            group_framings=L.group_framings_,
            group_names=group_names,
            objects=np.array([d.object for d in demos]),
            speech=res.demo_contexts[:, speech_idx],
            starts=np.array([d.start for d in demos]),
            gestures=res.demo_contexts[:, gest_idx] if gest_idx else None,
            title=f"{spec.name}: grouped demonstrations ({res.variant} learner)",
        )
        names.append(f"groups_{res.variant}.png")
        figures.affinity_matrix(
            folder / f"distances_{res.variant}.png",
            L.delta_,
            list(spec.framings),
            order,
            truth,
            title=f"policy distance per framing ({res.variant})",
        )
        names.append(f"distances_{res.variant}.png")
        if L.memberships_ is not None:
            figures.membership_matrix(
                folder / f"memberships_{res.variant}.png",
                L.memberships_,
                order,
                truth,
                title=f"Algorithm 1 memberships ({res.variant})",
            )
            names.append(f"memberships_{res.variant}.png")
        for channel, idx, draw in (
            ("speech", speech_idx, figures.speech_projection),
            ("gesture", gest_idx, figures.gesture_projection),
        ):
            if not idx:
                continue
            name = f"{channel}_{res.variant}.png"
            draw(
                folder / name,
                np.concatenate([res.demo_contexts[:, idx], res.test_contexts[:, idx]]),
                truth + [f"test {t.task}" for t in tests],
                title=f"{channel} projection ({len(idx)}-D; first 3 shown) - {res.variant}",
            )
            names.append(name)
    figures.context_channels(
        folder / "context.png",
        main.demo_contexts,
        main.encoder.names_,
        truth,
        title="context dimensions of the demonstrations (coloured by true task)",
    )
    names.append("context.png")
    for res, rs, fname in (
        (main, reps, "reproductions.png"),
        (other, reps_other, f"reproductions_{other.variant}.png"),
    ):
        if rs is None:
            continue
        runs = []
        for r in rs:
            task = spec.task(r.test.task)
            runs.append(
                {
                    "task": r.test.task,
                    "hand": r.run.hand,
                    "object0": r.test.object,
                    "object_final": r.run.object[-1],
                    "start": r.test.start,
                    "selected": f"group {r.group}",
                    "framing": res.learner.group_framings_[r.group],
                    "success": bool(r.success["success"]),
                    "ghost": nominal_shape(task.response, r.test.start, r.test.object),
                }
            )
        figures.reproductions(
            folder / fname,
            runs,
            task_order=list(spec.task_names),
            title=f"{spec.name}: reproductions ({res.variant} learner)",
        )
        names.append(fname)
    return names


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
        render_video(
            r.run, folder / f"{r.test.id}_{r.test.task}.mp4", settings, ghosts=[ghost], title=title
        )
        if progress is not None:
            progress.update(1)


def sweep_row(report: dict) -> dict:
    """One seed's figures for both learners (the sweep table's row)."""
    other = "paper" if report["learner"] == "default" else "default"
    row = {"seed": report["seed"]}
    for name, r in ((report["learner"], report), (other, report[other])):
        g = r["grouping"]
        row[name] = {
            "ari": g["ari"],
            "tasks_recovered": g["tasks_recovered"],
            "n_tasks": g["n_tasks"],
            "n_groups": g["n_groups"],
            "framing_accuracy": r["framing_accuracy"],
            "selection_accuracy": r["selection_accuracy"],
        }
    row[report["learner"]]["reproduction_success"] = report["reproduction"]["success_rate"]
    if "reproduction" in report[other]:
        row[other]["reproduction_success"] = report[other]["reproduction"]["success_rate"]
    row["per_task_recovered"] = {t: bool(v) for t, v in report["grouping"]["per_task"].items()}
    return row


def sweep_markdown(name: str, rows: list[dict]) -> str:
    lines = [
        f"# {name}: seeds {rows[0]['seed']}-{rows[-1]['seed']}",
        "",
        "Both learners on the same demonstrations of each seed (`gavagai sweep`).",
        "",
        "| seed | default ARI | default tasks | default framing | default selection | "
        "default reproduction | paper ARI | paper tasks | paper framing | paper selection | "
        "paper reproduction |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        d, p = r["default"], r["paper"]
        lines.append(
            f"| {r['seed']} | {d['ari']:.3f} | {d['tasks_recovered']}/{d['n_tasks']} | "
            f"{100 * d['framing_accuracy']:.0f}% | {100 * d['selection_accuracy']:.0f}% | "
            f"{100 * d.get('reproduction_success', float('nan')):.0f}% | {p['ari']:.3f} | "
            f"{p['tasks_recovered']}/{p['n_tasks']} | {100 * p['framing_accuracy']:.0f}% | "
            f"{100 * p['selection_accuracy']:.0f}% | "
            f"{100 * p.get('reproduction_success', float('nan')):.0f}% |"
        )

    def mean(k, who):
        return float(np.mean([r[who].get(k, np.nan) for r in rows]))

    n_all = {
        w: sum(r[w]["tasks_recovered"] == r[w]["n_tasks"] for r in rows)
        for w in ("default", "paper")
    }
    lines += [
        f"| **mean** | {mean('ari', 'default'):.3f} | {mean('tasks_recovered', 'default'):.2f} | "
        f"{100 * mean('framing_accuracy', 'default'):.0f}% | "
        f"{100 * mean('selection_accuracy', 'default'):.0f}% | "
        f"{100 * mean('reproduction_success', 'default'):.0f}% | {mean('ari', 'paper'):.3f} | "
        f"{mean('tasks_recovered', 'paper'):.2f} | "
        f"{100 * mean('framing_accuracy', 'paper'):.0f}% | "
        f"{100 * mean('selection_accuracy', 'paper'):.0f}% | "
        f"{100 * mean('reproduction_success', 'paper'):.0f}% |",
        "",
        f"All tasks recovered: default in {n_all['default']} of {len(rows)} seeds, paper in "
        f"{n_all['paper']} of {len(rows)}.",
        "",
        "Per task, seeds in which the default learner recovered it exactly:",
        "",
    ]
    tasks = list(rows[0]["per_task_recovered"])
    lines.append("| " + " | ".join(tasks) + " |")
    lines.append("|" + "---:|" * len(tasks))
    lines.append(
        "| " + " | ".join(str(sum(r["per_task_recovered"][t] for r in rows)) for t in tasks) + " |"
    )
    return "\n".join(lines) + "\n"
