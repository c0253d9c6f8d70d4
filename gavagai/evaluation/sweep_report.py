"""A sweep's statistics, ``sweep.md`` and plots: distributions over seeds, not single runs.

Every headline metric gets its mean and a 95 % bootstrap interval over seeds
(``scipy.stats.bootstrap``, percentile method, a fixed seed so the same runs
give the same report) per spec, setting and learner; learners are compared by
paired differences on the same seeds, with their own intervals.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

#: The headline metrics of a learner's section of ``report.json`` (name, getter).
METRICS = {
    "ari": lambda s: s["grouping"]["ari"],
    "tasks_recovered": lambda s: s["grouping"]["tasks_recovered"] / s["grouping"]["n_tasks"],
    "framing_accuracy": lambda s: s["framing_accuracy"],
    "selection_accuracy": lambda s: s["selection_accuracy"],
    "reproduction_success": lambda s: s["reproduction"]["success_rate"],
}
#: Bootstrap resamples (the interval's ends move by < 0.005 between 2,000 and 10,000
#: resamples on 20 seeds of experiment 1's metrics).
N_RESAMPLES = 2000


def interval(values) -> dict:
    """Mean and 95 % percentile-bootstrap interval of ``values`` (None where undefined)."""
    from scipy.stats import bootstrap

    v = np.asarray([x for x in values if x is not None], float)
    out = {"n": len(v), "mean": float(v.mean()) if len(v) else None, "lo": None, "hi": None}
    if len(v) >= 2 and np.ptp(v) > 0:
        res = bootstrap((v,), np.mean, n_resamples=N_RESAMPLES, method="percentile", random_state=0)
        out["lo"], out["hi"] = (
            float(res.confidence_interval.low),
            float(res.confidence_interval.high),
        )
    elif len(v):
        out["lo"] = out["hi"] = out["mean"]
    return out


def _cells(runs: list[dict]) -> dict:
    """(spec, setting, learner) -> metric -> {seed: value}."""
    cells: dict = defaultdict(lambda: defaultdict(dict))
    for r in runs:
        for learner, sec in r["report"]["learners"].items():
            for m, get in METRICS.items():
                cells[(r["spec"], r["setting"], learner)][m][r["seed"]] = get(sec)
    return cells


def _per_task(runs: list[dict]) -> dict:
    """(spec, setting, learner) -> task -> mean reproduction success over seeds."""
    acc: dict = defaultdict(lambda: defaultdict(list))
    for r in runs:
        for learner, sec in r["report"]["learners"].items():
            for task, row in sec["reproduction"]["per_task"].items():
                acc[(r["spec"], r["setting"], learner)][task].append(row["rate"])
    return {k: {t: float(np.mean(v)) for t, v in d.items()} for k, d in acc.items()}


def statistics(runs: list[dict]) -> dict:
    """Intervals per cell, paired differences between learners, per-task success."""
    cells = _cells(runs)
    summary = {
        "|".join(k): {m: interval(by_seed.values()) for m, by_seed in d.items()}
        for k, d in sorted(cells.items())
    }
    paired = {}
    for (spec, setting, a), d in sorted(cells.items()):
        for (spec2, setting2, b), d2 in sorted(cells.items()):
            if (spec2, setting2) != (spec, setting) or a >= b:
                continue
            paired[f"{spec}|{setting}|{a}-{b}"] = {
                m: interval(
                    d[m][s] - d2[m][s]
                    for s in sorted(d[m])
                    if s in d2[m] and d[m][s] is not None and d2[m][s] is not None
                )
                for m in METRICS
            }
    per_task = {"|".join(k): v for k, v in sorted(_per_task(runs).items())}
    return {"summary": summary, "paired": paired, "per_task": per_task}


def _ci(c: dict, pct: bool = True) -> str:
    if c["mean"] is None:
        return "-"
    f = (lambda x: f"{100 * x:.1f}") if pct else (lambda x: f"{x:.3f}")
    return f"{f(c['mean'])} [{f(c['lo'])}, {f(c['hi'])}]"


def sweep_markdown(stats: dict, n_runs: int, failures: list[dict], plots: list[str]) -> str:
    """``sweep.md``: means with intervals, paired differences, per-task success, plots."""
    from gavagai.evaluation.tables import markdown_table

    summary = []
    for key, cell in stats["summary"].items():
        n = next(iter(cell.values()))["n"]
        summary.append([*key.split("|"), n, *(_ci(cell[m], m != "ari") for m in METRICS)])
    paired = [
        [*key.split("|"), *(_ci(cell[m], m != "ari") for m in METRICS)]
        for key, cell in stats["paired"].items()
    ]
    lines = [
        "# Sweep",
        "",
        f"{n_runs} runs. Mean and 95 % bootstrap interval over seeds; rates in %, ARI as is.",
        "",
        *markdown_table(["spec", "setting", "learner", "seeds", *METRICS], summary, "lllr"),
        "",
        "## Paired differences (same seeds)",
        "",
        *markdown_table(["spec", "setting", "a - b", *METRICS], paired),
    ]
    lines += ["", "## Reproduction success per task (mean over seeds, %)", ""]
    for key, tasks in stats["per_task"].items():
        lines.append(
            f"- {key.replace('|', ' / ')}: "
            + ", ".join(f"{t} {100 * v:.0f}" for t, v in tasks.items())
        )
    if failures:
        lines += ["", f"## Failed runs ({len(failures)})", ""]
        lines += [f"- `{f['key']}`: {f['error'].strip().splitlines()[-1]}" for f in failures]
    lines += ["", "## Plots", ""] + [f"![{p}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def write_plots(folder: Path, runs: list[dict]) -> list[str]:
    """A strip plot per metric: every seed a dot, mean and interval a bar, per cell."""
    from gavagai.evaluation.figures import _new_figure, _save, _style

    cells = _cells(runs)
    keys = sorted(cells)
    names = []
    for m in METRICS:
        with _style():
            fig = _new_figure(max(5.0, 1.3 * len(keys) + 1.5), 3.6)
            ax = fig.add_subplot(1, 1, 1)
            for i, k in enumerate(keys):
                v = [x for x in cells[k][m].values() if x is not None]
                jitter = np.random.default_rng(i).uniform(-0.15, 0.15, len(v))
                ax.plot(i + jitter, v, "o", ms=3, alpha=0.6, color="0.35")
                c = interval(v)
                if c["mean"] is not None:
                    ax.errorbar(
                        i + 0.3,
                        c["mean"],
                        yerr=[[c["mean"] - c["lo"]], [c["hi"] - c["mean"]]],
                        fmt="s",
                        color="C3",
                        capsize=3,
                    )
            ax.set_xticks(range(len(keys)), ["\n".join(k) for k in keys], fontsize=7)
            ax.set_ylabel(m)
            ax.set_title(f"{m}: one dot per seed; mean and 95 % interval in red", fontsize=9)
            name = f"plots/{m}.png"
            _save(fig, folder / name, 110)
            names.append(name)
    return names
