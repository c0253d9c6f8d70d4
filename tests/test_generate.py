"""Random experiments: valid over seeds 0-99, covering the spec language, deterministic."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from gavagai.teacher import generate, random_spec, random_spec_toml, workspace
from gavagai.teacher.lasa import lasa_shapes
from gavagai.teacher.spec import RESPONSE_KINDS, Box, Ring, _regions_overlap, load_spec, parse_spec
from gavagai.teacher.speech import INDEPENDENT_WORDS, voice_problem

ROOT = Path(__file__).resolve().parents[1]
DEV_SEEDS = range(100)  # development seeds; 1000-1099 are for reporting only


@pytest.fixture(scope="module")
def specs(tmp_path_factory):
    """Seeds 0-99 written as TOML and read back by the loader (it refuses what is wrong)."""
    folder = tmp_path_factory.mktemp("random")
    out = {}
    for seed in DEV_SEEDS:
        path = folder / f"random_{seed}.toml"
        path.write_text(random_spec_toml(seed), encoding="utf-8")
        out[seed] = load_spec(path)
    return out


def test_every_development_seed_loads_within_the_ranges(specs):
    assert len(specs) == len(DEV_SEEDS)
    for spec in specs.values():
        assert 3 <= len(spec.tasks) <= 10
        assert 4 <= spec.demos_per_task <= 12
        assert all(t.framing in spec.framings for t in spec.tasks)


def _channel(task, defaults) -> list[str]:
    """The channels in which a task's context differs from the default context."""
    out = []
    if task.speech is not None:
        out.append("speech")
    if task.gesture is not None:
        out.append("gesture")
    if task.object != defaults.object:
        out.append("object")
    if task.start != defaults.start:
        out.append("start")
    return out


def test_the_spec_language_is_covered(specs):
    kinds, framings, channels, voices, gestures, words = set(), set(), set(), set(), set(), set()
    for spec in specs.values():
        voices.add(spec.speech_voices)
        for t in spec.tasks:
            kinds.add(t.response.kind)
            framings.add(t.framing)
            (channel,) = _channel(t, spec.defaults)
            region = getattr(t, channel, None) if channel in ("object", "start") else None
            channels.add(channel + ("-ring" if isinstance(region, Ring) else ""))
            if t.speech is not None:
                words.add(t.speech.text)
                channels.add(f"speech-{'en' if t.speech.voice == 'en' else 'other voice'}")
            if t.gesture:
                gestures.add(t.gesture)
    assert kinds == set(RESPONSE_KINDS)
    assert {"robot", "object", "start", "start-origin", "start-object"} <= framings
    assert {"speech-en", "speech-other voice", "gesture", "object", "object-ring", "start",
            "start-ring"} <= channels  # fmt: skip
    assert voices == {"one", "many"}
    assert len(gestures) >= 25 and gestures <= set(lasa_shapes())
    assert len(words) >= 60
    assert not words & set(INDEPENDENT_WORDS)  # the learner's independent episode stays apart


def test_word_lists():
    assert len(set(generate.ENGLISH_WORDS)) == len(generate.ENGLISH_WORDS) >= 60
    assert all(voice_problem(v) is None for _w, v in generate.FOREIGN_WORDS)


def _overlap(a, b) -> bool:
    return a.overlaps(b) if isinstance(a, Box) and isinstance(b, Box) else _regions_overlap(a, b)


def test_no_two_contexts_can_coincide_and_none_holds_two_triggers(specs):
    for seed, spec in specs.items():
        for t in spec.tasks:
            assert len(_channel(t, spec.defaults)) == 1, (seed, t.name)
        for a, b in itertools.combinations(spec.tasks, 2):
            same_word = (a.speech and a.speech.text.lower()) == (b.speech and b.speech.text.lower())
            coincide = (
                same_word
                and a.gesture == b.gesture
                and _overlap(a.object, b.object)
                and _overlap(a.start, b.start)
            )
            assert not coincide, (seed, a.name, b.name)


def test_same_seed_gives_byte_identical_toml_whatever_the_hash_seed():
    here = random_spec_toml(7)
    assert random_spec_toml(7) == here and random_spec_toml(8) != here
    for hash_seed in ("1", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        out = subprocess.run(
            [sys.executable, "-m", "gavagai.cli", "generate", "--seed", "7"],
            cwd=ROOT,
            env=env,
            capture_output=True,
            check=True,
        ).stdout
        assert out.decode("utf-8") == here


def test_random_spec_is_what_the_toml_loads():
    spec = random_spec(11, tasks=4, demos_per_task=(5, 6))
    again = parse_spec(tomllib.loads(random_spec_toml(11, tasks=4, demos_per_task=(5, 6))))
    assert spec.tasks == again.tasks and len(spec.tasks) == 4
    assert 5 <= spec.demos_per_task <= 6


def test_bad_ranges_are_refused():
    for bad in ({"tasks": (5, 2)}, {"tasks": 11}, {"demos_per_task": (1, 3)}):
        with pytest.raises(ValueError):
            random_spec_toml(0, **bad)


def test_the_teachers_paths_stay_in_reach():
    """The loader's envelope holds for what the teacher really draws."""
    import dataclasses

    from gavagai.teacher.demos import make_episodes

    for seed in (0, 1, 2):
        spec = dataclasses.replace(random_spec(seed), demos_per_task=2, tests_per_task=1)
        demos, _tests = make_episodes(spec)
        for ep in demos:
            assert workspace.reachable(ep.path_xy).all(), (seed, ep.task)
            assert np.isfinite(ep.path_xy).all()


def test_generate_command_refuses_bad_ranges(capsys):
    from gavagai.cli import main

    assert main(["generate", "--seed", "0", "--tasks", "9-3"]) == 2
    assert "--tasks" in capsys.readouterr().err
    assert main(["generate", "--seed", "4", "--tasks", "3"]) == 0
    assert capsys.readouterr().out == random_spec_toml(4, tasks=3)


def test_generate_command_draws_scale_studies_and_refuses_past_the_cap(capsys):
    from gavagai.cli import main
    from gavagai.teacher.generate import MAX_DEMOS

    assert main(["generate", "--seed", "5", "--tasks", "3", "--demos", "40"]) == 0
    out = capsys.readouterr().out
    assert out == random_spec_toml(5, tasks=3, demos_per_task=40)
    assert "demos_per_task = 40" in out
    # The default range draws exactly what it drew before --demos existed.
    assert random_spec_toml(4, tasks=3, demos_per_task=(4, 12)) == random_spec_toml(4, tasks=3)
    assert main(["generate", "--seed", "0", "--demos", str(MAX_DEMOS + 1)]) == 2
    assert "--demos" in capsys.readouterr().err
    # One task alone forms no group: run would refuse it after the teacher's work.
    assert main(["generate", "--seed", "0", "--tasks", "1"]) == 2
    assert "--tasks" in capsys.readouterr().err
    # A size no draw of the seed fits is a refusal in one line, not a traceback.
    assert main(["generate", "--seed", "0", "--tasks", "10", "--demos", "100"]) == 2
    err = capsys.readouterr().err
    assert "--demos" in err and "simulate" in err and len(err.strip().splitlines()) == 1
