"""How a subcommand ends when something is wrong: one line on stderr and an exit status.

Every subcommand's ``run(args)`` is wrapped by :func:`guarded`. The rule the
user sees:

- exit status 2 (:data:`USAGE`): the command line names something that
  cannot be used as given: a bad option value, an input that does not exist
  or is a folder where a file is expected (or the reverse), an output folder
  that cannot be made or written, ``--resume`` where there is no sweep;
- exit status 1 (:data:`FAILURE`): the inputs are there but their content is
  not what was expected (an empty, truncated or foreign file), or the work
  itself failed;
- exit status 130 (:data:`INTERRUPTED`, the shell's 128 + SIGINT) after
  Ctrl-C, 143 (128 + SIGTERM) after ``kill``: what was finished is kept.

The message is ``resilient COMMAND: error: INPUT: what was expected``, one
line, never a traceback; warnings print as ``resilient COMMAND: warning: ...``.
An exception that none of the rules foresaw is a bug: it too ends in one
line, which says how to see the traceback (``RESILIENT_TRACEBACK=1``).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import signal
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import NoReturn

__all__ = [
    "wall_clock_limit",
    "USAGE",
    "FAILURE",
    "INTERRUPTED",
    "TERMINATED",
    "CommandError",
    "Terminated",
    "OneLineParser",
    "guarded",
    "say",
    "input_file",
    "input_folder",
    "output_folder",
    "os_error_text",
    "int_at_least",
]

USAGE, FAILURE, INTERRUPTED, TERMINATED = 2, 1, 128 + signal.SIGINT, 128 + signal.SIGTERM
#: Set to 1 to let unforeseen exceptions through with their traceback (for bug reports).
TRACEBACK_VARIABLE = "RESILIENT_TRACEBACK"


class CommandError(Exception):
    """A subcommand cannot go on; ``message`` is the one line the user reads, ``status`` the exit status.

    Parameters
    ----------
    message : str
        ``INPUT: what was expected`` (without the ``resilient COMMAND: error:`` prefix).
    status : int
        :data:`USAGE` (2) or :data:`FAILURE` (1).
    """

    def __init__(self, message: str, status: int = FAILURE) -> None:
        super().__init__(message)
        self.message = message
        self.status = status


class Terminated(KeyboardInterrupt):
    """SIGTERM turned into an exception, so a killed command stops like an interrupted one (work kept)."""


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (the usage is one ``--help`` away), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def wall_clock_limit(text: str) -> float:
    """The argparse type of ``--timeout``: a positive finite wall-clock limit (s)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a wall-clock limit in seconds, got {text!r}") from None
    if not (0.0 < value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive finite wall-clock limit in seconds, got {text}")
    return value


def say(command: str, message: str, status: int) -> int:
    """Print ``resilient COMMAND: error: MESSAGE`` on stderr (one line) and return ``status``."""
    text = " ".join(str(message).split())  # one line, whatever the message held
    print(f"resilient {command}: error: {text}", file=sys.stderr)
    return status


def os_error_text(exc: OSError) -> str:
    """``PATH: REASON`` for an OSError (its file named first), without errno numbers."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    if exc.filename is not None:
        return f"{exc.filename}: {reason}"
    return reason


def input_file(path: Path, what: str, *, option: str | None = None) -> Path:
    """Return ``path`` if it is a readable file, else raise :class:`CommandError` (usage) saying ``what`` was expected.

    Parameters
    ----------
    path : Path
        The argument as given.
    what : str
        What the argument should be, e.g. "a Python script (.py)".
    option : str, optional
        The option that gave it (``--video``), named in the message.
    """
    name = f"{option} {path}" if option else str(path)
    if not path.exists():
        raise CommandError(f"{name}: no such file; expected {what}", USAGE)
    if path.is_dir():
        raise CommandError(f"{name}: is a folder; expected {what}", USAGE)
    if not os.access(path, os.R_OK):
        raise CommandError(f"{name}: not readable (permission denied); expected {what}", USAGE)
    return path


def input_folder(path: Path, what: str) -> Path:
    """Return ``path`` if it is a folder, else raise :class:`CommandError` (usage) saying ``what`` was expected."""
    if not path.exists():
        raise CommandError(f"{path}: no such folder; expected {what}", USAGE)
    if not path.is_dir():
        raise CommandError(f"{path}: is a file; expected {what}", USAGE)
    return path


def output_folder(path: Path, option: str) -> Path:
    """Make ``path`` (with parents) and check it is writable; else raise :class:`CommandError` naming ``option``."""
    if path.exists() and not path.is_dir():
        raise CommandError(f"{option} {path}: is a file; expected a folder to write into", USAGE)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise CommandError(
            f"{option} {path}: cannot create this folder ({reason}); expected a writable folder", USAGE
        ) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise CommandError(f"{option} {path}: not writable (permission denied); expected a writable folder", USAGE)
    return path


@contextlib.contextmanager
def _one_line_warnings(command: str) -> Iterator[None]:
    """While inside, a Python warning prints as ``resilient COMMAND: warning: MESSAGE`` (no file, line or source)."""

    def one_line(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                 line: str | None = None) -> str:
        return f"resilient {command}: warning: {' '.join(str(message).split())}\n"

    previous = warnings.formatwarning
    warnings.formatwarning = one_line
    try:
        yield
    finally:
        warnings.formatwarning = previous


@contextlib.contextmanager
def _sigterm_as_exception() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`Terminated` in the main thread (``finally`` blocks and our message run)."""

    def handler(signum: int, frame: object) -> None:
        raise Terminated

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (a caller embedding us): leave SIGTERM alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def guarded(command: str) -> Callable[[Callable[[argparse.Namespace], int]], Callable[[argparse.Namespace], int]]:
    """Decorate a subcommand's ``run(args) -> int`` so that every error ends in one line and a status.

    :class:`CommandError` gives its own line and status; an :class:`OSError`
    (a disk full, a file vanished) names its file, status 1; Ctrl-C gives
    status 130 and SIGTERM 143 with "interrupted"; anything else is reported as
    an internal error in one line (``RESILIENT_TRACEBACK=1`` shows the traceback).
    """

    def wrap(func: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        @functools.wraps(func)
        def run(args: argparse.Namespace) -> int:
            try:
                with _sigterm_as_exception(), _one_line_warnings(command):
                    return int(func(args) or 0)
            except CommandError as exc:
                return say(command, exc.message, exc.status)
            except Terminated:
                return say(command, "terminated (SIGTERM); the work finished so far is kept", TERMINATED)
            except KeyboardInterrupt:
                return say(command, "interrupted (Ctrl-C); the work finished so far is kept", INTERRUPTED)
            except BrokenPipeError:
                raise  # main() ends those quietly, as a killed pipe would
            except OSError as exc:
                return say(command, os_error_text(exc), FAILURE)
            except Exception as exc:
                if os.environ.get(TRACEBACK_VARIABLE):
                    raise
                return say(
                    command,
                    f"internal error {type(exc).__name__}: {exc} (a bug: rerun with {TRACEBACK_VARIABLE}=1 "
                    "for the traceback and report it)",
                    FAILURE,
                )

        return run

    return wrap


def int_at_least(low: int, what: str) -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``low``; a bad value is a usage error naming ``what``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what} as an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected {what} >= {low}, got {value}")
        return value

    return parse
