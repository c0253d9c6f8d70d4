"""One writer for the Markdown tables of reports, sweep summaries and benchmarks.

Every table goes through :func:`markdown_table`, so a cell holding ``|`` (a task
named ``a|b``, an error message) or a line break cannot break a table's layout.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def _cell(value: object) -> str:
    return str(value).replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def markdown_table(header: Sequence[str], rows: Iterable[Sequence], align: str = "") -> list[str]:
    """The lines of a GitHub Markdown table.

    ``align`` has one letter per column, ``l`` (default) or ``r`` (numbers):
    ``"lrr"``; missing letters mean ``l``. Cells are ``str()`` of the values,
    with ``|`` escaped and line breaks replaced by spaces.
    """
    n = len(header)
    align = (align + "l" * n)[:n]
    if set(align) - {"l", "r"}:
        raise ValueError(f"align: letters l or r, got {align!r}")
    rule = "|" + "".join("---:|" if a == "r" else "---|" for a in align)
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |", rule]
    for row in rows:
        if len(row) != n:
            raise ValueError(f"a row has {len(row)} cells, the header {n}")
        lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
    return lines
