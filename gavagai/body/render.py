"""Off-screen rendering of body runs to browser-playable H.264 video.

``MUJOCO_GL`` defaults to ``egl`` (set in :mod:`gavagai` before mujoco is
imported). Frames are rendered from the recorded joint trajectory after the
run, so rendering never slows or perturbs the simulation. The hand's path is
drawn into the 3-D scene as a polyline (line geoms: capsules cost the software
rasteriser half the frame rate); other paths (the demonstration,
a nominal figure) can be drawn beside it as ghosts. Frames are streamed to the
encoder as they are rendered (:func:`iter_frames`, :func:`write_video`), so a
video of any length needs the memory of one frame.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import mujoco
import numpy as np

from gavagai.body import units
from gavagai.body.physics import model_xml
from gavagai.body.run import BodyRun
from gavagai.errors import RenderingUnavailable
from gavagai.io import atomic_file
from gavagai.parallel import deferrable

TRAIL_RGBA = np.array([0.95, 0.35, 0.05, 0.9], dtype=np.float32)
GHOST_RGBA = np.array([0.15, 0.45, 0.85, 0.45], dtype=np.float32)
_TRAIL_Z = 0.0015  # just above the table, below the puck and the arm


@dataclass(frozen=True)
class VideoSettings:
    width: int = 480
    height: int = 480
    fps: int = 25


def _make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    try:
        return mujoco.Renderer(model, height, width, max_geom=4000)
    except Exception as exc:  # mujoco raises several types depending on the backend
        backend = os.environ.get("MUJOCO_GL", "<unset>")
        raise RenderingUnavailable(
            f"off-screen rendering with MUJOCO_GL={backend} failed ({exc}). Alternatives: "
            "MUJOCO_GL=egl (needs libEGL and Mesa or a GPU driver), MUJOCO_GL=osmesa "
            "(needs libosmesa6), MUJOCO_GL=glfw under a display (e.g. xvfb-run), or run "
            "without video (--no-video). The backend is fixed when mujoco is first imported: "
            "set MUJOCO_GL in the environment, or import gavagai before mujoco."
        ) from exc


def check_rendering() -> None:
    """Fail early, with the alternatives, when no off-screen GL context can be made."""
    model = mujoco.MjModel.from_xml_string(model_xml())
    _make_renderer(model, 16, 16).close()


def _add_polyline(
    scene: mujoco.MjvScene, pts_m: np.ndarray, rgba: np.ndarray, width_px: float
) -> None:
    pts_m = np.asarray(pts_m, float)
    # Segments of no length are skipped (np.allclose per pair, tested at once: the
    # pairwise call cost 50 us a segment, a sixth of a video's time).
    still = np.all(np.isclose(pts_m[:-1], pts_m[1:]), axis=1) if len(pts_m) > 1 else []
    for a, b, skip in zip(pts_m[:-1], pts_m[1:], still, strict=True):
        if scene.ngeom >= scene.maxgeom:
            return
        if skip:
            continue
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.zeros(9), rgba
        )
        mujoco.mjv_connector(
            g,
            mujoco.mjtGeom.mjGEOM_LINE,
            width_px,
            np.array([a[0], a[1], _TRAIL_Z]),
            np.array([b[0], b[1], _TRAIL_Z]),
        )
        scene.ngeom += 1


def _decimate_index(p: np.ndarray, min_step_m: float) -> np.ndarray:
    """Indices of points at least ``min_step_m`` apart: bounds the geoms a trail costs."""
    if len(p) == 0:
        return np.zeros(0, int)
    keep = [0]
    last = p[0]
    for i in range(1, len(p)):
        if np.hypot(*(p[i] - last)) >= min_step_m:
            keep.append(i)
            last = p[i]
    if keep[-1] != len(p) - 1:
        keep.append(len(p) - 1)
    return np.asarray(keep)


def _decimate(p: np.ndarray, min_step_m: float) -> np.ndarray:
    return p[_decimate_index(p, min_step_m)]


def frame_times(duration: float, fps: int) -> np.ndarray:
    """Frame ``i`` shows time ``i / fps``; a run of ``duration`` s has ``round(duration*fps)``."""
    return np.arange(round(duration * fps)) / fps


def iter_frames(
    run: BodyRun,
    settings: VideoSettings = VideoSettings(),
    *,
    ghosts: Sequence[np.ndarray] = (),
    title: str | None = None,
) -> Iterator[np.ndarray]:
    """RGB frames (h, w, 3) of ``run``, one at a time; ``ghosts`` are paths (paper
    units) drawn faint.

    Lazy, so that a video is encoded while it is rendered and its memory is one
    frame, not the whole video (a 60 s reproduction at 1920x1080 and 60 fps would
    be 22 GB of frames). The renderer is released when the iterator is exhausted
    or closed.
    """
    model = mujoco.MjModel.from_xml_string(model_xml())
    # The off-screen buffer exactly the frame's size: the model's 1280 x 1280 made
    # every 480 x 480 frame cost 9.8 ms instead of 7.6 (software GL resolves and
    # reads the whole multisampled buffer), with the same pixels.
    model.vis.global_.offwidth = settings.width
    model.vis.global_.offheight = settings.height
    data = mujoco.MjData(model)
    renderer = _make_renderer(model, settings.height, settings.width)
    step = 0.004  # metres between trail points: smooth at 480 px, few geoms
    ghosts_m = [_decimate(units.to_metres(g), step) for g in ghosts]
    hand_m = units.to_metres(run.hand_fine)
    trail_idx = _decimate_index(hand_m, step)
    line_px = max(1.5, settings.height / 200)  # line geoms are sized in pixels
    try:
        for t in frame_times(run.duration, settings.fps):
            i = min(int(np.searchsorted(run.physics_time, t)), len(run.physics_time) - 1)
            data.qpos[:] = run.qpos[i]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)  # cameras and lights follow the bodies
            renderer.update_scene(data, camera="top")
            for g in ghosts_m:
                _add_polyline(renderer.scene, g, GHOST_RGBA, line_px)
            upto = trail_idx[: np.searchsorted(trail_idx, i, side="right")]
            trail = np.concatenate([hand_m[upto], hand_m[i : i + 1]])
            _add_polyline(renderer.scene, trail, TRAIL_RGBA, 1.5 * line_px)
            img = renderer.render()
            if title:
                _caption(img, f"{title}   t={t:4.1f}s")
            yield img
    finally:
        renderer.close()


def render_frames(
    run: BodyRun,
    settings: VideoSettings = VideoSettings(),
    *,
    ghosts: Sequence[np.ndarray] = (),
    title: str | None = None,
) -> np.ndarray:
    """All frames of :func:`iter_frames` in one array (n, h, w, 3): for checks and
    benchmarks; videos are written from the iterator, one frame at a time."""
    frames = list(iter_frames(run, settings, ghosts=ghosts, title=title))
    if not frames:
        return np.zeros((0, settings.height, settings.width, 3), np.uint8)
    return np.stack(frames)


def _caption(img: np.ndarray, text: str) -> None:
    scale = img.shape[0] / 800
    cv2.putText(
        img,
        text,
        (8, int(24 * scale * 1.6)),
        cv2.FONT_HERSHEY_SIMPLEX,
        scale,
        (20, 20, 20),
        max(1, int(2 * scale)),
        cv2.LINE_AA,
    )


def write_video(frames: Iterable[np.ndarray], path: str | Path, fps: int) -> Path:
    """Encode RGB frames to H.264 yuv420p MP4 (plays in browsers), atomically.

    ``frames`` may be an iterator (:func:`iter_frames`): each frame goes to the
    encoder (an ffmpeg process, which encodes while the next frame is rendered) as
    soon as it is made, and is then dropped. The video is written to a temporary
    file beside ``path`` and moved over it only when complete.
    """
    path = Path(path)
    frames = iter(frames)
    try:
        with atomic_file(path, suffix=".mp4") as tmp:  # ffmpeg picks MP4 by the suffix
            _encode(frames, tmp, fps, path)
    finally:
        if hasattr(frames, "close"):
            frames.close()  # releases the renderer of an unfinished iter_frames
    return path


def _encode(frames, tmp: str, fps: int, path: Path) -> None:
    """Feed ``frames`` to ffmpeg writing ``tmp``; stop ffmpeg if anything fails."""
    writer = None
    try:
        for f in frames:
            if writer is None:
                writer = _encoder(tmp, f.shape[1], f.shape[0], fps)
            writer.send(np.ascontiguousarray(f))
        if writer is None:
            raise ValueError(f"{path}: no frames to write")
        writer.close()
    except BaseException:
        if writer is not None:
            with contextlib.suppress(Exception):
                writer.close()  # stops the ffmpeg process
        raise


def _encoder(tmp: str, width: int, height: int, fps: int):
    """An imageio-ffmpeg writer (a generator fed with frames) for H.264 yuv420p."""
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(
        tmp,
        (width, height),
        fps=fps,
        codec="libx264",
        pix_fmt_out="yuv420p",
        macro_block_size=1,
        output_params=["-crf", "23", "-movflags", "+faststart"],
        # Its warnings (e.g. "not enough frames to estimate rate" at 1 fps) are
        # not the user's to act on; errors still reach stderr.
        ffmpeg_log_level="error",
    )
    writer.send(None)
    return writer


@deferrable
def render_video(
    run: BodyRun,
    path: str | Path,
    settings: VideoSettings = VideoSettings(),
    *,
    ghosts: Sequence[np.ndarray] = (),
    title: str | None = None,
) -> Path:
    """Render ``run`` and write it to ``path`` (H.264 MP4), streaming: memory of one frame."""
    frames = iter_frames(run, settings, ghosts=ghosts, title=title)
    return write_video(frames, path, settings.fps)


def read_video(path: str | Path) -> tuple[np.ndarray, float]:
    """Decode a video back to RGB frames and its frame rate (for checks)."""
    cap = cv2.VideoCapture(str(path))
    fps = cap.get(cv2.CAP_PROP_FPS)
    frames = []
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    cap.release()
    return np.asarray(frames), fps
