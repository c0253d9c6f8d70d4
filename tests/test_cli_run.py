"""`gavagai run`: bad specs exit 2 naming file and field; a small spec runs with video."""

from __future__ import annotations

import json

import pytest

from gavagai.body.render import read_video
from gavagai.cli import main

GOOD = """
name = "tiny"
seed = 3
framings = ["robot", "object"]
demos_per_task = 3
tests_per_task = 1
video = { width = 160, height = 160, fps = 10 }

[defaults]
object = { x = [-1.0, 1.0], y = [1.0, 2.0] }
start = { x = [-0.25, 0.25], y = [-1.5, -1.25] }

[[tasks]]
name = "ring"
speech = "flower"
response = { kind = "circle", center = "object", radius = 0.5, laps = 1 }
framing = "object"

[[tasks]]
name = "box"
speech = "point"
response = { kind = "square", side = 1.0, corner = "center", at = [0.5, 0.0], laps = 1 }
framing = "robot"
"""


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("seed = 3", 'seed = 3\ncolour = "red"', "colour"),
        ("x = [-1.0, 1.0], y = [1.0, 2.0]", "x = [1.0, -1.0], y = [1.0, 2.0]", "defaults.object"),
        ('kind = "circle"', 'kind = "spiral"', "tasks[0].response.kind"),
        ('speech = "flower"', 'speech = ""', "tasks[0].speech"),
        ('speech = "flower"', f'speech = "{"flower " * 7}"', "tasks[0].speech"),
        ('speech = "point"', 'speech = { text = "%s" }' % ("p" * 41), "tasks[1].speech.text"),
        ('name = "box"', f'name = "{"b" * 41}"', "tasks[1].name"),
        ('name = "box"', 'name = "a\\u0007b"', "tasks[1].name"),
        ('speech = "flower"', 'speech = "..."', "tasks[0].speech"),
        ('speech = "point"', 'speech = { text = "?", voice = "es" }', "tasks[1].speech.text"),
        ("radius = 0.5", "radius = 1e308", "tasks[0].response.radius"),
        ("seed = 3", "seed = 99999999999999999999", "seed"),
        ("seed = 3", "seed = 1" + "0" * 400, "seed"),  # past a float: was an OverflowError
    ],
)
def test_malformed_spec_exit_2(tmp_path, capsys, old, new, field):
    spec = tmp_path / "bad.toml"
    spec.write_text(GOOD.replace(old, new, 1))
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--no-video", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(spec) in err and field in err, err
    assert "Traceback" not in err
    assert not out.exists()


def test_two_demonstrations_per_task_and_the_longest_task_name_run(tmp_path, capsys):
    """The spec language's minimum (2 per task: no group of three for reassignment to
    look at) and a 40-character task name (the figures' row labels widen them)."""
    long = "reach home from the lower left corner ok"
    assert len(long) == 40
    text = GOOD.replace("demos_per_task = 3", "demos_per_task = 2").replace('"box"', f'"{long}"')
    spec = tmp_path / "tiny.toml"
    spec.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--no-video", "--quiet"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["learners"]["default"]["grouping"]["n_tasks"] == 2
    assert (out / "figures" / "reproductions_default.png").is_file()


def test_existing_output_is_not_overwritten(tmp_path, capsys):
    spec = tmp_path / "tiny.toml"
    spec.write_text(GOOD)
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert main(["run", str(spec), "--out", str(out), "--no-video", "--quiet"]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "mine.txt").read_text() == "keep"


@pytest.mark.slow
def test_small_spec_end_to_end_with_videos(tmp_path, capsys):
    """Videos are named after their task, a name with path tricks included (it once
    wrote outside the output folder, over a user's file)."""
    spec = tmp_path / "tiny.toml"
    spec.write_text(GOOD.replace('name = "box"', 'name = "x/../../notes"'))
    (tmp_path / "notes.mp4").write_text("mine")
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--quiet"]) == 0
    assert (tmp_path / "notes.mp4").read_text() == "mine"
    report = json.loads((out / "report.json").read_text())
    assert report["learners"]["default"]["grouping"]["tasks_recovered"] == 2
    videos = sorted((out / "videos").glob("*.mp4"))
    assert len(videos) == 2 and sorted(p.name for p in (out / "videos").iterdir()) == [
        v.name for v in videos
    ]
    assert any(v.name.endswith("_x_______notes.mp4") for v in videos), videos
    for v in videos:
        frames, fps = read_video(v)
        sec = report["learners"]["default"]
        run = next(r for r in sec["reproduction"]["runs"] if v.name.startswith(r["test"]))
        duration = sec["tracking"]["reproduction"]["runs"][run["test"]]["duration_s"]
        assert len(frames) == round(duration * fps) and frames.shape[1:] == (160, 160, 3)
    assert "tiny (seed 3" in capsys.readouterr().out


@pytest.mark.slow
def test_run_from_stored_dataset_gives_same_report(exp1_run, tmp_path):
    """Learning runs from the data alone, and the same seed gives the same results."""
    src, report = exp1_run
    out = tmp_path / "again"
    assert (
        main(
            [
                "run",
                "experiments/exp1.toml",
                "--dataset",
                str(src / "dataset"),
                "--out",
                str(out),
                "--no-video",
                "--quiet",
            ]
        )
        == 0
    )
    again = json.loads((out / "report.json").read_text())
    for name in ("default", "paper"):
        a, b = again["learners"][name], report["learners"][name]
        for key in ("grouping", "framing_accuracy", "selection_accuracy", "groups"):
            assert a[key] == b[key]
        assert a["reproduction"]["runs"] == b["reproduction"]["runs"]


def test_demonstrations_with_nothing_alike_are_refused_in_one_line(tmp_path, capsys):
    """One demonstration per task: no learner can group them (the studio met this with
    a circle and a square); the run says so, naming the dataset, and leaves nothing."""
    import dataclasses

    from gavagai.teacher.dataset import save_dataset
    from gavagai.teacher.demos import make_episodes
    from gavagai.teacher.spec import load_spec

    spec = dataclasses.replace(load_spec("experiments/exp1.toml"), tests_per_task=1)
    demos, tests = make_episodes(spec)
    one_each = list({d.task: d for d in demos}.values())
    save_dataset(one_each + tests, tmp_path / "ds")
    out = tmp_path / "out"
    argv = ["run", "experiments/exp1.toml", "--dataset", str(tmp_path / "ds"), "--out", str(out)]
    assert main([*argv, "--no-video", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        f"gavagai: error: {tmp_path / 'ds'}: demonstrations: "
    )
    assert "found no group among 5 demonstrations" in err[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


def test_a_word_espeak_does_not_say_names_the_task(tmp_path, capsys, monkeypatch):
    """A word of letters that the voice still says nothing for (eSpeak NG returns
    silence) is refused naming the spec and the task's speech, not ``wave``."""
    from gavagai.teacher import speech

    real = speech.synthesize

    def silent_for_point(text, *args, **kwargs):
        wave = real(text, *args, **kwargs)
        return wave * 0 if text == "point" else wave

    monkeypatch.setattr(speech, "synthesize", silent_for_point)
    spec = tmp_path / "s.toml"
    spec.write_text(GOOD)
    assert main(["run", str(spec), "--out", str(tmp_path / "out"), "--no-video", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(spec) in err and "tasks[1].speech" in err and "says nothing for 'point'" in err, err
    assert err.count("\n") == 1 and not (tmp_path / "out").exists()
