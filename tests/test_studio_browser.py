"""The teaching studio end to end: a person's mouse in headless Chromium, a real server.

One lesson is taught once (module fixture) the way a person would: for each
demonstration the object and the hand start are dragged to a new place, the word
typed, and the hand drawn with the mouse in real time. Word "flower" -> a circle
round the object (object framing); word "point" -> a square at a fixed place
(robot framing); silence and a gesture drawn on the pad -> a triangle at another
fixed place. Learn must find the groups with the right framings; Test in new
contexts must reproduce each task, judged by the project's task-success metrics
(``gavagai.evaluation.metrics``), with the H.264 video playing in the page. The
lesson must survive a reload and a server restart, and ``gavagai run --dataset``
must learn from the folder; a reload during Learn and a server killed during Learn
must leave a page that says where things stand. Screenshots go to renders/studio/.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

from gavagai.evaluation import metrics
from gavagai.teacher.spec import Circle, Point, Square, Triangle
from tests.studio_support import (
    ROOT,
    Server,
    circle_path,
    drag_marker,
    draw_demo,
    draw_gesture,
    launch,
    open_page,
    polygon_path,
    set_word,
    shot,
    square_corners,
    state,
    triangle_corners,
)

pytestmark = pytest.mark.slow

SQUARE_AT, TRIANGLE_AT = (0.5, 0.0), (-1.3, 0.3)
RESPONSES = {
    "circle": Circle(center=Point("object"), radius=0.5, direction="ccw", laps=2),
    "square": Square(side=1.0, corner="center", at=Point("fixed", SQUARE_AT), direction="cw"),
    "triangle": Triangle(side=1.0, corner="center", at=Point("fixed", TRIANGLE_AT), direction="cw"),
}
TRUE_FRAMING = {"circle": "object", "square": "robot", "triangle": "robot"}


def z_gesture(rng) -> np.ndarray:
    """A "Z" on the pad (the third task's trigger), as a hand draws it: never twice alike."""
    corners = np.array([(-0.6, 0.6), (0.6, 0.6), (-0.6, -0.6), (0.6, -0.6)])
    corners = corners * rng.uniform(0.8, 1.1) + rng.normal(0, 0.04, corners.shape)
    return np.concatenate([np.linspace(a, b, 15) for a, b in itertools.pairwise(corners)])


def hand_path(task: str, start, obj) -> tuple[np.ndarray, np.ndarray]:
    if task == "circle":
        return circle_path(start, obj)
    corners = square_corners(SQUARE_AT) if task == "square" else triangle_corners(TRIANGLE_AT)
    return polygon_path(start, corners)


def arrangements(rng) -> list[tuple[np.ndarray, np.ndarray]]:
    """Three places of the object and the hand start, one per round of demonstrations.

    Every task is shown once in each (a counterbalanced lesson, as a study would
    plan it): then only the word or the gesture tells the tasks apart. With three
    demonstrations per task drawn at random places instead, some object or start
    coordinate often separates the tasks by chance, and the learner has every
    reason to trust it (measured: the wrong group for a test context).
    """
    return [
        (
            rng.uniform([-1.0, 1.0], [1.0, 2.0]).round(2),
            rng.uniform([-0.25, -1.5], [0.25, -1.25]).round(2),
        )
        for _ in range(3)
    ]


async def arrange(page, obj, start) -> None:
    await drag_marker(page, "object", obj)
    await drag_marker(page, "start", start)


#: How long the teacher's hand rests before releasing the button, as a person's does
#: (the page must leave it out: with 0.5 s of rest kept, the squares' reproduction
#: stops at their first corner).
REST_BEFORE_RELEASE_S = 0.6


async def demonstrate(page, task: str, word: str | None, obj, start, rng=None) -> str:
    await arrange(page, obj, start)
    await set_word(page, word)
    await page.fill("#label", task)
    if task == "triangle":
        await draw_gesture(page, z_gesture(rng))
    else:
        await page.check("#gesture-none")
    t, xy = hand_path(task, start, obj)
    return await draw_demo(page, t, xy, REST_BEFORE_RELEASE_S)


async def learn(page) -> dict:
    await page.click("#learn-button")
    await page.wait_for_function(
        "() => document.getElementById('learn-status').textContent === 'learned'"
        " || document.getElementById('status').className === 'error'",
        timeout=180_000,
    )
    assert await page.inner_text("#learn-status") == "learned", await page.inner_text("#status")
    return await state(page, "lesson.learned")


async def learn_through_a_reload(page) -> dict:
    """Press Learn and reload the page while it runs: the groups must come without
    pressing Learn again (the page follows the running job, or sees its result)."""
    await page.click("#learn-button")
    await page.wait_for_function(
        "() => document.getElementById('learn-status').textContent !== 'starting'"
    )
    await page.reload()
    await page.wait_for_selector("body[data-ready='1']")
    await page.wait_for_function(
        "() => document.getElementById('learn-state').textContent.startsWith('Learned from')"
        " || document.getElementById('status').className === 'error'",
        timeout=180_000,
    )
    assert (await page.inner_text("#learn-state")).startswith("Learned"), await page.inner_text(
        "#status"
    )
    return await state(page, "lesson.learned")


async def go(page) -> dict:
    """Press Go; return the test's result once its video plays in the page."""
    before = await state(page, "lastTest && window.studio.state.lastTest.test")
    await page.click("#go")
    await page.wait_for_function(
        "b => (window.studio.state.lastTest && window.studio.state.lastTest.test !== b)"
        " || document.getElementById('status').className === 'error'",
        arg=before,
        timeout=180_000,
    )
    result = await state(page, "lastTest")
    assert result and result["test"] != before, await page.inner_text("#status")
    await page.wait_for_function(
        "() => { const v = document.getElementById('test-video');"
        " return v.readyState >= 2 && v.currentTime > 0.5; }",
        timeout=30_000,
    )
    return result


def judge(task: str, obj, start, result: dict) -> dict:
    return metrics.reproduction_success(
        RESPONSES[task], np.asarray(start), np.asarray(obj), np.asarray(result["hand"]), task=task
    )


def group_tasks(learned: dict, records: list[dict], learner: str = "default") -> dict:
    """The default learner's groups as (framing, sorted true labels)."""
    label = {r["id"]: r["task"] for r in records}
    return {
        tuple(sorted(label[m] for m in g["members"])): g["framing"]
        for g in learned["groups"][learner]
        if g["group"] >= 0
    }


WORDS = {"circle": "flower", "square": "point", "triangle": None}


async def teach_two_words(page, other_tab, places, out: dict) -> None:
    """Three rounds of "flower" -> circle and "point" -> square; mid-lesson, a second
    tab must show the same lesson and a reload must lose nothing."""
    plan = [(task, place) for place in places for task in ("circle", "square")]
    for n, (task, (obj, start)) in enumerate(plan):
        msg = await demonstrate(page, task, WORDS[task], obj, start)
        assert msg.startswith("Stored"), msg
        if n == 2:
            await shot(page, "01_teaching")
            await other_tab.wait_for_function(
                "() => document.querySelectorAll('#demo-list li').length === 3"
            )
            out["other_tab"] = await other_tab.locator("#demo-list li").all_inner_texts()
            await other_tab.close()
            out["this_tab"] = await page.locator("#demo-list li").all_inner_texts()
            await page.reload()
            await page.wait_for_selector("body[data-ready='1']")
            out["after_reload"] = await page.locator("#demo-list li").count()
    out["learned2"] = await learn(page)
    out["records2"] = await state(page, "lesson.records")
    await shot(page, "02_groups")


async def run_two_tests(page, out: dict) -> None:
    out["tests2"] = []
    for task, obj, start in (
        ("circle", (0.4, 1.3), (0.1, -1.35)),
        ("square", (-0.5, 1.6), (-0.1, -1.4)),
    ):
        await arrange(page, obj, start)
        await set_word(page, WORDS[task])
        await page.check("#gesture-none")
        await page.fill("#label", task)
        out["tests2"].append((task, obj, start, await go(page)))
    await shot(page, "03_test_video")


async def teach_and_test_gesture(page, places, rng, out: dict) -> None:
    """The third task: silence and a "Z" drawn on the pad -> a triangle."""
    for obj, start in places:
        msg = await demonstrate(page, "triangle", None, obj, start, rng)
        assert msg.startswith("Stored"), msg
    await page.click("#go")  # the model no longer matches the lesson
    await page.wait_for_function("() => document.getElementById('status').className === 'error'")
    out["stale"] = await page.inner_text("#status")
    out["learned3"] = await learn_through_a_reload(page)
    out["records3"] = await state(page, "lesson.records")
    obj, start = (0.2, 1.6), (0.0, -1.3)
    await arrange(page, obj, start)
    await draw_gesture(page, z_gesture(rng))
    await page.fill("#label", "triangle")
    out["test3"] = ("triangle", obj, start, await go(page))
    await shot(page, "04_gesture_test")


async def teach(tmp_path) -> dict:
    """The whole lesson in one browser, then a server restart on the same folder."""
    from playwright.async_api import async_playwright

    rng = np.random.default_rng(12)
    places = arrangements(rng)
    out: dict = {"folder": tmp_path / "lesson"}
    server = Server(out["folder"]).start()
    async with async_playwright() as p:
        browser = await launch(p)
        page = await open_page(browser, server.url)
        await teach_two_words(page, await open_page(browser, server.url), places, out)
        await run_two_tests(page, out)
        await teach_and_test_gesture(page, places, rng, out)
        out["ids_before"] = [r["id"] for r in await state(page, "lesson.records")]
        server = await restart_during_learn(page, server, out)
        page = await open_page(browser, server.url)
        out["ids_after"] = [r["id"] for r in await state(page, "lesson.records")]
        out["list_after"] = await page.locator("#demo-list li").count()
        out["fresh_tab_after_restart"] = await page.inner_text("#learn-state")
        await shot(page, "05_after_restart")
        await browser.close()
    server.stop()
    return out


async def restart_during_learn(page, server: Server, out: dict) -> Server:
    """Press Learn, kill the server while it learns, start it again on the same port:
    the open page must say what happened and that Learn must run again."""
    await page.click("#learn-button")
    await asyncio.sleep(0.5)
    server.kill()
    await page.wait_for_function("() => document.getElementById('status').className === 'error'")
    out["killed_during_learn"] = await page.inner_text("#status")
    server = Server(out["folder"], port=server.port).start()
    await page.wait_for_function(
        "() => document.getElementById('learn-state').textContent.includes('restarted')",
        timeout=30_000,
    )
    out["open_tab_after_restart"] = await page.inner_text("#learn-state")
    out["open_tab_list"] = await page.locator("#demo-list li").count()
    return server


@pytest.fixture(scope="module")
def lesson(tmp_path_factory):
    return asyncio.run(teach(tmp_path_factory.mktemp("studio")))


def test_reload_mid_lesson_shows_every_demonstration(lesson):
    assert lesson["after_reload"] == 3


def test_a_second_tab_shows_the_same_lesson(lesson):
    assert lesson["other_tab"] == lesson["this_tab"] and len(lesson["this_tab"]) == 3


def test_learn_finds_the_two_mouse_taught_tasks_with_their_framings(lesson):
    groups = group_tasks(lesson["learned2"], lesson["records2"])
    assert groups == {("circle",) * 3: "object", ("square",) * 3: "robot"}
    for g in lesson["learned2"]["groups"]["default"]:
        assert g["trigger"]["channels"] == ["speech"], g  # the word, not where things were
    # the paper's learner ran beside it on the same demonstrations
    assert lesson["learned2"]["groups"]["paper"]


@pytest.mark.parametrize("k", [0, 1])
def test_test_contexts_reproduce_each_task(lesson, k):
    task, obj, start, result = lesson["tests2"][k]
    assert result["framing"] == TRUE_FRAMING[task]
    verdict = judge(task, obj, start, result)
    assert verdict["success"], verdict
    assert result["video"].endswith(".mp4") and result["failure"] is None


def test_a_test_before_learning_the_new_demonstrations_is_refused(lesson):
    assert "the lesson changed since Learn: press Learn again" in lesson["stale"]


def test_a_drawn_gesture_triggers_a_third_task(lesson):
    groups = group_tasks(lesson["learned3"], lesson["records3"])
    assert groups == {
        ("circle",) * 3: "object",
        ("square",) * 3: "robot",
        ("triangle",) * 3: "robot",
    }
    task, obj, start, result = lesson["test3"]
    triangle = [g for g in lesson["learned3"]["groups"]["default"] if g["group"] == result["group"]]
    labels = {r["id"]: r["task"] for r in lesson["records3"]}
    assert {labels[m] for m in triangle[0]["members"]} == {"triangle"}
    # the gesture alone calls for it (and so does the silence, the other part of its context)
    assert "gesture" in triangle[0]["trigger"]["channels"]
    assert triangle[0]["trigger"]["scores"]["gesture"] == 1.0
    verdict = judge(task, obj, start, result)
    assert verdict["success"], verdict


def test_server_restart_keeps_every_demonstration(lesson):
    assert lesson["ids_after"] == lesson["ids_before"]
    assert lesson["list_after"] == 9


def test_a_restart_during_learn_says_learn_must_run_again(lesson):
    assert (
        "Learn failed: the server stopped or restarted while it ran"
        in lesson["killed_during_learn"]
    )
    # the open tab: the demonstrations as they were, the model gone, and it says so
    assert lesson["open_tab_list"] == 9
    assert "The server restarted" in lesson["open_tab_after_restart"]
    assert "Press Learn again" in lesson["open_tab_after_restart"]
    # a tab opened afterwards cannot know of the restart: it says where the model lives
    assert "Nothing learned in this server run: press Learn" in lesson["fresh_tab_after_restart"]


SPEC = """
name = "studio_lesson"
framings = ["robot", "object", "start"]
[[tasks]]
name = "circle"
speech = "flower"
response = { kind = "circle", center = "object", radius = 0.5, direction = "ccw", laps = 2 }
framing = "object"
[[tasks]]
name = "square"
speech = "point"
response = { kind = "square", side = 1.0, corner = "center", at = [0.5, 0.0], direction = "cw" }
framing = "robot"
[[tasks]]
name = "triangle"
gesture = "Zshape"
object = { x = [-1.0, 1.0], y = [1.0, 2.0] }
start = { x = [-0.25, 0.25], y = [-1.5, -1.25] }
response = { kind = "triangle", side = 1.0, corner = "center", at = [-1.3, 0.3], direction = "cw" }
framing = "robot"
"""


def test_gavagai_run_learns_offline_from_the_lesson_folder(lesson, tmp_path):
    spec = tmp_path / "lesson.toml"
    spec.write_text(SPEC)
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "gavagai.cli", "run", spec, "--dataset", lesson["folder"]]
    proc = subprocess.run(
        [str(c) for c in [*cmd, "--out", out, "--no-video", "--learner", "default"]],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads((out / "report.json").read_text())
    sec = report["learners"]["default"]
    assert sec["grouping"]["ari"] == pytest.approx(1.0)
    assert sec["framing_accuracy"] == 1.0
