"""The studio's microphone path: words recorded in the page, not typed.

Chromium's fake capture device plays a WAV that eSpeak NG spoke
(``--use-fake-device-for-media-stream --use-file-for-fake-audio-capture``), so the
page's real recording code runs: getUserMedia, the audio graph, the WAV encoder,
the upload; the server resamples it to the learner's rate. One browser per word
(the fake device plays one file), all on one server and one lesson: the lesson
is the server's, whatever tab or browser shows it.
"""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
import soundfile as sf

from gavagai.teacher import speech
from tests.studio_support import Server, draw_demo, launch, open_page, shot, state
from tests.test_studio_browser import (
    TRUE_FRAMING,
    arrange,
    arrangements,
    go,
    group_tasks,
    hand_path,
    judge,
    learn,
)

pytestmark = pytest.mark.slow

WORDS = {"circle": "flower", "square": "point"}


def spoken_wav(folder, word: str, rng: np.random.Generator):
    """What the fake microphone plays: a pause, the word as a person says it once, a
    longer pause. The file starts when the page opens the microphone and the
    recording when its audio graph runs; the lead pause covers the delay between
    them on a loaded machine. Each file is a new utterance (:class:`speech.Speaker`'s
    variation in rate, pitch and loudness), as a teacher never says a word twice
    alike: with one file per word the recordings differed only by the fake device's
    phase, the learner's speech width came from those near-copies (0.17 DTW units
    against 78 between the words, in a local run) and a test recording 4 units
    from its word lay 25 widths from every prototype, where the kernel features
    vanish and the object and hand columns choose: the likely cause of the circle
    selecting the square's group in CI (stop 25)."""
    sr = speech.SAMPLE_RATE
    wave = speech.Speaker().say(word, rng=rng)
    pad = np.zeros(int(0.2 * sr), np.float32)
    wav = np.concatenate([pad, pad, pad, wave, *[pad] * 6])
    path = folder / f"{word}-{len(list(folder.glob(f'{word}-*.wav')))}.wav"
    sf.write(path, np.round(wav * 32767).astype(np.int16), sr, subtype="PCM_16")
    return path


async def record_once(page) -> dict:
    """Press Record, let the word be said, press Stop; the upload's answer."""
    await page.check("#speech-recording")
    await page.evaluate("() => { document.getElementById('record-status').textContent = ''; }")
    await page.click("#record")
    await page.wait_for_function(
        "() => document.getElementById('record-status').textContent === 'recording...'"
    )
    await asyncio.sleep(1.6)
    await page.click("#record")
    await page.wait_for_function(
        "() => document.getElementById('record-status').textContent.startsWith('recorded')"
        " || document.getElementById('status').className === 'error'",
        timeout=30_000,
    )
    return await state(page, "recording")


async def record(page, tries: int = 3) -> dict:
    """Record until the word is whole, as a teacher the page warns would. Once in
    a full CI run the circle selected the square's group; the likely cause is a
    late start of the page's audio graph under load: a "flower" recorded from
    0.35 s into the fake file's word lies nearer "point". The page now says when
    a word is cut off, and the warning is what this checks."""
    for _ in range(tries):
        rec = await record_once(page)
        if not rec["cut_off"]:
            return rec
        assert "cut off" in await page.inner_text("#status")
    raise AssertionError(f"the word was cut off {tries} times: {rec}")


async def teach_words(p, server, tmp_path, out: dict) -> None:
    """Each word three times, each time in a browser of its own (the fake device
    plays one file). Three recordings in one browser caught the looping file at
    the same phase and came out identical, which no speaker does: the learner's
    speech width, measured among them, then collapsed, and a later recording of
    the same word in another browser looked like neither word (the test's
    circle selected the square's group, once in eight runs). The fake device's
    phase still repeated across browsers, which is why each file is now a new
    utterance (:func:`spoken_wav`)."""
    places = arrangements(np.random.default_rng(5))
    voice = np.random.default_rng(6)
    for task, word in WORDS.items():
        for i, (obj, start) in enumerate(places):
            browser = await launch(p, spoken_wav(tmp_path, word, voice))
            page = await open_page(browser, server.url)
            await arrange(page, obj, start)
            out["recordings"].append(await record(page))
            await page.fill("#label", task)
            t, xy = hand_path(task, start, obj)
            msg = await draw_demo(page, t, xy)
            assert msg.startswith("Stored"), msg
            if task == "square" and i == len(places) - 1:
                out["learned"] = await learn(page)
                out["records"] = await state(page, "lesson.records")
                await shot(page, "06_microphone_groups")
            await browser.close()


async def say_and_test(p, server, tmp_path, out: dict) -> None:
    voice = np.random.default_rng(7)
    for task, obj, start in (
        ("circle", (0.3, 1.4), (0.1, -1.35)),
        ("square", (-0.4, 1.7), (0.0, -1.4)),
    ):
        browser = await launch(p, spoken_wav(tmp_path, WORDS[task], voice))
        page = await open_page(browser, server.url)
        await arrange(page, obj, start)
        await record(page)
        await page.fill("#label", task)
        out["tests"].append((task, obj, start, await go(page)))
        out["said"].append(await page.inner_text("#test-status"))
        await shot(page, f"07_microphone_test_{task}")
        await browser.close()


async def teach(tmp_path) -> dict:
    from playwright.async_api import async_playwright

    out: dict = {"recordings": [], "tests": [], "said": []}
    server = Server(tmp_path / "lesson").start()
    async with async_playwright() as p:
        await teach_words(p, server, tmp_path, out)
        await say_and_test(p, server, tmp_path, out)
    server.stop()
    return out


@pytest.fixture(scope="module")
def lesson(tmp_path_factory):
    return asyncio.run(teach(tmp_path_factory.mktemp("microphone")))


def test_recordings_reach_the_server_as_wav_and_hold_the_word(lesson):
    for rec in lesson["recordings"]:
        assert rec["sample_rate"] >= 8000 and 1.5 <= rec["duration_s"] <= 2.1
        assert rec["cut_off"] == []
        assert rec["rms"] > 0.01  # the word, not silence


def test_recorded_words_group_and_trigger_the_tasks(lesson):
    groups = group_tasks(lesson["learned"], lesson["records"])
    assert groups == {("circle",) * 3: "object", ("square",) * 3: "robot"}
    for g in lesson["learned"]["groups"]["default"]:
        assert g["trigger"]["channels"] == ["speech"], g


@pytest.mark.parametrize("k", [0, 1])
def test_recorded_word_reproduces_its_task(lesson, k):
    task, obj, start, result = lesson["tests"][k]
    assert result["framing"] == TRUE_FRAMING[task]
    # the recorded word alone chooses the group, and the page says so
    assert result["channels"]["speech"] == result["group"], result["channels"]
    why = lesson["said"][k].split("chosen by ")[1].split(";")[0]
    assert "speech" in why, lesson["said"][k]
    verdict = judge(task, obj, start, result)
    assert verdict["success"], verdict
