"""The studio's routes (Starlette): the page, its static files and the JSON API.

Every request body is read with a size cap before it is parsed; every field is
checked by :mod:`gavagai.studio.teach`; a refusal is a JSON ``{"error": ...}`` with
status 4xx and stores nothing. No client-given string is ever used as a path: ids
are made by the server and looked up, video names are matched against the ids the
lesson holds. ``docs/studio.md`` lists the endpoints.
"""

from __future__ import annotations

import contextlib
import json
import re
import threading
from functools import lru_cache
from pathlib import Path

import numpy as np
from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from gavagai.errors import InputError
from gavagai.studio import jobs as jobs_mod
from gavagai.studio import teach
from gavagai.studio.lesson import Lesson, wav_bytes

_VIDEO = re.compile(r"(t\d{3,6})-(default|paper)\.mp4")
#: Voices offered on the page (any eSpeak NG voice is accepted).
VOICES = ("en", "en-us", "en+f2", "en+m3", "fr", "de", "es", "it")


class RequestTooLarge(Exception):
    pass


class WrongType(Exception):
    """A request not declared as the endpoint's type: refused unread. A page of
    another origin can post a form (text/plain, url-encoded, multipart) to a local
    studio without a CORS preflight; any other type needs one, which the studio
    never grants. So every POST names its type: JSON, or audio for a recording."""

    field = "Content-Type"


def _require_type(request: Request, wanted: str) -> None:
    """Raise :class:`WrongType` unless the request's media type is ``wanted`` (or, for
    ``"audio/"``, any audio type)."""
    media = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if not (media == wanted or (wanted.endswith("/") and media.startswith(wanted))):
        raise WrongType(
            f"expected {wanted}{'*' if wanted.endswith('/') else ''}, got {media or 'none'}"
        )


def _error(exc: Exception, status: int = 422) -> JSONResponse:
    field = getattr(exc, "field", None)
    return JSONResponse({"error": str(exc), "field": field}, status_code=status)


async def _body(request: Request, cap: int) -> bytes:
    """The request body, refused beyond ``cap`` bytes (before reading it, if it says so)."""
    declared = request.headers.get("content-length")
    if declared is not None and (not declared.isdigit() or int(declared) > cap):
        raise RequestTooLarge(f"request body of {declared} bytes; at most {cap}")
    data = bytearray()
    async for chunk in request.stream():
        data += chunk
        if len(data) > cap:
            raise RequestTooLarge(f"request body over {cap} bytes")
    return bytes(data)


async def _json(request: Request):
    _require_type(request, "application/json")
    data = await _body(request, teach.LIMITS["max_request_bytes"])
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(None, None, f"not JSON ({exc})") from None
    except RecursionError:
        raise InputError(None, None, "JSON nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise InputError(None, None, f"not JSON this server reads ({exc})") from None


class Studio:
    """The server's state: the lesson, the demonstration body, the job queue."""

    def __init__(self, folder: str | Path) -> None:
        from gavagai.body.env import make_environment

        self.lesson = Lesson(folder)
        self.video_dir = self.lesson.folder / "studio" / "videos"
        self.recordings = teach.Recordings()
        self.jobs = jobs_mod.Jobs()
        self.env = make_environment(teach.CONTROL_RATE_HZ)  # demonstrations' replays
        self.env_lock = threading.Lock()
        self._test_env = None  # the job worker's own body

    # ------------------------------------------------------------------ views
    def config(self) -> dict:
        return _config(self.env)

    def lesson_view(self) -> dict:
        version, records = self.lesson.snapshot()
        out = []
        for rec in records:
            item = {k: rec.get(k) for k in ("id", "role", "task", "object", "start")}
            item["studio"] = rec.get("studio")
            if rec.get("path"):
                item.update(self.lesson.hand_path(rec))
            if rec["role"] == "test":
                item["videos"] = [
                    f"/api/videos/{rec['id']}-{n}.mp4"
                    for n in jobs_mod.LEARNERS
                    if (self.video_dir / f"{rec['id']}-{n}.mp4").is_file()
                ]
            out.append(item)
        model = self.jobs.model
        learned = None
        if model is not None:
            learned = {"version": model.version, "groups": model.groups}
        return {
            "version": version,
            "revision": self.revision(),
            "records": out,
            "learned": learned,
            "jobs": self.jobs.active(),
        }

    def revision(self) -> list:
        """What changes whenever the lesson or the learned model does (for polling), and
        the server run (the learned model lives in its memory only)."""
        model = self.jobs.model
        return [self.lesson.revision, None if model is None else id(model), self.jobs.run]

    # ------------------------------------------------------------------ actions
    def add_demo(self, body) -> dict:
        ctx = teach.parse_context(body, self.recordings, self.env.physics, ("path",))
        t, xy, rest_s = teach.parse_path(body.get("path"), ctx.start, self.env.physics)
        ep = teach.episode(ctx, "demo")
        ep.path_t, ep.path_xy = t, xy
        with self.env_lock:
            tracking = teach.replay_demonstration(ep, self.env)
        rec = self.lesson.add(ep, {**ctx.notes, "tracking": tracking})
        return {
            "record": rec,
            "tracking": tracking,
            "path": {"samples": len(t), "duration_s": round(float(t[-1]), 3), "rest_s": rest_s},
            "achieved": np.round(ep.perceived.hand, 4).tolist(),
        }

    def start_test(self, body) -> dict:
        model = self.jobs.model
        if model is None:
            raise InputError(
                None, "lesson", "nothing learned in this server run: press Learn first"
            )
        if model.version != self.lesson.version:
            raise InputError(None, "lesson", "the lesson changed since Learn: press Learn again")
        learner = body.get("learner", "default") if isinstance(body, dict) else None
        if learner not in jobs_mod.LEARNERS:
            raise InputError(None, "learner", f"expected one of {', '.join(jobs_mod.LEARNERS)}")
        if learner not in model.results:
            raise InputError(
                None,
                "learner",
                f"the {learner} learner found no group in this lesson: test with another "
                "learner, or show each task more often and Learn again",
            )
        ctx = teach.parse_context(body, self.recordings, self.env.physics, ("learner",))
        ep = teach.episode(ctx, "test")
        self.lesson.add(ep, ctx.notes)

        def work(job):
            from gavagai.body.env import make_environment

            self._remove_videos(ep.id)  # of a deleted test whose id this one reuses
            if self._test_env is None:
                self._test_env = make_environment(teach.CONTROL_RATE_HZ)
            return jobs_mod.test_context(job, model, ep, self._test_env, self.video_dir, learner)

        return self.jobs.submit("test", work).view() | {"test": ep.id}

    def delete(self, record_id: str) -> dict | None:
        """Delete one record (undo) and, for a test, its videos."""
        rec = self.lesson.delete(record_id)
        if rec is not None and rec.get("role") == "test":
            self._remove_videos(rec["id"])
        return rec

    def _remove_videos(self, test_id: str) -> None:
        for name in jobs_mod.LEARNERS:
            (self.video_dir / f"{test_id}-{name}.mp4").unlink(missing_ok=True)

    def start_learn(self) -> dict:
        def work(job):
            model = jobs_mod.learn_lesson(job, self.lesson)
            self.jobs.model = model
            return {"version": model.version, "groups": model.groups}

        return self.jobs.submit("learn", work).view()


@lru_cache(maxsize=1)
def _camera_view() -> dict:
    """The top camera's square of the table, paper units: the page draws what the video shows."""
    import mujoco

    from gavagai.body import units
    from gavagai.body.physics import model_xml

    m = mujoco.MjModel.from_xml_string(model_xml())
    cam = m.camera("top")
    cx, cy = units.to_paper(cam.pos[:2])
    half = float(units.to_paper(m.cam_fovy[cam.id])) / 2
    view = {"x0": cx - half, "x1": cx + half, "y0": cy - half, "y1": cy + half}
    return {"view": view, "puck_radius": float(units.to_paper(m.geom("puck").size[0]))}


def _config(env) -> dict:
    from gavagai.body import units
    from gavagai.body.physics import MAX_SPEED
    from gavagai.teacher.lasa import lasa_shapes

    geo = env.physics.geometry
    x0, x1, y0, y1 = units.reachable_box()
    return {
        **_camera_view(),
        "reach": {"x0": x0, "x1": x1, "y0": y0, "y1": y1},
        "arm": {
            "base": units.to_paper(geo.base).tolist(),
            "lengths": units.to_paper(geo.lengths).tolist(),
        },
        "max_speed": MAX_SPEED,
        "limits": teach.LIMITS,
        "voices": VOICES,
        "lasa_shapes": lasa_shapes(),
        "learners": jobs_mod.LEARNERS,
        "framings": jobs_mod.FRAMINGS,
        "defaults": {"object": [0.0, 1.5], "start": [0.0, -1.4]},
    }


def _pose(env, x: float, y: float) -> list | None:
    """The arm's joints (paper units) with the hand at (x, y), as the body would place it."""
    from gavagai.body import kinematics, units
    from gavagai.body.physics import REST_POSTURE

    geo = env.physics.geometry
    if not env.physics.workspace.contains(np.array([x, y])):
        return None
    q = kinematics.inverse(geo, units.to_metres(np.array([x, y])), REST_POSTURE)
    if q is None:
        return None
    a = np.cumsum(q)
    pts = [geo.base]
    for length, ang in zip(geo.lengths, a, strict=True):
        pts.append(pts[-1] + length * np.array([np.cos(ang), np.sin(ang)]))
    return np.round(units.to_paper(np.array(pts)), 4).tolist()


async def _guarded(fn, *args) -> Response:
    """Run ``fn`` off the event loop; a refusal becomes its JSON answer."""
    try:
        return JSONResponse(await run_in_threadpool(fn, *args))
    except RequestTooLarge as exc:
        return _error(exc, 413)
    except InputError as exc:
        return _error(exc)


async def _with_json(request: Request, fn) -> Response:
    try:
        body = await _json(request)
    except RequestTooLarge as exc:
        return _error(exc, 413)
    except WrongType as exc:
        return _error(exc, 415)
    except InputError as exc:
        return _error(exc, 400)
    return await _guarded(fn, body)


def _studio(request: Request) -> Studio:
    return request.app.state.studio


async def index(request: Request) -> Response:
    return FileResponse(Path(__file__).parent / "static" / "index.html")


async def config(request: Request) -> Response:
    return JSONResponse(_studio(request).config())


async def lesson(request: Request) -> Response:
    return await _guarded(_studio(request).lesson_view)


async def revision(request: Request) -> Response:
    return JSONResponse({"revision": _studio(request).revision()})


async def pose(request: Request) -> Response:
    try:
        x, y = float(request.query_params["x"]), float(request.query_params["y"])
        if not (np.isfinite(x) and np.isfinite(y)):
            raise ValueError
    except (KeyError, ValueError):
        return _error(InputError(None, "x, y", "expected two finite numbers"), 400)
    return JSONResponse({"joints": _pose(_studio(request).env, x, y)})


async def speak(request: Request) -> Response:
    from gavagai.teacher import speech

    voice = request.query_params.get("voice", "en")
    try:
        text = teach.word_text(request.query_params.get("text", ""), "text")
    except InputError as exc:
        return _error(exc)
    if problem := teach.voice_problem(voice):
        return _error(InputError(None, "voice", problem))
    wave = await run_in_threadpool(speech.synthesize, text, voice=voice)
    if not np.abs(wave).max(initial=0) > 0:
        return _error(InputError(None, "text", f"eSpeak NG says nothing for {text!r}"))
    return Response(wav_bytes(wave), media_type="audio/wav")


async def recordings(request: Request) -> Response:
    try:
        _require_type(request, "audio/")
        data = await _body(request, teach.LIMITS["max_upload_bytes"])
    except WrongType as exc:
        return _error(exc, 415)
    except RequestTooLarge as exc:
        return _error(exc, 413)
    return await _guarded(_studio(request).recordings.add, data)


async def demos(request: Request) -> Response:
    return await _with_json(request, _studio(request).add_demo)


async def delete_demo(request: Request) -> Response:
    rec = await run_in_threadpool(_studio(request).delete, request.path_params["id"])
    if rec is None:
        return _error(InputError(None, "id", "no such record"), 404)
    return JSONResponse({"deleted": rec["id"]})


async def learn(request: Request) -> Response:
    try:  # no body to read: the type alone keeps another origin's form out
        _require_type(request, "application/json")
    except WrongType as exc:
        return _error(exc, 415)
    return JSONResponse(_studio(request).start_learn(), status_code=202)


async def tests(request: Request) -> Response:
    resp = await _with_json(request, _studio(request).start_test)
    if resp.status_code == 200:
        resp.status_code = 202
    return resp


async def job(request: Request) -> Response:
    j = _studio(request).jobs.get(request.path_params["id"])
    if j is None:
        return _error(InputError(None, "job", "no such job"), 404)
    return JSONResponse(j.view())


async def video(request: Request) -> Response:
    """A test's video: the name must be one the server made for a test it holds."""
    studio = _studio(request)
    m = _VIDEO.fullmatch(request.path_params["name"])
    ids = {r["id"] for r in studio.lesson.snapshot()[1]}
    path = studio.video_dir / m.group(0) if m and m.group(1) in ids else None
    if path is None or not path.is_file():
        return _error(InputError(None, "video", "no such video"), 404)
    return FileResponse(path, media_type="video/mp4")


ROUTES = [
    Route("/", index),
    Route("/api/config", config),
    Route("/api/lesson", lesson),
    Route("/api/revision", revision),
    Route("/api/pose", pose),
    Route("/api/speech", speak),
    Route("/api/recordings", recordings, methods=["POST"]),
    Route("/api/demos", demos, methods=["POST"]),
    Route("/api/demos/{id}", delete_demo, methods=["DELETE"]),
    Route("/api/learn", learn, methods=["POST"]),
    Route("/api/tests", tests, methods=["POST"]),
    Route("/api/jobs/{id}", job),
    Route("/api/videos/{name}", video),
    Mount("/static", StaticFiles(packages=[("gavagai.studio", "static")]), name="static"),
]


def make_app(folder: str | Path) -> Starlette:
    """The studio's ASGI app on the lesson folder ``folder``."""
    studio = Studio(folder)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        studio.jobs.shutdown()
        studio.lesson.close()

    app = Starlette(routes=ROUTES, lifespan=lifespan)
    app.state.studio = studio
    return app
