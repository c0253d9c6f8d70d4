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
