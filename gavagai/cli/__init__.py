"""Command line: ``gavagai replay``, ``gavagai run``, ``gavagai sweep``.

Each command is a module of this package that registers its own parser with
:func:`command`. User errors (bad files, flags, specs, datasets, output folders)
print one line naming the file and the field and exit with status 2, before any
output is written; SIGINT and SIGTERM stop a command within moments, remove its
work folders, say so and exit 130 / 143; any other failure is a bug of ours and
shows its traceback (exit 1).
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from collections.abc import Callable

from gavagai.errors import InputError, OutOfReach, RenderingUnavailable

#: The command modules, in the order ``gavagai --help`` lists them.
COMMAND_MODULES = ("replay", "run", "sweep", "generate", "studio")

_Handler = Callable[[argparse.Namespace], int]


def command(sub, name: str, handler: _Handler, **kwargs) -> argparse.ArgumentParser:
    """Register the sub-command ``name`` (called by each command module's ``register``)."""
    p = sub.add_parser(name, **kwargs)
    p.set_defaults(handler=handler)
    return p


class _Parser(argparse.ArgumentParser):
    """argparse, with its refusals in one line like every other (exit 2): the usage
    it would print first points at ``--help`` instead. Sub-command parsers are of
    the same class."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gavagai", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(f"gavagai.cli.{name}").register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    from gavagai.io import Interrupted, install_interrupt_handlers, received_signal

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        install_interrupt_handlers()
        args = parser().parse_args(argv)
        return args.handler(args)
    except (InputError, OutOfReach) as exc:
        print(f"gavagai: error: {exc}", file=sys.stderr)
        return 2
    except RenderingUnavailable as exc:
        print(f"gavagai: error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else received_signal()
        signum = signum or signal.SIGINT
        name = signal.Signals(signum).name
        print(f"gavagai: interrupted ({name}); partial output removed", file=sys.stderr)
        return 128 + int(signum)
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
