"""A sweep's folder on disk: one marked folder per finished run, an index, the summary.

``<out>/<spec>/<setting>/seed_<n>/report.json`` is written atomically (through a
work folder, :mod:`gavagai.io`) as soon as the run ends; its marker records the
job's identity (a hash of the spec text, setting and seed), so a resumed sweep
skips exactly the runs whose result it already has, and refuses to mix in runs
of a changed spec. ``sweep.jsonl`` lists every run once, in grid order.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from gavagai.errors import InputError
from gavagai.sweep import Job, Outcome

SUMMARY = ("sweep.jsonl", "sweep.md", "stats.json", "plots")


def job_hash(job: Job) -> str:
    text = json.dumps([job.spec_text, list(map(list, job.setting)), job.seed], default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def grid_hash(jobs: list[Job]) -> str:
    """The sweep's identity: every job's folder and identity, whatever their order."""
    text = json.dumps(sorted([j.key, job_hash(j)] for j in jobs))
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass
class SweepFolder:
    out: Path
    grid: str = ""
    keys: tuple[str, ...] = ()
    failures: list[dict] = field(default_factory=list)

    @classmethod
    def open(cls, out: Path, jobs: list[Job], uses, force: bool) -> SweepFolder:
        """Resume a sweep gavagai wrote here; refuse anything else unless forced (and ours)."""
        from gavagai.io import check_output_folder, read_marker, remove_stale_work

        out = Path(out)
        marker = read_marker(out) if out.is_dir() else None
        if marker and marker.get("command") == "sweep" and not force:
            for p in out.rglob(".gavagai-work.*"):
                remove_stale_work(p.parent)  # runs a killed sweep was in the middle of
            check_output_folder(out, force=True, uses=uses)  # ours, nothing foreign
            folder = cls(out, grid_hash(jobs), tuple(j.key for j in jobs))
            folder._check_same_specs(jobs)
            if marker.get("grid") not in (None, folder.grid):
                raise InputError(
                    out,
                    "--out",
                    "holds a sweep of other specs, settings or seeds; resuming needs the "
                    "same command, --force starts the sweep over (or choose another folder)",
                )
            return folder
        check_output_folder(out, force=force, uses=uses)
        if out.exists():
            _remove_ours(out)
        out.mkdir(parents=True)
        folder = cls(out, grid_hash(jobs), tuple(j.key for j in jobs))
        folder._mark()
        return folder

    def _mark(self) -> None:
        from gavagai.evaluation.sweep_report import METRICS
        from gavagai.io import write_marker

        # What the sweep writes before its marker lists it: each run's folder (its
        # own marker vouches for what is in it), the summary and the plots.
        owns = (
            "sweep.jsonl",
            "sweep.md",
            "stats.json",
            "plots/",
            *(f"plots/{m}.png" for m in METRICS),
            *(f"{k}/" for k in self.keys),
        )
        write_marker(self.out, "sweep", owns=owns, grid=self.grid)

    def _check_same_specs(self, jobs: list[Job]) -> None:
        for job in jobs:
            info = self._run_marker(job)
            if info is not None and info.get("job") != job_hash(job):
                raise InputError(
                    self.out / job.key,
                    "--out",
                    "holds a run of a different spec text, setting or seed; "
                    "pass --force to start the sweep over",
                )

    def _run_marker(self, job: Job) -> dict | None:
        from gavagai.io import read_marker

        return read_marker(self.out / job.key)

    def done(self, job: Job) -> bool:
        info = self._run_marker(job)
        return (
            bool(info and info.get("job") == job_hash(job))
            and (self.out / job.key / "report.json").is_file()
        )

    def report(self, job: Job) -> dict:
        return json.loads((self.out / job.key / "report.json").read_text())

    def save(self, outcome: Outcome) -> None:
        """Write a finished run's report at once (atomically), then index it."""
        from gavagai.io import commit_work_folder, make_work_folder, write_text_atomic

        job = outcome.job
        if outcome.report is None:
            self.failures.append({"key": job.key, "error": outcome.error})
            self._append({"key": job.key, "status": "failed", "error": outcome.error})
            return
        target = self.out / job.key
        work = make_work_folder(target)
        write_text_atomic(work / "report.json", json.dumps(outcome.report, indent=1))
        commit_work_folder(work, target, "sweep-run", job=job_hash(job))
        self._append({"key": job.key, "status": "ok", **outcome.timing})
        self._mark()  # the marker lists every top-level entry, for --force and resume

    def _append(self, line: dict) -> None:
        import os

        with open(self.out / "sweep.jsonl", "a") as f:
            f.write(json.dumps(line) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def collect(
        self, outcomes: Iterable[Outcome], *, total: int, n_done: int, workers: int, quiet: bool
    ) -> None:
        """Save outcomes as they arrive, with a progress bar (done, failed, running, ETA)."""
        from tqdm import tqdm

        bar = tqdm(total=total, desc="sweep", unit="run", disable=quiet, initial=n_done)
        for outcome in outcomes:
            self.save(outcome)
            bar.update(1)
            left = total - bar.n
            bar.set_postfix(failed=len(self.failures), running=min(workers, left), refresh=False)
        bar.close()

    def finish(self, jobs: list[Job]) -> list[dict]:
        """Statistics, ``sweep.md``, plots and a canonical ``sweep.jsonl``; the failures."""
        from gavagai.evaluation import sweep_report
        from gavagai.io import write_text_atomic

        runs = [
            {
                "spec": j.spec_name,
                "setting": _setting_name(j),
                "seed": j.seed,
                "report": self.report(j),
            }
            for j in jobs
            if self.done(j)
        ]
        stats = sweep_report.statistics(runs)
        plots = sweep_report.write_plots(self.out, runs) if runs else []
        write_text_atomic(self.out / "stats.json", json.dumps(stats, indent=1))
        md = sweep_report.sweep_markdown(stats, len(runs), self.failures, plots)
        write_text_atomic(self.out / "sweep.md", md)
        failed = {f["key"]: f["error"] for f in self.failures}
        lines = [
            {
                "key": j.key,
                "spec": j.spec_path,
                "seed": j.seed,
                "setting": dict(j.setting),
                "status": "ok" if self.done(j) else "failed" if j.key in failed else "missing",
                **({"error": failed[j.key]} if j.key in failed else {}),
            }
            for j in jobs
        ]
        write_text_atomic(self.out / "sweep.jsonl", "".join(json.dumps(x) + "\n" for x in lines))
        self._mark()
        return self.failures


def _setting_name(job: Job) -> str:
    return ", ".join(f"{k}={v}" for k, v in job.setting) or "base"


def _remove_ours(out: Path) -> None:
    import shutil

    from gavagai.io import make_work_folder

    trash = make_work_folder(out)
    out.rename(trash / "replaced")
    shutil.rmtree(trash, ignore_errors=True)
