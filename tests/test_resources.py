"""Resource caps: a spec the loader accepts runs in bounded memory; long runs are estimated."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gavagai.errors import InputError
from gavagai.teacher import resources
from gavagai.teacher.responses import response_path
from gavagai.teacher.spec import estimate_run_seconds, load_spec
from tests.test_spec import BASE, write

ROOT = Path(__file__).resolve().parents[1]


CAPPED = [
    ("radius = 0.5", "radius = 0.5, laps = 1e6", "tasks[0].response.laps", "<= 20"),
    ("radius = 0.5", "radius = 0.5, speed = 0.001", "tasks[0].response", "about"),
    (
        'name = "t"\n',
        'name = "t"\nvideo = { width = 4096, height = 4096 }\n',
        "video.width",
        "1920",
    ),
    ('name = "t"\n', 'name = "t"\nvideo = { fps = 100000 }\n', "video.fps", "60"),
    ('name = "t"\n', 'name = "t"\ndemos_per_task = 100000\n', "demos_per_task", "GB"),
    ('name = "t"\n', 'name = "t"\ntests_per_task = 100000\n', "tests_per_task", "GB"),
]


@pytest.mark.parametrize(("old", "new", "field", "word"), CAPPED, ids=[c[2] for c in CAPPED])
def test_runs_beyond_the_caps_are_refused_with_the_estimate(tmp_path, old, new, field, word):
    path = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(InputError) as err:
        load_spec(path)
    assert (err.value.source, err.value.field) == (str(path), field)
    assert word in err.value.problem


def test_values_at_the_caps_load(tmp_path):
    text = BASE.replace("radius = 0.5", "radius = 0.5, laps = 20").replace(
        'name = "t"\n', 'name = "t"\nvideo = { width = 1920, height = 1080, fps = 60 }\n'
    )
    spec = load_spec(write(tmp_path, text))
    assert spec.tasks[0].response.laps == 20
    # Frames are streamed to the encoder: a 60 s video at full HD and 60 fps (22 GB
    # of frames, refused while they were all held) is made in bounded memory.
    assert resources._body_seconds(spec)[0] > 60
    resources.check_video_memory(spec)
    assert resources.video_workers(spec.video) == 2


def test_video_memory_depends_on_frame_size_not_length():
    small, large = resources.video_bytes(480, 480), resources.video_bytes(1920, 1920)
    assert small < large < resources.MAX_VIDEO_BYTES  # within the caps one video fits
    big = dataclasses.replace(
        load_spec(ROOT / "experiments" / "exp1.toml").video, width=1920, height=1920
    )
    assert resources.video_workers(big) < resources.video_workers(
        dataclasses.replace(big, width=480, height=480)
    )


def test_a_video_larger_than_the_memory_cap_is_refused(monkeypatch, tmp_path):
    monkeypatch.setattr(resources, "MAX_VIDEO_BYTES", resources.video_bytes(640, 480))
    spec = load_spec(
        write(
            tmp_path,
            BASE.replace('name = "t"\n', 'name = "t"\nvideo = { width = 1280, height = 720 }\n'),
        )
    )
    with pytest.raises(InputError, match="GiB") as err:
        resources.check_video_memory(spec)
    assert err.value.field == "video"
    assert resources.video_workers(spec.video) == 1


def test_demo_duration_estimate_bounds_the_teachers_paths():
    """The estimate is an upper bound of what response_path draws (within a factor 2.5:
    it takes the farthest start and object of the regions and the slowest speed)."""
    for name in ("exp1", "exp2"):
        for task in load_spec(ROOT / "experiments" / f"{name}.toml").tasks:
            rng = np.random.default_rng(0)
            longest = max(
                response_path(task.response, task.start.sample(rng), task.object.sample(rng), rng)[
                    0
                ][-1]
                for _ in range(4)
            )
            estimate = resources.demo_seconds(task)
            assert estimate / 2.5 < longest <= estimate, (name, task.name)


def test_run_estimate_grows_with_the_work():
    spec = load_spec(ROOT / "experiments" / "exp1.toml")
    base = estimate_run_seconds(spec, video=False)
    assert base > 0
    assert estimate_run_seconds(spec, video=True) > base
    more = dataclasses.replace(spec, demos_per_task=2 * spec.demos_per_task)
    assert estimate_run_seconds(more, video=False) > base
