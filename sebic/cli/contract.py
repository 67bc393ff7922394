"""The command line's contract: exit codes, one ``error:`` line per bad input, outputs checked first."""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import typer
from typer.core import TyperGroup

from sebic.outputs import OutputError


class InputError(Exception):
    """Bad input or environment: the command exits 2 with ``error: <message>`` (one line)."""


#: What input handling raises on a bad file or value (JSONDecodeError and UnicodeDecodeError are ValueErrors).


INPUT_ERRORS: tuple[type[BaseException], ...] = (ValueError, OSError, KeyError, TypeError, EOFError)


def one_line(text: object) -> str:
    return " ".join(str(text).split())


def describe_error(exc: BaseException) -> str:
    """What is wrong, in words, for the common exceptions of reading a file."""
    if isinstance(exc, UnicodeDecodeError):
        return f"not a text file (a byte that is not UTF-8 at position {exc.start})"
    if isinstance(exc, json.JSONDecodeError):
        return f"not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
    if isinstance(exc, KeyError):
        return f"missing field {exc.args[0]!r}" if exc.args else "missing field"
    if isinstance(exc, EOFError):
        return f"truncated or empty file ({one_line(exc) or 'unexpected end of file'})"
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror + (f" ({exc.filename})" if exc.filename else "")
    return one_line(exc) or type(exc).__name__


@contextlib.contextmanager
def reading(name: object = None, kinds: tuple[type[BaseException], ...] = INPUT_ERRORS) -> Iterator[None]:
    """Input handling: an exception of ``kinds`` becomes an :class:`InputError` ``name: reason``
    (``name``, the file or option, is left out when the reason already names it)."""
    try:
        yield
    except InputError:
        raise
    except kinds as exc:
        reason = describe_error(exc)
        if name is not None and str(name) not in reason:
            reason = f"{name}: {reason}"
        raise InputError(reason) from None


@contextlib.contextmanager
def writing(out: Path, option: str = "--out") -> Iterator[None]:
    """Writing the outputs: an ``OSError`` (disk full, permissions) becomes an exit-2 error naming ``out``."""
    try:
        yield
    except OSError as exc:
        raise InputError(f"{option} {out}: cannot write: {describe_error(exc)}") from None


def readable_file(path: Path, what: str, *, missing_ok: bool = False) -> Path:
    """``path`` if it is a readable file; :class:`InputError` naming ``what`` and ``path`` otherwise."""
    if not path.exists():
        if missing_ok:
            return path
        raise InputError(f"{what} {path}: no such file")
    if path.is_dir():
        raise InputError(f"{what} {path}: is a directory, not a file")
    if not os.access(path, os.R_OK):
        raise InputError(f"{what} {path}: is not readable")
    return path


def positive_option(option: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be a positive number, got {value}")
    return value


def non_negative_option(option: str, value: float) -> float:
    if not (math.isfinite(value) and value >= 0):
        raise InputError(f"{option} must be a non-negative number, got {value}")
    return value


def _terminated(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def command_contract(command: Callable[..., Any]) -> Callable[..., Any]:
    """Run a command under the exit-code contract: :class:`InputError` and
    :class:`~sebic.outputs.OutputError` -> one ``error:`` line and exit 2; Ctrl-C or SIGTERM (``kill``)
    -> exit 130. SIGTERM is handled as Ctrl-C so that a command's parallel workers (joblib's processes)
    are shut down with it instead of running on, orphaned, into its output folders."""

    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, _terminated) if main else None
        try:
            return command(*args, **kwargs)
        except (InputError, OutputError) as exc:
            typer.echo(f"error: {one_line(exc)}", err=True)
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            typer.echo("error: interrupted; the outputs are left as they were before this run", err=True)
            raise typer.Exit(130) from None
        finally:
            if main:
                signal.signal(signal.SIGTERM, previous)

    return run


class Group(TyperGroup):
    """The command group: click's own usage errors (an unknown option, a value of the wrong type)
    follow the contract too: one ``error:`` line, exit 2."""

    def main(
        self,
        args: Any = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except typer.TyperException as exc:  # click's usage errors (typer vendors click)
            if type(exc).__name__ == "NoArgsIsHelpError":  # bare `sebic`: typer has printed the help
                sys.exit(exc.exit_code)
            typer.echo(f"error: {one_line(exc.format_message())}", err=True)
            sys.exit(getattr(exc, "exit_code", 2))
        except typer.Abort:
            typer.echo("error: aborted (end of input)", err=True)
            sys.exit(2)
        sys.exit(code if isinstance(code, int) else 0)


def check_jobs_option(jobs: int, scheduler: str | None = None) -> tuple[int, str | None]:
    """The one validation of ``--jobs`` / ``--scheduler`` (:func:`sebic.parallel.check_jobs`)."""
    from sebic.parallel import check_jobs

    with reading():
        return check_jobs(jobs, scheduler, owner="--jobs")


def load_profile(spec: str):  # -> sebic.profiles.Profile (imported when run: it loads CasADi)
    """The ``--profile`` option's profile; a bad name or file is an ``error:`` line naming it."""
    from sebic import profiles

    with reading("--profile"):
        return profiles.load(spec)


def study_gait(prof, gait_file: Path | None):  # (sebic.profiles.Profile, ...) -> sebic.optim.Gait
    """The gait a study runs around: the profile's baseline, or ``--gait``'s file (of that profile,
    re-simulating to its fixed point); exit 2 otherwise."""
    if gait_file is None:
        with reading("--profile"):
            return prof.baseline_gait()
    from sebic.optim import Gait, validate_gait

    with reading(f"--gait {gait_file}"):
        gait = Gait.load(readable_file(gait_file, "--gait"))
        prof.check(gait.profile, f"gait {gait_file}")
        validate_gait(gait)
    return gait


def refuse_shipped_policies(gait_file: Path | None, specs: list[str]) -> None:
    """``ValueError`` when ``--gait`` is given and ``specs`` name the shipped policies (``rl``, ``rl-push``):
    they were trained on the baseline's leg."""
    if gait_file is not None and {"rl", "rl-push"} & {s.strip().lower() for s in specs}:
        raise ValueError("the shipped policies were trained on the baseline's leg, not on the --gait's")


def read_gait(path: Path, option: str):  # -> sebic.optim.Gait (imported when run: it loads CasADi)
    """An ok :class:`sebic.optim.Gait` with a fixed point and an LQR gain from ``path``; exit 2 otherwise."""
    from sebic.optim import Gait

    what = f"{option} {path}"
    readable_file(path, option)
    with reading(what):
        data = json.loads(path.read_text())
        if not isinstance(data, dict):
            raise ValueError(f"not a gait file: the top level is a JSON {type(data).__name__}, not an object")
        gait = Gait.load(path)
        if not gait.ok:
            raise ValueError(f"the gait is not ok ({gait.message})")
        for name, shape in (("impact_state", (6,)), ("theta", (6,)), ("lqr_gain", (6, 6))):
            value = getattr(gait, name)
            if value is None or value.shape != shape:
                raise ValueError(f"{name!r} must be an array of shape {shape}, got {value!r}")
    return gait
