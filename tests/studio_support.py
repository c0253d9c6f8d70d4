"""What the studio tests share: a real server process, a real browser, a teacher's hand.

The server is ``gavagai studio`` started as a subprocess (so it can be killed and
restarted on the same lesson folder); the browser is Debian's Chromium driven by
Playwright; the teacher's hand moves the real mouse along a path in real time
(about 80 Hz, faster than the page's 50 Hz floor), so the page's own pointer
recording, timestamps included, is what the server receives.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
SHOTS = ROOT / "renders" / "studio"
#: Teacher's hand speed (units/s): brisk, within the arm's 5 units/s.
SPEED = 2.0
MOVE_HZ = 100.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``gavagai studio --data folder`` in a subprocess, on a free port."""

    def __init__(self, folder: Path, port: int | None = None) -> None:
        """``port``: that of a server stopped before (a restart the open pages see)."""
        self.folder = Path(folder)
        self.port = port or free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen | None = None

    def start(self, timeout: float = 60.0) -> Server:
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        cmd = [sys.executable, "-m", "gavagai.cli", "studio", "--data", str(self.folder)]
        self.log = open(self.folder.parent / f"server-{self.port}.log", "ab")
        self.proc = subprocess.Popen(
            [*cmd, "--port", str(self.port)], env=env, stdout=self.log, stderr=self.log
        )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited {self.proc.returncode}: {self.read_log()}")
            with contextlib.suppress(OSError):
                urllib.request.urlopen(self.url + "/api/config", timeout=2).close()
                return self
            time.sleep(0.2)
        raise RuntimeError("server did not start: " + self.read_log())

    def read_log(self) -> str:
        return (self.folder.parent / f"server-{self.port}.log").read_text(errors="replace")

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait()
        self.log.close()

    def request(self, method: str, path: str, body=None, ctype="application/json"):
        """(status, parsed JSON) of one request; a refusal is returned, not raised."""
        data = body if isinstance(body, bytes) or body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method=method)
        if data is not None:
            req.add_header("Content-Type", ctype)
        try:
            with urllib.request.urlopen(req, timeout=120) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as e:
            text = e.read().decode(errors="replace")
            try:
                return e.code, json.loads(text)
            except json.JSONDecodeError:  # a route that does not exist: Starlette's text
                return e.code, {"error": text}


async def launch(playwright, wav: Path | None = None):
    """Headless Chromium; with ``wav``, a fake microphone that plays that file."""
    args = ["--no-sandbox", "--use-fake-ui-for-media-stream"]
    if wav is not None:
        args += ["--use-fake-device-for-media-stream", f"--use-file-for-fake-audio-capture={wav}"]
    return await playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=args)


async def open_page(browser, url: str):
    page = await browser.new_page(viewport={"width": 1180, "height": 1000})
    await page.goto(url)
    await page.wait_for_selector("body[data-ready='1']", timeout=30_000)
    return page


# --------------------------------------------------------------------------- paths
def _timed(points: np.ndarray, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Times for a polyline travelled at ``speed``."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)]) / speed, points


def circle_path(start, centre, radius=0.5, laps=2.0, speed=SPEED):
    """From the start to the circle, then ``laps`` laps counter-clockwise."""
    start, centre = np.asarray(start, float), np.asarray(centre, float)
    a0 = np.arctan2(*(start - centre)[::-1])
    a = a0 + np.linspace(0, 2 * np.pi * laps, int(100 * laps) + 1)
    ring = centre + radius * np.c_[np.cos(a), np.sin(a)]
    approach = np.linspace(start, ring[0], 20)
    return _timed(np.vstack([approach, ring[1:]]), speed)


def polygon_path(start, corners, laps=2, speed=SPEED):
    """From the start to the first corner, then ``laps`` times round the corners."""
    corners = np.asarray(corners, float)
    ring = [corners[i % len(corners)] for i in range(len(corners) * laps + 1)]
    pts = [np.asarray(start, float)]
    for b in ring:
        a = pts[-1]
        n = max(2, int(np.linalg.norm(b - a) / 0.02))
        pts += list(np.linspace(a, b, n)[1:])
    return _timed(np.array(pts), speed)


def square_corners(centre=(0.5, 0.0), side=1.0):
    """Clockwise from the bottom-left corner (the start is below the square)."""
    h = side / 2
    c = np.asarray(centre, float)
    return c + h * np.array([(-1, -1), (-1, 1), (1, 1), (1, -1)])


def triangle_corners(centre=(-1.2, 0.2), side=1.0):
    """Equilateral, apex away from the robot, clockwise from the bottom-right corner."""
    c = np.asarray(centre, float)
    r = side / np.sqrt(3)
    ang = np.deg2rad([-30, 210, 90])  # bottom-right, bottom-left, apex: decreasing angles
    return c + r * np.c_[np.cos(ang), np.sin(ang)]


# --------------------------------------------------------------------------- the teacher
async def state(page, expr: str):
    return await page.evaluate(f"window.studio.state.{expr}")


async def _to_page(page):
    """The paper -> page-pixel map of the workspace canvas (an affine map, axis by axis)."""
    (ox, oy), (ax, ay) = await page.evaluate(
        "() => [window.studio.pagePoint([0, 0]), window.studio.pagePoint([1, 1])]"
    )
    return lambda p: (ox + (ax - ox) * float(p[0]), oy + (ay - oy) * float(p[1]))


class Mouse:
    """The left mouse button and its moves, sent through the DevTools protocol with the
    time each move happened (``Input.dispatchMouseEvent``'s ``timestamp``).

    Playwright's own ``page.mouse`` takes the same road without a time stamp: the
    browser then stamps an event when it gets round to it, and on a loaded machine
    a stall of 100 ms bunches the moves after it into a burst that looks too fast
    for the arm. A person's mouse is stamped by the operating system, as here.
    """

    def __init__(self, cdp) -> None:
        self.cdp = cdp
        self.sent: list = []

    def _send(self, kind: str, x: float, y: float, buttons: int, stamp: float | None = None):
        params = {"type": kind, "x": x, "y": y, "button": "left", "buttons": buttons}
        params["timestamp"] = time.time() if stamp is None else stamp
        if kind != "mouseMoved":
            params["clickCount"] = 1
        return self.cdp.send("Input.dispatchMouseEvent", params)

    async def down(self, x: float, y: float) -> None:
        await self._send("mouseMoved", x, y, 0)
        await self._send("mousePressed", x, y, 1)

    def move(self, x: float, y: float, stamp: float) -> None:
        self.sent.append(asyncio.ensure_future(self._send("mouseMoved", x, y, 1, stamp)))

    async def up(self, x: float, y: float) -> None:
        await asyncio.gather(*self.sent)
        self.sent = []
        await self._send("mouseReleased", x, y, 0)


async def _move_along(page, to_page, t: np.ndarray, xy: np.ndarray, rest_s: float = 0.0) -> None:
    """Press at ``xy[0]``, move along ``xy`` in real time, rest ``rest_s``, release at
    ``xy[-1]``.

    A mouse samples itself: one move every 1 / MOVE_HZ s, stamped with its moment
    and placed where the hand is then. When this process is descheduled for a
    while (a loaded machine), the moves it missed are sent late with their own
    stamps, as an operating system delivers a mouse's queued samples. The release
    is stamped when it is sent: later than ``rest_s`` after the last move on a
    loaded machine, as a person's release comes when it comes.
    """
    mouse = Mouse(await page.context.new_cdp_session(page))
    await mouse.down(*to_page(xy[0]))
    t0, epoch = time.perf_counter(), time.time()
    ticks = np.arange(0, t[-1], 1 / MOVE_HZ)[1:]
    k = 0
    while k < len(ticks):
        await asyncio.sleep(max(0.0, t0 + ticks[k] - time.perf_counter()))
        while k < len(ticks) and ticks[k] <= time.perf_counter() - t0:
            p = (np.interp(ticks[k], t, xy[:, 0]), np.interp(ticks[k], t, xy[:, 1]))
            mouse.move(*to_page(p), epoch + ticks[k])
            k += 1
    mouse.move(*to_page(xy[-1]), epoch + t[-1])
    await asyncio.sleep(max(0.0, t0 + t[-1] + rest_s - time.perf_counter()))
    await mouse.up(*to_page(xy[-1]))
    await mouse.cdp.detach()


async def drag_marker(page, what: str, to) -> None:
    """Arrange mode: drag the object or the hand start to ``to`` (paper units)."""
    here = await state(page, what)
    if np.hypot(here[0] - to[0], here[1] - to[1]) < 0.005:
        return
    await page.check("#mode-arrange")
    to_page = await _to_page(page)
    await page.mouse.move(*to_page(here))
    await page.mouse.down()
    await page.mouse.move(*to_page(to), steps=10)
    await page.mouse.up()
    want = "window.studio.state.joints[3]" if what == "start" else f"window.studio.state.{what}"
    try:
        await page.wait_for_function(
            f"to => {{ const p = {want};"
            " return p && Math.hypot(p[0] - to[0], p[1] - to[1]) < 0.03; }",
            arg=[float(to[0]), float(to[1])],
            timeout=10_000,
        )
    except Exception as exc:
        got = await page.evaluate(
            f"[{want}, window.studio.state.start, window.studio.state.object]"
        )
        raise AssertionError(f"dragging the {what} to {to} left it at {got}") from exc


async def draw_demo(page, t: np.ndarray, xy: np.ndarray, rest_s: float = 0.0) -> str:
    """Demonstrate mode: press on the hand start, move the mouse along ``xy`` in real
    time, rest ``rest_s``, release; return the status line once the server has answered."""
    await page.check("#mode-demonstrate")
    before = await state(page, "lesson.records.length")
    await _move_along(page, await _to_page(page), t, xy, rest_s)
    await page.wait_for_function(
        "n => { const c = document.getElementById('status').className;"
        " return c === 'error' || window.studio.state.lesson.records.length > n; }",
        arg=before,
        timeout=60_000,
    )
    return await page.inner_text("#status")


async def draw_gesture(page, points: np.ndarray, seconds: float = 1.0) -> None:
    """The mouse along ``points`` (pad coordinates in [-1, 1], y up) on the gesture pad."""
    (ox, oy), (ax, ay) = await page.evaluate(
        "() => [window.studio.padPoint([0, 0]), window.studio.padPoint([1, 1])]"
    )

    def to_pad(p):
        return (ox + (ax - ox) * float(p[0]), oy + (ay - oy) * float(p[1]))

    t = np.linspace(0, seconds, len(points))
    await _move_along(page, to_pad, t, np.asarray(points, float))


async def set_word(page, text: str | None) -> None:
    if text is None:
        await page.check("#speech-none")
    else:
        await page.check("#speech-word")
        await page.fill("#word-text", text)


async def shot(page, name: str) -> Path:
    SHOTS.mkdir(parents=True, exist_ok=True)
    path = SHOTS / f"{name}.png"
    await page.screenshot(path=str(path), full_page=True)
    return path
