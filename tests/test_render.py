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


def test_frames_are_streamed_to_the_encoder_one_at_a_time(tmp_path):
    """write_video takes frames from an iterator as it encodes: memory of one frame."""
    import tracemalloc

    from gavagai.body.render import write_video

    side, n = 256, 120
    made = []

    def frames():
        for i in range(n):
            made.append(i)
            yield np.full((side, side, 3), i % 256, np.uint8)

    tracemalloc.start()
    try:
        write_video(frames(), tmp_path / "s.mp4", fps=30)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(made) == n
    assert peak < 8 * side * side * 3  # all frames held at once would be 120 of them
    decoded, _ = read_video(tmp_path / "s.mp4")
    assert len(decoded) == n


def _traced_peak(fn) -> int:
    import tracemalloc

    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_render_video_memory_does_not_grow_with_its_length(run, tmp_path):
    side = 160
    short = _traced_peak(
        lambda: render_video(run, tmp_path / "a.mp4", VideoSettings(side, side, 10))
    )
    long = _traced_peak(
        lambda: render_video(run, tmp_path / "b.mp4", VideoSettings(side, side, 60))
    )
    assert round(run.duration * 60) - round(run.duration * 10) == 100  # frames more
    assert long - short < 4 * side * side * 3  # holding them would be 100 frames more


def test_a_failure_while_streaming_leaves_no_file(tmp_path):
    from gavagai.body.render import write_video

    def frames():
        yield np.zeros((32, 32, 3), np.uint8)
        raise RuntimeError("renderer lost")

    with pytest.raises(RuntimeError, match="renderer lost"):
        write_video(frames(), tmp_path / "x.mp4", fps=10)
    assert not list(tmp_path.iterdir())


def test_a_successful_encoding_prints_nothing(tmp_path, capfd):
    """ffmpeg's probe warned "not enough frames to estimate rate" on stderr for a
    large frame at 1 fps (a run that succeeded printed six ffmpeg lines)."""
    from gavagai.body.render import write_video

    frames = [np.full((1920, 1920, 3), 40 * i, np.uint8) for i in range(2)]
    write_video(frames, tmp_path / "v.mp4", 1)
    out, err = capfd.readouterr()
    assert (tmp_path / "v.mp4").stat().st_size > 0
    assert out == "" and err == "", err
