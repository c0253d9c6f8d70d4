"""The studio server without a person: refusals, a killed server, the lesson folder, the CLI.

Every refusal must name what is wrong and store nothing; a server killed with
SIGKILL at random moments while demonstrations arrive must leave a lesson that
the dataset loader reads whole, with no file that no record names.
"""

from __future__ import annotations

import asyncio
import http.client
import io
import json
import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np
import pytest
import soundfile as sf

from gavagai.teacher.dataset import load_dataset
from gavagai.teacher.demos import Episode
from tests.studio_support import (
    ROOT,
    Server,
    circle_path,
    draw_demo,
    launch,
    open_page,
    polygon_path,
    shot,
    square_corners,
)

START, OBJECT = [0.0, -1.4], [0.2, 1.5]


def path_body(t, xy, **context) -> dict:
    """A demonstration request as the page sends it, sampled at 100 Hz."""
    tt = np.arange(0, t[-1], 0.01)
    xy = np.c_[np.interp(tt, t, xy[:, 0]), np.interp(tt, t, xy[:, 1])]
    body = {"object": OBJECT, "start": START, "speech": {"kind": "none"}, "gesture": None}
    return {**body, **context, "path": {"t": tt.tolist(), "xy": xy.tolist()}}


def wav(seconds: float, rate: int = 48_000, channels: int = 1) -> bytes:
    buf = io.BytesIO()
    n = int(seconds * rate)
    x = 0.1 * np.sin(np.arange(n) * 0.05)[:, None].repeat(channels, 1)
    sf.write(buf, x, rate, format="WAV", subtype="PCM_16")
    return buf.getvalue()


def lesson_files(folder) -> set[str]:
    return {
        f"{p.parent.name}/{p.name}"
        for sub in ("audio", "paths", "gestures")
        if (folder / sub).is_dir()
        for p in (folder / sub).iterdir()
    }


def named_files(folder) -> set[str]:
    mpath = folder / "manifest.json"
    if not mpath.exists():
        return set()
    recs = json.loads(mpath.read_text())["records"]
    return {r[k] for r in recs for k in ("audio", "path", "gesture") if r.get(k)}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """One server for the refusal tests: each of them must leave the lesson empty."""
    s = Server(tmp_path_factory.mktemp("refusals") / "lesson").start()
    yield s
    s.stop()


# --------------------------------------------------------------------------- refusals
def _bad_demos() -> list[tuple[dict | bytes, int, str]]:
    t, xy = circle_path(START, OBJECT)
    good = path_body(t, xy)
    p = good["path"]
    slow = {"t": p["t"][::10], "xy": p["xy"][::10]}
    back = {"t": [*p["t"][:5], p["t"][2], *p["t"][6:]], "xy": p["xy"]}
    moved = {"t": p["t"], "xy": [[x + 0.5, y] for x, y in p["xy"]]}
    return [
        (b"{not json", 400, "not JSON"),
        (b"\xff\xfe", 400, "not JSON"),
        ([], 422, "expected a JSON object"),
        ({}, 422, "object: expected [x, y]"),
        ({**good, "object": [float("nan"), 1.0]}, 422, "object: expected [x, y]"),
        ({**good, "object": [9.0, 9.0]}, 422, "off the table"),
        ({**good, "start": [0.0, -4.0]}, 422, "out of the arm's reach"),
        ({**good, "path": None}, 422, "path: expected"),
        ({**good, "path": {"t": [0, 1], "xy": [[0, 0]]}}, 422, "one [x, y] per time"),
        ({**good, "path": back}, 422, "times must increase"),
        ({**good, "path": slow}, 422, "sampled at 10 Hz"),
        ({**good, "path": moved}, 422, "must begin at the hand start"),
        ({**good, "speech": {"kind": "shout"}}, 422, "speech: expected an object with kind"),
        ({**good, "speech": {"kind": "word", "text": ""}}, 422, "speech.text"),
        ({**good, "speech": {"kind": "word", "text": "hi", "voice": "klingon"}}, 422, "klingon"),
        ({**good, "speech": {"kind": "recording", "recording": "r9"}}, 422, "unknown recording"),
        ({**good, "speech": {"kind": "word", "text": "a\u202eb"}}, 422, "only printable"),
        ({**good, "speech": {"kind": "word", "text": "a\u0000b"}}, 422, "only printable"),
        ({**good, "speech": {"kind": "word", "text": "..."}}, 422, "eSpeak NG says nothing"),
        ({**good, "speech": {"kind": "word", "text": "a", "voice": "en+/etc/x"}}, 422, "voice"),
        ({**good, "gesture": {"kind": "drawn", "points": [[0, 0]] * 3}}, 422, "10-4000 points"),
        ({**good, "gesture": {"kind": "lasa", "shape": "../etc"}}, 422, "unknown LASA shape"),
        ({**good, "label": 7}, 422, "label"),
        ({**good, "contact": "yes"}, 422, "contact"),
        # numpy reads true as 1, and an integer of 401 digits overflowed to a 500
        ({**good, "object": [True, 1.5]}, 422, "object: expected [x, y]"),
        (
            json.dumps(good).replace('"object": [0.2', '"object": [' + "1" * 401).encode(),
            422,
            "object: expected [x, y]",
        ),
        ({**good, "path": {"t": [False, *p["t"][1:]], "xy": p["xy"]}}, 422, "must hold numbers"),
        (b"[" * 100_000 + b"]" * 100_000, 400, "nested too deeply"),
        (  # deep enough to overflow a recursive check, not the JSON parser
            json.dumps(good)
            .replace('"object": [0.2', '"object": ' + "[" * 600 + "[0.2")
            .replace('1.5], "start"', "1.5]" + "]" * 600 + ', "start"')
            .encode(),
            422,
            "object: expected [x, y]",
        ),
        ({**good, "object": ["0.2", "1.5"]}, 422, "object: expected [x, y]"),
        # a misspelt key would be ignored and the default stored in its place
        ({**good, "lable": "wave"}, 422, "lable: unknown key"),
        ({**good, "speech": {"kind": "word", "text": "hi", "voise": "fr"}}, 422, "speech.voise"),
        ({**good, "gesture": {"kind": "lasa", "shape": "Sine", "points": []}}, 422, "gesture.po"),
        ({**good, "path": {**p, "dt": 0.02}}, 422, "path.dt: unknown key"),
        ({**good, "learner": "paper"}, 422, "learner: unknown key"),
    ]


def declared(server, path: str, n: int, ctype: str = "application/json") -> tuple[int, dict]:
    """A request whose headers announce ``n`` bytes: refused before the body is read."""
    import http.client

    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    conn.putrequest("POST", path)
    conn.putheader("Content-Length", str(n))
    conn.putheader("Content-Type", ctype)
    conn.endheaders()
    r = conn.getresponse()
    out = r.status, json.loads(r.read())
    conn.close()
    return out


def test_malformed_demonstrations_are_refused_and_nothing_is_stored(server):
    for body, status, words in _bad_demos():
        raw = body if isinstance(body, bytes) else json.dumps(body).encode()
        code, answer = server.request("POST", "/api/demos", raw)
        assert (code, words in answer.get("error", "")) == (status, True), (answer, words)
    # only a body declared as JSON is read: a form of another origin needs no preflight
    for ctype in ("text/plain", "application/x-www-form-urlencoded"):
        code, answer = server.request(
            "POST", "/api/demos", json.dumps(path_body(*circle_path(START, OBJECT))).encode(), ctype
        )
        assert code == 415 and answer["field"] == "Content-Type", answer
    code, answer = declared(server, "/api/demos", 2_500_000)
    assert code == 413 and "at most 2000000" in answer["error"]
    assert server.request("GET", "/api/lesson")[1]["records"] == []
    assert lesson_files(server.folder) == set()
    assert not (server.folder / "manifest.json").exists()


def test_bad_uploads_are_refused(server):
    cases = [
        (b"hello, not a sound", 422, "not a WAV file"),
        (b"RIFF\x00\x00\x00\x00WAVE" + b"\x00" * 64, 422, "unreadable WAV"),
        (wav(8.0, rate=8000), 422, "8.00 s long; expected 0.2-5 s"),
        (wav(0.05), 422, "0.05 s long"),
    ]
    for data, status, words in cases:
        code, answer = server.request("POST", "/api/recordings", data, "audio/wav")
        assert (code, words in answer.get("error", "")) == (status, True), (answer, words)
    code, answer = declared(server, "/api/recordings", 1_500_000, "audio/wav")
    assert code == 413 and "at most 1000000" in answer["error"]
    code, answer = server.request("POST", "/api/recordings", wav(1.0), "text/plain")
    assert code == 415 and answer["field"] == "Content-Type", answer
    code, answer = server.request("POST", "/api/recordings", wav(1.0, channels=2), "audio/wav")
    assert code == 200 and answer["duration_s"] == 1.0 and answer["sample_rate"] == 48_000
    assert lesson_files(server.folder) == set()  # an upload alone is not stored


def test_every_other_endpoint_refuses_malformed_requests(server):
    get, post = (lambda p: server.request("GET", p)), (lambda p, b: server.request("POST", p, b))
    assert get("/api/pose?x=a&y=1")[0] == 400
    assert get("/api/pose?x=0")[0] == 400
    assert get("/api/pose?x=0&y=-1.4")[1]["joints"][-1] == pytest.approx(START, abs=1e-3)
    assert get("/api/pose?x=40&y=0")[1]["joints"] is None
    import urllib.request

    with urllib.request.urlopen(server.url + "/api/speech?text=flower&voice=en") as r:
        assert r.headers["Content-Type"] == "audio/wav" and r.read(4) == b"RIFF"
    assert get("/api/speech?text=")[0] == 422
    assert "klingon" in get("/api/speech?text=hi&voice=klingon")[1]["error"]
    # a variant name is read as a file: no path may get there
    assert "not a voice name" in get("/api/speech?text=hi&voice=en%2B%2Fetc%2Fpasswd")[1]["error"]
    assert "says nothing" in get("/api/speech?text=...")[1]["error"]
    assert "printable" in get("/api/speech?text=a%0Ab")[1]["error"]
    assert get("/api/jobs/j9999")[0] == 404
    assert get("/api/videos/..%2Fmanifest.json")[0] == 404
    assert get("/api/videos/t000-default.mp4")[0] == 404
    assert server.request("DELETE", "/api/demos/d000")[0] == 404
    code, answer = post("/api/tests", {"object": OBJECT, "start": START})
    assert code == 422 and "press Learn first" in answer["error"]
    code, answer = post("/api/learn", None)  # undeclared: another origin's form
    assert code == 415 and answer["field"] == "Content-Type", answer
    code, job = post("/api/learn", {})
    assert code == 202
    while job["state"] in ("queued", "running"):
        time.sleep(0.1)
        job = get(f"/api/jobs/{job['job']}")[1]
    assert job["state"] == "failed" and "at least two demonstrations" in job["error"]
    assert lesson_files(server.folder) == set()


def test_an_out_of_reach_or_too_fast_drag_is_refused_in_the_page(server):
    from playwright.async_api import async_playwright

    async def drags():
        async with async_playwright() as p:
            browser = await launch(p)
            page = await open_page(browser, server.url)
            t = np.linspace(0, 1.0, 50)
            down = np.c_[np.zeros(50), np.linspace(-1.4, -3.0, 50)]  # below the reach
            out = [await draw_demo(page, t, down)]
            await shot(page, "08_refused_out_of_reach")
            fast = np.c_[np.linspace(0, 3.0, 50), np.full(50, -1.4)]  # 3 units in 0.4 s
            out.append(await draw_demo(page, t * 0.4, fast))
            out.append(await page.locator("#demo-list li").count())
            out.append(await hostile_clicks(page))
            await browser.close()
            return out

    reach, fast, listed, (dblclick, short, held, obj, view) = asyncio.run(drags())
    assert reach.startswith("Refused, nothing stored") and "out of reach at (0.00, -2.7" in reach
    assert fast.startswith("Refused, nothing stored") and "too fast for the arm" in fast
    assert dblclick == "No movement recorded."
    assert "the movement lasts 0.1" in short and "0.3-60 s" in short
    assert held.startswith("Refused, nothing stored") and "no movement" in held
    # a marker dragged off the canvas stays at its edge, where it can be taken back
    assert view["x0"] <= obj[0] <= view["x1"] and view["y0"] <= obj[1] <= view["y1"]
    assert listed == 0 and lesson_files(server.folder) == set()


async def hostile_clicks(page) -> tuple:
    """A double-click on the hand start, a flick, a press held still for a second, the
    object dragged far off the canvas: the status lines and where the object ended."""
    from tests.studio_support import _to_page

    await page.check("#mode-demonstrate")
    to_page = await _to_page(page)
    await page.mouse.dblclick(*to_page(START))
    await page.wait_for_function("() => document.getElementById('status').className === 'error'")
    out = [await page.inner_text("#status")]
    flick = np.c_[np.linspace(0, 0.3, 10), np.full(10, START[1])]
    out.append(await draw_demo(page, np.linspace(0, 0.1, 10), flick))
    still = np.c_[np.linspace(0, 0.01, 50), np.full(50, START[1])]  # a one-pixel wiggle
    out.append(await draw_demo(page, np.linspace(0, 1.0, 50), still))
    await page.check("#mode-arrange")
    await page.mouse.move(*to_page(OBJECT))
    await page.mouse.down()
    await page.mouse.move(*to_page([30.0, 30.0]), steps=5)
    await page.mouse.up()
    out.append(await page.evaluate("window.studio.state.object"))
    out.append(await page.evaluate("window.studio.state.config.view"))
    return tuple(out)


# --------------------------------------------------------------------------- killed server
def test_a_killed_server_leaves_no_half_written_demonstration(tmp_path):
    rng = np.random.default_rng(3)
    folder = tmp_path / "lesson"
    accepted = 0
    for _ in range(3):
        server = Server(folder).start()
        n_before = len(server.request("GET", "/api/lesson")[1]["records"])
        assert n_before == accepted or n_before == accepted + 1  # one may land as it dies
        accepted = n_before
        answers = []

        def teach(server=server, answers=answers):
            while True:
                start = [float(v) for v in rng.uniform([-0.2, -1.5], [0.2, -1.3])]
                t, xy = circle_path(start, OBJECT, laps=1.0)
                try:
                    answers.append(
                        server.request("POST", "/api/demos", path_body(t, xy, start=start))[0]
                    )
                except (OSError, http.client.HTTPException):  # killed mid-answer
                    return

        worker = threading.Thread(target=teach, daemon=True)
        worker.start()
        time.sleep(rng.uniform(0.5, 2.5))
        server.kill()
        worker.join(30)
        accepted += answers.count(200)
    server = Server(folder).start()
    records = server.request("GET", "/api/lesson")[1]["records"]
    server.stop()
    assert len(records) in (accepted, accepted + 1) and len(records) >= 3
    episodes = load_dataset(folder)  # every record whole
    assert [ep.id for ep in episodes] == [r["id"] for r in records]
    assert lesson_files(folder) == named_files(folder)
    assert not list(folder.glob(".*.part")) and not list(folder.glob("*/.*.part"))


def test_reopening_removes_files_no_record_names(tmp_path):
    from gavagai.studio.lesson import Lesson

    lesson = Lesson(tmp_path / "lesson")
    ep = Episode(
        "", "demo", "a", np.zeros(2), np.array([0.0, -1.4]), np.zeros(2205, np.float32), 22050
    )
    ep.path_t, ep.path_xy = np.array([0.0, 0.5]), np.array([[0.0, -1.4], [0.1, -1.4]])
    lesson.add(ep, {})
    # what a server killed between a record's files and the manifest leaves
    (tmp_path / "lesson" / "audio" / "d001.wav").write_bytes(b"RIFF")
    (tmp_path / "lesson" / "paths" / ".d001.npz.x1.part").write_bytes(b"half")
    again = Lesson(tmp_path / "lesson")
    assert [r["id"] for r in again.records] == ["d000"]
    assert lesson_files(tmp_path / "lesson") == {"audio/d000.wav", "paths/d000.npz"}
    assert again.delete("d000")["id"] == "d000"
    assert lesson_files(tmp_path / "lesson") == set() and Lesson(tmp_path / "lesson").records == []


# --------------------------------------------------------------------------- the command
@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--host", "not an address"], "--host: 'not an address' is not an IP address"),
        (["--port", "70000"], "--port: 70000 is not a TCP port"),
        (["--data", "README.md"], "not a folder"),
        (["--data", "docs"], "holds files but no manifest.json"),
        (["--port", "PORT_IN_USE"], "cannot listen on 127.0.0.1:"),
    ],
)
def test_bad_flags_are_one_line_and_exit_2(flags, words):
    import socket

    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    flags = [str(busy.getsockname()[1]) if f == "PORT_IN_USE" else f for f in flags]
    proc = subprocess.run(
        [sys.executable, "-m", "gavagai.cli", "studio", *flags],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    busy.close()
    assert proc.returncode == 2 and words in proc.stderr and len(proc.stderr.splitlines()) == 1


def test_a_lasa_gesture_and_a_typed_word_are_stored_as_the_learner_reads_them(tmp_path):
    from gavagai.studio.app import Studio

    studio = Studio(tmp_path / "lesson")
    t, xy = circle_path(START, OBJECT, laps=0.5)
    body = path_body(
        t,
        xy,
        speech={"kind": "word", "text": "flower", "voice": "en+f2"},
        gesture={"kind": "lasa", "shape": "Sshape"},
    )
    answer = studio.add_demo(body)
    assert answer["record"]["task"] == "flower" and answer["tracking"]["tracking_max"] < 0.01
    again = studio.add_demo(body)["record"]["id"]  # the same request, the same episode
    a, b = load_dataset(tmp_path / "lesson")
    assert a.gesture.shape[1] == 2 and len(a.gesture) > 10 and a.perceived.hand.shape[1] == 2
    assert np.array_equal(a.audio, b.audio) and np.array_equal(a.gesture, b.gesture)
    assert np.sqrt(np.mean(a.audio**2)) > 0.01  # the word, spoken
    studio.lesson.delete(again)
    assert [ep.id for ep in load_dataset(tmp_path / "lesson")] == ["d000"]


def test_the_rests_before_and_after_the_movement_are_left_out(tmp_path):
    """How long a teacher rests before moving or releasing is not demonstrated: a
    rest kept at the end of a square teaches "stop at this corner" (the flake of the
    browser test on a loaded machine, where the release comes late)."""
    from gavagai.errors import InputError
    from gavagai.studio.app import Studio

    studio = Studio(tmp_path / "lesson")
    t, xy = polygon_path(START, square_corners(), laps=1)
    plain = path_body(t, xy)
    p = plain["path"]
    before, after = np.arange(0, 0.5, 0.02), np.arange(0.02, 1.0, 0.02)  # as the page fills rests
    rested = {
        **plain,
        "path": {
            "t": [*before, *(np.array(p["t"]) + 0.5), *(p["t"][-1] + 0.5 + after)],
            "xy": [*[START] * len(before), *p["xy"], *[p["xy"][-1]] * len(after)],
        },
    }
    a, b = studio.add_demo(plain), studio.add_demo(rested)
    assert a["path"]["rest_s"] < 0.05 and b["path"]["rest_s"] == pytest.approx(1.5, abs=0.05)
    assert b["path"]["samples"] == a["path"]["samples"]
    with np.load(tmp_path / "lesson" / "paths" / "d000.npz") as za:
        with np.load(tmp_path / "lesson" / "paths" / "d001.npz") as zb:
            assert np.allclose(za["t"], zb["t"]) and np.allclose(za["xy"], zb["xy"])
            assert np.allclose(za["perceived_hand"], zb["perceived_hand"])
    # a press held for a second with a one-pixel wiggle is no demonstration
    hold = {"t": list(np.arange(0, 1.0, 0.01)), "xy": [[0.0, -1.4], [0.01, -1.4]] * 50}
    with pytest.raises(InputError, match="no movement"):
        studio.add_demo({**plain, "path": hold})
    assert len(studio.lesson.records) == 2


def _learned_studio(folder, plan):
    """A Studio with one demonstration per entry of ``plan`` ("circle" or "square",
    each with its word), learned in its job worker."""
    from gavagai.studio.app import Studio

    studio = Studio(folder)
    for k, task in enumerate(plan):
        start = [0.1 * k - 0.1, -1.4]
        if task == "circle":
            t, xy = circle_path(start, OBJECT, laps=1.0)
        else:
            t, xy = polygon_path(start, square_corners(), laps=1)
        word = {"kind": "word", "text": {"circle": "flower", "square": "point"}[task]}
        studio.add_demo(path_body(t, xy, start=start, speech=word, label=task))
    return studio, _wait(studio, studio.start_learn())


def _wait(studio, job: dict) -> dict:
    j = studio.jobs.get(job["job"])
    while j.state in ("queued", "running"):
        time.sleep(0.1)
    return j.view()


def test_learn_with_one_group_or_none_is_an_answer_not_a_crash(tmp_path, capfd):
    """Two circles and a square: one group (the learner's discriminant cannot select
    among one); a circle and a square: the default learner finds no group, the
    paper's one, and Test says which learner can be tested."""
    from gavagai.errors import InputError

    studio, job = _learned_studio(tmp_path / "one", ["circle", "circle", "square"])
    assert job["state"] == "done", job
    only = job["result"]["groups"]["default"][0]
    assert only["members"] == ["d000", "d001"] and only["trigger"]["only"]
    ctx = {"object": OBJECT, "start": START, "speech": {"kind": "word", "text": "point"}}
    test = _wait(studio, studio.start_test(ctx))
    assert test["state"] == "done" and test["result"]["group"] == 0, test
    video = studio.video_dir / "t000-default.mp4"
    assert video.is_file()
    # deleting the test removes its video: a later test reusing the id must not show it
    assert studio.delete("t000")["id"] == "t000" and not video.exists()
    studio.jobs.shutdown()

    studio, job = _learned_studio(tmp_path / "none", ["circle", "square"])
    assert job["state"] == "done" and job["result"]["groups"]["default"] == [], job
    with pytest.raises(InputError, match="the default learner found no group in this lesson"):
        studio.start_test(ctx)
    assert _wait(studio, studio.start_test({**ctx, "learner": "paper"}))["state"] == "done"
    assert "Traceback" not in capfd.readouterr().err  # facts about the lesson, not bugs
    studio.jobs.shutdown()


def test_a_demonstration_deleted_during_learn_makes_test_wait_for_learn(tmp_path):
    from gavagai.errors import InputError

    studio, _ = _learned_studio(tmp_path / "lesson", ["circle", "circle", "square"])
    job = studio.start_learn()
    while studio.jobs.get(job["job"]).progress == 0:  # until it has read the lesson
        time.sleep(0.01)
    studio.delete("d002")  # while it learns
    assert _wait(studio, job)["state"] == "done"
    with pytest.raises(InputError, match="the lesson changed since Learn: press Learn again"):
        studio.start_test({"object": OBJECT, "start": START})
    assert [r["id"] for r in studio.lesson.records] == ["d000", "d001"]  # no test stored
    studio.jobs.shutdown()


def test_a_blank_label_is_no_label(tmp_path):
    from gavagai.studio.app import Studio

    t, xy = circle_path(START, OBJECT, laps=0.5)
    rec = Studio(tmp_path / "lesson").add_demo(path_body(t, xy, label="   "))["record"]
    assert rec["task"] == "silent"  # the default, not an empty task name


def test_a_word_cut_off_at_either_end_is_told_apart_from_a_whole_one():
    from gavagai.studio.teach import cut_off
    from gavagai.teacher import speech

    sr = speech.SAMPLE_RATE
    word = speech.synthesize("flower")
    pause = np.zeros(int(0.3 * sr), np.float32)
    whole = np.concatenate([pause, word, pause])
    late = int(len(pause) + 0.15 * sr)  # Record pressed 0.15 s into the word
    assert cut_off(whole, sr) == []
    assert cut_off(0.01 * whole, sr) == []  # quietly said is still whole
    assert cut_off(whole[late:], sr) == ["start"]
    assert cut_off(whole[: len(pause) + len(word) // 2], sr) == ["end"]
    assert cut_off(word[len(word) // 4 : -len(word) // 4], sr) == ["start", "end"]
    assert cut_off(np.zeros(sr, np.float32), sr) == []  # silence: nothing cut


def test_a_test_says_which_part_of_its_context_chose_the_group(tmp_path):
    """Each channel of the test's context alone, the rest at the demonstrations' mean:
    the word chooses the taught word's group, whatever the full context chose."""
    studio, job = _learned_studio(tmp_path / "lesson", ["circle", "square"] * 3)
    assert job["state"] == "done", job
    groups = {g["members"][0]: g["group"] for g in job["result"]["groups"]["default"]}
    for word, first in (("flower", "d000"), ("point", "d001")):
        ctx = {"object": OBJECT, "start": START, "speech": {"kind": "word", "text": word}}
        test = _wait(studio, studio.start_test(ctx))
        assert test["state"] == "done", test
        chosen = test["result"]["channels"]
        assert set(chosen) == {"object", "start", "speech"}, chosen
        assert chosen["speech"] == groups[first] == test["result"]["group"], test["result"]
    studio.jobs.shutdown()


def test_a_second_server_on_a_served_lesson_is_refused(tmp_path):
    """Two servers on one folder would number their records alike and remove each
    other's files in flight as orphans: the second is refused in one line, exit 2,
    and the first goes on serving the lesson whole."""
    folder = tmp_path / "lesson"
    first = Server(folder).start()
    try:
        cmd = [sys.executable, "-m", "gavagai.cli", "studio", "--data", str(folder)]
        second = subprocess.run(
            [*cmd, "--port", "0"], cwd=ROOT, capture_output=True, text=True, timeout=60
        )
        assert second.returncode == 2, second
        assert second.stderr.count("\n") == 1 and "Traceback" not in second.stderr
        assert "is open in another gavagai studio" in second.stderr, second.stderr
        urllib.request.urlopen(first.url + "/api/config", timeout=10).close()  # still serving
    finally:
        first.stop()
    # Once the first has stopped, the folder opens again.
    from gavagai.studio.lesson import Lesson

    assert Lesson(folder).records == []


def test_a_closed_lesson_opens_in_another_process(tmp_path):
    """The lock lives as long as the lesson is open (a server's shutdown closes it),
    not as long as the process that once opened it."""
    from gavagai.studio.lesson import Lesson

    folder = tmp_path / "lesson"
    lesson = Lesson(folder)
    code = "import sys; from gavagai.studio.lesson import Lesson; Lesson(sys.argv[1])"

    def other():
        cmd = [sys.executable, "-c", code, str(folder)]
        return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=60)

    held = other()
    assert held.returncode != 0 and "is open in another gavagai studio" in held.stderr
    second = Lesson(folder)  # the same process may open it again
    lesson.close()
    lesson.close()  # twice is once
    assert "is open in another gavagai studio" in other().stderr  # the second still holds it
    second.close()
    assert other().returncode == 0
