"""The one Markdown table writer."""

import pytest

from gavagai.evaluation.tables import markdown_table


def test_layout_and_alignment():
    assert markdown_table(["a", "n"], [["x", 1], ["y", 2.5]], "lr") == [
        "| a | n |",
        "|---|---:|",
        "| x | 1 |",
        "| y | 2.5 |",
    ]


def test_a_pipe_or_a_line_break_in_a_cell_cannot_break_the_table():
    lines = markdown_table(["task", "error"], [["a|b", "line 1\nline 2"]])
    assert lines[2] == "| a\\|b | line 1 line 2 |"
    # Every row has as many unescaped separators as the header.
    count = [line.replace("\\|", "").count("|") for line in lines]
    assert len(set(count)) == 1


@pytest.mark.parametrize(("rows", "align"), [([["only one"]], ""), ([["a", "b"]], "lx")])
def test_malformed_tables_are_refused(rows, align):
    with pytest.raises(ValueError):
        markdown_table(["a", "b"], rows, align)


def _results_tables():
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "results_tables.py"
    spec = importlib.util.spec_from_file_location("results_tables", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("results_tables", module)
    spec.loader.exec_module(module)
    return module


def test_results_tables_leave_a_task_out_by_hand():
    """Two seeds, tasks a and b with 2 tests each; b left out."""

    def run(sel_a, ok_a):
        sec = {
            "selection_per_task": {"a": sel_a, "b": 0.0},
            "reproduction": {
                "per_task": {"a": {"n": 2, "n_success": ok_a}, "b": {"n": 2, "n_success": 0}}
            },
        }
        return {"report": {"learners": {"default": sec}}}

    lines = _results_tables().left_out("exp", [run(1.0, 2), run(0.5, 1)], {"b"})
    assert "default selection 75.0 %, reproduction 75.0 %" in lines[0]
    assert lines[0].startswith("Without b ")
