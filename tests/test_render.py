"""Off-screen rendering to H.264 video that decodes back and shows the arm."""

from __future__ import annotations

import numpy as np
import pytest

from gavagai.body.render import VideoSettings, read_video, render_video
from gavagai.body.run import replay


@pytest.fixture(scope="module")
def run():
    t = np.linspace(0, 2.0, 201)
    p = np.c_[0.5 * np.cos(np.pi * t), 0.5 + 0.5 * np.sin(np.pi * t)]
    return replay(t, p, [1.5, 1.5])


def test_video_decodes_with_expected_frames_and_shows_arm(run, tmp_path):
    settings = VideoSettings(width=160, height=160, fps=10)
    path = render_video(run, tmp_path / "replay.mp4", settings, title="test")
    frames, fps = read_video(path)
    assert fps == pytest.approx(10)
    assert len(frames) == round(run.duration * settings.fps) == 20
    assert frames.shape[1:] == (160, 160, 3)
    last = frames[-1].astype(int)
    # The arm's links are dark blue-grey, the hand orange, the puck green.
    link = (
        (abs(last[..., 0] - 56) < 30)
        & (abs(last[..., 2] - 107) < 35)
        & (last[..., 2] > last[..., 0])
    )
    orange = (
        (last[..., 0] > 180) & (last[..., 1] > 60) & (last[..., 1] < 190) & (last[..., 2] < 110)
    )
    green = (last[..., 1] > last[..., 0] + 60) & (last[..., 1] > last[..., 2] + 40)
    assert link.sum() > 100 and orange.sum() > 10 and green.sum() > 10
    # The picture changes as the arm moves.
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 1.0
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind
