"""Sweeps: many seeded runs (spec x seed x setting), serially or on Ray, resumable.

A sweep is a grid of *jobs*. Each job is one whole run (``gavagai run`` without
video), coarse as Ray's docs advise: its worker parses the spec from its text,
so a worker on another machine needs the package but not the files. The driver
writes each finished run's ``report.json`` atomically into its own folder, then
appends a line to ``sweep.jsonl``; a job is done when its folder holds a marked
report, so a sweep killed at any moment loses at most the runs in flight, and
the same command again skips what is done. Every job is seeded by its own seed
alone: results do not depend on the number of workers or on the order jobs end.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
import re
import tomllib
import traceback
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from gavagai.errors import InputError

#: ``--set`` keys: ``learner.PARAM`` (the spec's learner), ``learner.NAME.PARAM``
#: (a named learner), or ``spec.KEY[.SUB]`` (any spec key, checked by the loader).
SET_KEY = re.compile(r"(learner|spec)(\.[A-Za-z_][A-Za-z0-9_]*)+")


@dataclass(frozen=True)
class Job:
    """One run of a sweep: a spec (as text), a seed and a setting."""

    spec_path: str
    spec_text: str
    spec_name: str
    seed: int
    setting: tuple[tuple[str, object], ...] = ()

    @property
    def key(self) -> str:
        """The run's folder below the sweep folder: ``<spec>/<setting>/seed_<n>``."""
        return f"{self.spec_name}/{setting_id(self.setting)}/seed_{self.seed}"


@dataclass
class Outcome:
    job: Job
    report: dict | None = None
    error: str | None = None
    timing: dict = field(default_factory=dict)


# --------------------------------------------------------------------------- the grid
def parse_setting(text: str) -> tuple[str, list]:
    """``learner.max_gap=0.3,0.5`` -> ("learner.max_gap", [0.3, 0.5]); values as TOML."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not SET_KEY.fullmatch(key) or not values.strip():
        raise InputError(
            None, "--set", f"expected KEY=V1,V2 with KEY learner.X or spec.X: {text!r}"
        )
    return key, [_toml_value(v.strip()) for v in _split_values(values)]


def _split_values(text: str) -> list[str]:
    """``text`` split at its commas, except inside a value that begins as a TOML
    list, table or string (``spec.video={width=64,height=64}`` is one value; an
    apostrophe inside a bare word, as in ``l'eau,d'accord``, quotes nothing)."""
    parts, i, n = [], 0, len(text)
    while True:
        j = i
        while j < n and text[j].isspace():
            j += 1
        if j < n and text[j] in "[{\"'":
            j = _end_of_value(text, j)
        k = text.find(",", j)
        if k < 0:
            return [*parts, text[i:]]
        parts.append(text[i:k])
        i = k + 1


def _end_of_value(text: str, j: int) -> int:
    """Where the list, table or string that begins at ``text[j]`` ends (or the end)."""
    depth, quote = 0, None
    for m in range(j, len(text)):
        c = text[m]
        if quote:
            quote = None if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        if not quote and depth <= 0:
            return m + 1
    return len(text)


def _toml_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: a string


def setting_id(setting) -> str:
    """A plain folder name for a setting (``base`` for none), unique by a short hash."""
    if not setting:
        return "base"
    text = "+".join(f"{k}-{v}" for k, v in setting)
    plain = re.sub(r"[^A-Za-z0-9_.+-]", "_", text)[:80]
    digest = hashlib.sha256(json.dumps(setting).encode()).hexdigest()[:6]
    return f"{plain}+{digest}"


#: The most settings one sweep's ``--set`` grid may name: each is checked (a spec
#: and a learner built) before any run, and 90 000 took minutes to refuse nothing.
MAX_SETTINGS = 1000


def expand(spec_paths: list[Path], seeds: list[int], sets: list[str]) -> list[Job]:
    """Every (spec, setting, seed), each setting checked before any run starts.

    Refused: a key set twice (also as ``learner.X`` and ``learner.NAME.X``, or a spec
    key and one of its parts), a value given twice for one key, ``spec.seed`` (the
    seeds are ``--seeds``), more than :data:`MAX_SETTINGS` settings, and two specs
    whose runs would share a folder (one file named twice, or two specs of one name).
    """
    axes = [parse_setting(s) for s in sets]
    _check_axes(axes)
    keys = [k for k, _ in axes]
    grid = [
        tuple(zip(keys, vals, strict=True)) for vals in itertools.product(*(v for _, v in axes))
    ]
    jobs, seen = [], {}
    for path in spec_paths:
        text = _read_spec(path)
        for setting in grid:
            spec = job_spec(text, str(path), 0, setting)  # refuses bad spec keys and values
            for name, params in learner_params(spec, setting).items():
                check_learner_params(name, params, spec.framings)
            key = Job(str(path), text, spec.name, 0, setting).key
            if key in seen:
                raise InputError(
                    path,
                    None,
                    f"its spec is named {spec.name!r}, as {seen[key]}'s is: their runs would "
                    "share one folder (a file given twice, or a copied spec: rename one)",
                )
            seen[key] = path
            jobs += [Job(str(path), text, spec.name, s, setting) for s in seeds]
    return jobs


def _check_axes(axes: list[tuple[str, list]]) -> None:
    """The ``--set`` keys and values before the grid is built (see :func:`expand`)."""
    keys = [k for k, _ in axes]
    for i, key in enumerate(keys):
        for other in keys[:i]:
            if key == other or key.startswith(other + ".") or other.startswith(key + "."):
                raise InputError(None, "--set", f"{key}: set twice (also as {other})")
    for key, values in axes:
        if key == "spec.seed":
            raise InputError(None, "--set", "spec.seed: a sweep's seeds are --seeds")
        for j, v in enumerate(values):
            if any(_same(v, w) for w in values[:j]):
                raise InputError(None, "--set", f"{key}: the value {v!r} is given twice")
    n = math.prod(len(v) for _, v in axes)
    if n > MAX_SETTINGS:
        raise InputError(None, "--set", f"{n} settings: more than {MAX_SETTINGS}")


def _same(a, b) -> bool:
    """One value written twice (0.3 and 3e-1, 1 and 1.0: one run), but 1 is not true."""
    if isinstance(a, int | float) and isinstance(b, int | float) and bool not in (type(a), type(b)):
        return a == b
    return type(a) is type(b) and a == b


def _read_spec(path: Path) -> str:
    from gavagai.teacher.spec import spec_text

    try:
        return spec_text(Path(path).read_bytes())
    except FileNotFoundError:
        raise InputError(path, None, "no such spec file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"cannot read ({exc})") from None


def job_spec(text: str, source: str, seed: int, setting):
    """The spec of a job: its text with the ``spec.*`` settings, then the seed."""
    import dataclasses

    from gavagai.teacher.spec import parse_spec

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(source, None, f"not valid TOML ({exc})") from None
    for key, value in setting:
        if key.startswith("spec."):
            *parents, leaf = key.split(".")[1:]
            node = data
            for p in parents:
                node = node.setdefault(p, {})
                if not isinstance(node, dict):
                    raise InputError(None, "--set", f"{key}: {p} is not a table in the spec")
            node[leaf] = value
    try:
        spec = parse_spec(data, source)
    except InputError as exc:
        raise _blame_setting(exc, setting) from None
    return dataclasses.replace(spec, seed=seed)


def _blame_setting(exc: InputError, setting) -> InputError:
    """The loader's refusal of a field that a ``spec.*`` setting wrote names that
    setting, not the spec file (``--set spec.bogus=1`` is the user's, not the file's)."""
    field = exc.field or ""
    for key, _ in setting:
        path = key.removeprefix("spec.")
        if key.startswith("spec.") and (
            field == path or field.startswith((path + ".", path + "["))
        ):
            return InputError(None, "--set", f"spec.{field}: {exc.problem}")
    return exc


def learner_params(spec, setting) -> dict[str, dict]:
    """``learner.*`` settings per learner name (``learner.X`` is the spec's learner)."""
    out: dict[str, dict] = {}
    for key, value in setting:
        parts = key.split(".")
        if parts[0] != "learner":
            continue
        name, param = (spec.learner, parts[1]) if len(parts) == 2 else (parts[1], parts[2])
        if len(parts) > 3:
            raise InputError(None, "--set", f"{key}: expected learner.PARAM or learner.NAME.PARAM")
        if param in out.get(name, {}):
            raise InputError(
                None, "--set", f"{key}: set twice (learner.{param} is the {name} learner's)"
            )
        out.setdefault(name, {})[param] = value
    return out


def check_learner_params(name: str, params: dict, framings=("robot",)) -> None:
    """Refuse an unknown learner, a parameter it does not have, or a value its parts
    refuse (the learner is built once with them, before any run starts)."""
    from gavagai.learning.presets import LEARNERS, make_learner

    if name not in LEARNERS:
        raise InputError(None, "--set", f"learner.{name}: no such learner ({sorted(LEARNERS)})")
    known = LEARNERS[name].params()
    for p in params:
        if p not in known:
            raise InputError(
                None, "--set", f"learner.{name}.{p}: not a parameter of it ({sorted(known)})"
            )
    for p, value in params.items():
        want = _kind(known[p])
        if want is not None and _kind(value) != want:
            raise InputError(
                None,
                "--set",
                f"learner.{name}.{p}: expected {want} (its default is {known[p]!r}), got {value!r}",
            )
    try:
        make_learner(name, framings, 0, **params)
    except (TypeError, ValueError) as exc:
        raise InputError(None, "--set", f"learner.{name}: {exc}") from None


def _kind(value) -> str | None:
    """What a parameter's default says its values are (None: nothing to check)."""
    if isinstance(value, bool):
        return "true or false"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a word"
    return None


# --------------------------------------------------------------------------- one job
def execute(job: Job) -> Outcome:
    """Run one job in a temporary folder and return its report (never raises)."""
    import tempfile
    import time

    from gavagai.experiment import run_experiment

    t0 = time.perf_counter()
    try:
        spec = job_spec(job.spec_text, job.spec_path, job.seed, job.setting)
        params = learner_params(spec, job.setting)
        # No figures, so no drawing workers: one sweep job is one process.
        with tempfile.TemporaryDirectory(prefix="gavagai-sweep-") as tmp, _one_process():
            # Only the report is kept: no figures or videos (40 % of an exp2_beyond run).
            report = run_experiment(
                spec,
                Path(tmp) / "run",
                video=False,
                show_progress=False,
                learner_params=params,
                figures=False,
            )
        return Outcome(job, report=report, timing={"run_s": time.perf_counter() - t0})
    except Exception:  # a failed run is recorded, and the sweep goes on
        return Outcome(
            job, error=traceback.format_exc(), timing={"run_s": time.perf_counter() - t0}
        )


@contextlib.contextmanager
def _one_process():
    """``GAVAGAI_WORKERS=1`` for the block: a sweep job starts no worker pool (Ray
    runs one job per core already)."""
    old = os.environ.get("GAVAGAI_WORKERS")
    os.environ["GAVAGAI_WORKERS"] = "1"
    try:
        yield
    finally:
        if old is None:
            del os.environ["GAVAGAI_WORKERS"]
        else:
            os.environ["GAVAGAI_WORKERS"] = old


# --------------------------------------------------------------------------- executors
def run_serial(jobs: list[Job]) -> Iterator[Outcome]:
    """One process, one job after another (the reference the tests compare Ray with)."""
    for job in jobs:
        yield execute(job)


def connect_ray(address: str | None, workers: int | None) -> None:
    """Start a local Ray (no address) or join a cluster; refuse an unreachable one (exit 2)."""
    import ray

    if address is not None:
        check_address(address)
    kwargs = dict(include_dashboard=False, logging_level="ERROR", log_to_driver=False)
    try:
        if address is None:
            ray.init(num_cpus=workers, **kwargs)
        else:
            ray.init(address=address, **kwargs)
    except Exception as exc:  # ConnectionError, auth, client mode missing...
        raise InputError(None, "--address", f"cannot join Ray at {address!r}: {exc}") from None
    # Ray's core worker installs its own SIGTERM handler (it printed "*** SIGTERM
    # received ..." and no line of ours): ours again, so a sweep stops as a run does.
    from gavagai.io import install_interrupt_handlers

    install_interrupt_handlers()


def disconnect_ray() -> None:
    """Stop the local Ray (or leave the cluster) if this process joined one.

    ``ray.shutdown()`` resets SIGTERM to the default action below Python (sigaction
    reads SIG_DFL after it while ``signal.getsignal`` still names our handler), so a
    SIGTERM during the sweep's last writes killed it without a line (exit -15,
    ``tests/test_sweep.py``): the handlers in place before it are put back. A
    signal that arrives while ``ray.shutdown()`` itself runs (about a second) still
    ends the process with the default action: blocking it there would need every
    thread and process Ray started to block it too.
    """
    import signal
    import sys

    if "ray" in sys.modules and sys.modules["ray"].is_initialized():
        saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        sys.modules["ray"].shutdown()
        for s, handler in saved.items():
            signal.signal(s, handler)


def check_address(address: str) -> None:
    """Refuse at once a head that does not answer (Ray itself retries for minutes)."""
    import socket
    import tempfile

    if address == "auto":
        if not Path(tempfile.gettempdir(), "ray", "ray_current_cluster").is_file():
            raise InputError(None, "--address", "'auto': no Ray cluster runs on this machine")
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise InputError(None, "--address", f"expected HOST:PORT or auto, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as exc:
        raise InputError(None, "--address", f"no Ray head answers at {address} ({exc})") from None


def run_ray(jobs: list[Job], workers: int) -> Iterator[Outcome]:
    """At most ``workers`` jobs in flight on Ray; outcomes in the order they finish."""
    import ray

    remote = ray.remote(num_cpus=1, max_retries=0)(execute)
    pending = iter(jobs)
    inflight = [remote.remote(j) for j in itertools.islice(pending, workers)]
    while inflight:
        ready, inflight = ray.wait(inflight, num_returns=1)
        for ref in ready:
            yield ray.get(ref)
        inflight += [remote.remote(j) for j in itertools.islice(pending, len(ready))]
