"""What the command-line scripts share: a bad input is one line on stderr (``error: ...``) and exit
code 2; a stop by signal exits with 128 + the signal's number (130 for Ctrl-C, 143 for SIGTERM);
files that a later run reads are written atomically. Light on imports, so ``--help`` is quick."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any


class RunError(Exception):
    """A bad input to a run: reported as one line, exit code 2, nothing overwritten."""


class StoppedError(Exception):
    """The run was stopped by a signal after saving what it had; ``signum`` says which."""

    def __init__(self, signum: int, message: str):
        super().__init__(message)
        self.signum = signum


class Parser(argparse.ArgumentParser):
    """argparse whose usage errors are ``RunError``s, reported like every other bad input."""

    def __init__(self, doc: str | None):
        super().__init__(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)

    def error(self, message: str):  # argparse's hook: usage + message + exit(2) otherwise
        raise RunError(message)

    def add_robot_argument(self) -> None:
        """``--robot``, one of ``envs.robots.ROBOTS`` (the env tree's default robot by default)."""
        from envs.robots import ROBOTS
        from train.stored import DEFAULT_ROBOT

        self.add_argument(
            "--robot",
            default=DEFAULT_ROBOT,
            choices=sorted(ROBOTS),
            help="the robot that holds the peg (the arm: the 7-DoF Panda model)",
        )

    def add_study_version_argument(self) -> None:
        """``--version``, the task version a study or a tuning runs on (v3's by default, the
        published study's; v4: the part with friction)."""
        from envs.tasks.peg_in_hole.config import VERSIONS
        from train.run_config import STUDY_VERSION

        self.add_argument(
            "--version",
            default=STUDY_VERSION,
            choices=tuple(VERSIONS),
            help=f"the task version (default {STUDY_VERSION}, the published study's; v4: the "
            "part with friction, docs/friction.md); a version's runs take its own stored "
            "tuning and best constant",
        )


def versioned_folder(folder: str, version: str) -> str:
    """A results folder of a version's study or tuning: ``folder`` for the study's first version,
    ``folder-<version>`` for another (their runs, reports and tables kept apart)."""
    from train.run_config import STUDY_VERSION

    return folder if version == STUDY_VERSION else f"{folder}-{version}"


def run_cli(body: Callable[[], int]) -> int:
    """Run a script's body: a ``RunError`` becomes ``error: ...`` on stderr and exit code 2, a
    ``StoppedError`` its message on stderr and 128 + the signal's number."""
    try:
        return body()
    except RunError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except StoppedError as stopped:
        print(str(stopped), file=sys.stderr)
        return signal_exit_code(stopped.signum)


def signal_exit_code(signum: int) -> int:
    """The shell's convention for a process ended by a signal: 130 for SIGINT, 143 for SIGTERM."""
    return 128 + int(signum)


def signal_name(signum: int) -> str:
    return signal.Signals(signum).name


def flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def positive(name: str, value: float) -> None:
    """``RunError`` naming the flag unless ``value`` is positive (NaN is not)."""
    if not value > 0:
        raise RunError(f"{flag(name)} must be positive, got {value}")


def positive_integers(args: Any, *names: str) -> None:
    """``RunError`` naming the first of the flags ``names`` of ``args`` that is below 1."""
    for name in names:
        value = getattr(args, name)
        if value < 1:
            raise RunError(f"{flag(name)} must be a positive integer, got {value}")


def parse_setting(text: str) -> tuple[str, bool | float | tuple[float, float]]:
    """``--set``'s ``name=value``, ``name=low,high`` or ``name=true|false``: a ``TaskConfig`` path
    (a field or ``strategy.<field>``) and its number, range or switch (``coulomb_stop=true``)."""
    name, _, value = text.partition("=")
    if name and value.lower() in ("true", "false"):
        return name, value.lower() == "true"
    try:
        numbers = tuple(float(v) for v in value.split(",")) if value else ()
    except ValueError:
        numbers = ()
    if not name or len(numbers) not in (1, 2):
        raise ValueError(
            f"--set must be name=value, name=low,high or name=true|false, got {text!r}"
        )
    return name, numbers[0] if len(numbers) == 1 else numbers


def checked_ppo(path: Path, settings: dict[str, Any]) -> dict[str, Any]:
    """A config's PPO settings, their values checked (``agents.ppo.ppo_settings``): a bad one is
    the config's error, naming the file and the setting."""
    from agents.ppo import ppo_settings

    try:
        ppo_settings(**settings)
    except ValueError as error:
        raise RunError(f"config {path}: {error}") from None
    return settings


def output_folder(text: str) -> Path:
    """The output folder of a script: ``RunError`` when it names a file or cannot be created."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise RunError(f"--out {path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RunError(f"cannot create the output folder --out {path}: {error}") from error
    return path


def refuse_another_version(out: Path, record: str, version: str) -> None:
    """Refuse a study's or a tuning's ``--out`` that holds ``record`` (its ``study.json`` or
    ``tuning.json``) of another task version, which the run would overwrite (a record without a
    version is v3's, written before they had one)."""
    path = out / record
    if not path.is_file():
        return
    recorded = read_json(path, record).get("settings", {}).get("version", "v3")
    if recorded != version:
        raise RunError(
            f"--out {out} holds a {recorded} {record}, which a --version {version} run would "
            "overwrite: give it another --out, or none for the version's own folder"
        )


def read_json(path: Path, what: str) -> Any:
    """A JSON file the run depends on; ``RunError`` naming ``what`` when missing or corrupt."""
    try:
        return json.loads(path.read_text())
    except FileNotFoundError as error:
        raise RunError(f"{what} not found: {path}") from error
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise RunError(f"corrupt {what} {path}: {error}") from error


def write_json_atomic(path: Path, payload: Any) -> None:
    """Write through a temporary file and rename: a reader (or a resumed run) sees the old file
    or the new one, never half of one, whatever signal arrives meanwhile."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(json.dumps(payload, indent=2))
    temporary.replace(path)


class StopRequest:
    """While installed (a context manager), the given signals do not kill the process: they are
    recorded, and the training loop polls :attr:`requested` and stops at its next env step, so
    the checkpoint and the results are saved from a consistent state and no file is left
    half-written. ``also`` is called from the handler (to pass the request on to workers)."""

    def __init__(
        self,
        signals: tuple[int, ...] = (signal.SIGTERM,),
        also: Callable[[], None] | None = None,
    ):
        self.signals, self.also = signals, also
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.signum = signum
        if self.also is not None:
            self.also()

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is not threading.main_thread():
            return self  # only the main thread may handle signals: they keep their defaults
        for signum in self.signals:
            self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc_info: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()
