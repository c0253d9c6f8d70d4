"""``gavagai studio``: the teaching studio, a local web page to teach the arm."""

from __future__ import annotations

import argparse
import ipaddress
import sys
from pathlib import Path

from gavagai.cli import command
from gavagai.errors import InputError

DEFAULT_DATA = Path("renders/lesson")


def register(sub) -> None:
    s = command(
        sub,
        "studio",
        cmd_studio,
        help="teach the arm in the browser (mouse demonstrations, words, gestures)",
        description="Serve the teaching studio: one lesson, kept in --data in the dataset "
        "format of docs/dataset.md (each demonstration written as it is accepted), so "
        "`gavagai run SPEC --dataset DIR` can learn from it later. docs/studio.md has "
        "the details.",
    )
    s.add_argument(
        "--data",
        type=Path,
        default=DEFAULT_DATA,
        help="the lesson folder, created if missing, reopened as it was (default %(default)s)",
    )
    s.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default %(default)s: this computer only)",
    )
    s.add_argument("--port", type=int, default=8000, help="TCP port (default %(default)s)")


def _check(args) -> None:
    try:
        ipaddress.ip_address(args.host)
    except ValueError:
        if args.host != "localhost":
            raise InputError(None, "--host", f"{args.host!r} is not an IP address") from None
    if not 0 <= args.port <= 65535:
        raise InputError(None, "--port", f"{args.port} is not a TCP port (0-65535)")
    import socket

    family = socket.AF_INET6 if ":" in args.host else socket.AF_INET
    with socket.socket(family) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn: TIME_WAIT is fine
        try:
            s.bind((args.host, args.port))
        except OSError as exc:
            raise InputError(
                None, "--port", f"cannot listen on {args.host}:{args.port} ({exc.strerror})"
            ) from None


def cmd_studio(args: argparse.Namespace) -> int:
    _check(args)
    import signal

    import uvicorn

    from gavagai.studio.app import make_app

    app = make_app(args.data)  # opening a damaged lesson is an InputError, before serving
    n = len(app.state.studio.lesson.records)
    print(f"gavagai studio: lesson {args.data} ({n} records)", file=sys.stderr)
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"gavagai studio: listening on {args.host}: other computers can reach it",
            file=sys.stderr,
        )
    # uvicorn handles SIGINT/SIGTERM itself (it finishes the requests in flight, then
    # re-raises the signal): nothing is left to clean up, since every accepted
    # demonstration is already on disk, so the re-raised signal is ignored.
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: None)
    config = uvicorn.Config(app, host=args.host, port=args.port, log_level="warning")
    print(f"gavagai studio: open http://{args.host}:{args.port}/", file=sys.stderr, flush=True)
    uvicorn.Server(config).run()
    print("gavagai studio: stopped; the lesson is saved", file=sys.stderr)
    return 0
