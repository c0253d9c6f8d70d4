"""Tracking error report: how well the body followed what it was asked to do.

Works on any :class:`~gavagai.body.run.BodyRun` (replay or closed loop): the
hand against its reference at every physics step, and the achieved against the
commanded hand velocity. Errors are reported in millimetres and paper units,
over the whole run and after a settling window (the first 0.5 s by default,
when the arm starts from rest).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from gavagai.body import units
from gavagai.body.run import BodyRun

SETTLE_S = 0.5


def tracking_errors(run: BodyRun, settle_s: float = SETTLE_S) -> dict[str, float]:
    """Position and velocity tracking errors of one run.

    Returns a flat dict: ``position_rms_mm``, ``position_max_mm`` (after
    ``settle_s``), ``position_rms_mm_all`` (whole run), the same in paper units
    (``*_units``), and ``velocity_rms`` / ``velocity_max`` (paper units / s,
    after ``settle_s``) of achieved minus commanded hand velocity.
    """
    e = np.linalg.norm(run.hand_fine - run.reference_fine, axis=1)
    ev = np.linalg.norm(run.velocity_fine - run.velocity_reference_fine, axis=1)
    late = run.physics_time >= settle_s
    if not late.any():
        late = np.ones_like(late)
    mm = units.SCALE * 1000.0

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x**2))) if len(x) else 0.0

    return {
        "duration_s": run.duration,
        "position_rms_mm": rms(e[late]) * mm,
        "position_max_mm": float(e[late].max()) * mm,
        "position_rms_mm_all": rms(e) * mm,
        "position_max_mm_all": float(e.max()) * mm,
        "position_rms_units": rms(e[late]),
        "position_max_units": float(e[late].max()),
        "velocity_rms": rms(ev[late]),
        "velocity_max": float(ev[late].max()),
    }


def tracking_report(runs: Mapping[str, BodyRun], settle_s: float = SETTLE_S) -> dict:
    """Per-run errors and an overall summary (RMS pooled over all physics steps)."""
    per_run = {name: tracking_errors(run, settle_s) for name, run in runs.items()}
    if per_run:
        w = np.array([r["duration_s"] for r in per_run.values()])
        overall = {
            "n_runs": len(per_run),
            "position_rms_mm": float(
                np.sqrt(
                    np.average([r["position_rms_mm"] ** 2 for r in per_run.values()], weights=w)
                )
            ),
            "position_max_mm": max(r["position_max_mm"] for r in per_run.values()),
            "velocity_rms": float(
                np.sqrt(np.average([r["velocity_rms"] ** 2 for r in per_run.values()], weights=w))
            ),
            "velocity_max": max(r["velocity_max"] for r in per_run.values()),
        }
    else:
        overall = {"n_runs": 0}
    return {"settle_s": settle_s, "runs": per_run, "overall": overall}


def tracking_markdown(report: dict) -> str:
    """The tracking report as a Markdown table."""
    from gavagai.evaluation.tables import markdown_table

    header = ["run", "duration (s)", "pos RMS (mm)", "pos max (mm)", "pos RMS (units)"]
    header += ["vel RMS (units/s)", "vel max (units/s)"]
    rows = [
        [
            name,
            f"{r['duration_s']:.2f}",
            f"{r['position_rms_mm']:.4f} ({r['position_rms_mm_all']:.4f})",
            f"{r['position_max_mm']:.4f}",
            f"{r['position_rms_units']:.5f}",
            f"{r['velocity_rms']:.4f}",
            f"{r['velocity_max']:.4f}",
        ]
        for name, r in report["runs"].items()
    ]
    o = report["overall"]
    if o.get("n_runs"):
        rows.append(
            [
                f"**overall** ({o['n_runs']} runs)",
                "",
                f"{o['position_rms_mm']:.4f}",
                f"{o['position_max_mm']:.4f}",
                "",
                f"{o['velocity_rms']:.4f}",
                f"{o['velocity_max']:.4f}",
            ]
        )
    lines = [
        f"Errors after the first {report['settle_s']} s (whole-run RMS in brackets). "
        "Position: hand vs reference; velocity: achieved vs commanded.",
        "",
        *markdown_table(header, rows, "lrrrrrr"),
    ]
    return "\n".join(lines) + "\n"
