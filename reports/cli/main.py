"""The ``denoc-bench`` command line.

Exit codes: 0 success, 1 a failed check or gate, 2 bad input or usage.  A user mistake (a bad
robot or scenario file, an unknown name) prints one clear line, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from rich.console import Console

from reports.cli.commands import COMMANDS
from reports.errors import UserError

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2

err_console = Console(stderr=True, highlight=False, soft_wrap=True)


#: the parser of each command, for its usage errors (``denoc-bench COMMAND: error: ...``)
_SUBPARSERS: dict[str, argparse.ArgumentParser] = {}

#: commands whose module is not ``<name>_cmd``
_MODULES = {"init-scenario": "init"}


def _load(name: str):
    module = f"reports.cli.commands.{_MODULES.get(name, name)}_cmd"
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name == module:
            return None
        raise


#: (module, class) of each user mistake besides UserError: a bad robot or scenario file, a
#: missing engine, a model an engine cannot take
_USER_ERRORS = (
    ("denoc.errors", "RobotFileError"),
    ("backends.registry", "BackendUnavailable"),
    ("backends.base", "UnsupportedModel"),
    ("scenarios.errors", "ScenarioError"),
)


def user_errors() -> tuple[type[BaseException], ...]:
    """The exception classes that are a user's mistake (exit 2, one line).  Read from the
    modules already imported: an exception of a module never imported cannot have been raised,
    and importing them here would cost a refusal numba's start-up (docs/reliability.md)."""
    found: list[type[BaseException]] = [UserError]
    for module, name in _USER_ERRORS:
        cls = getattr(sys.modules.get(module), name, None)
        if isinstance(cls, type):
            found.append(cls)
    return tuple(found)


def version() -> str:
    """``denoc-bench X.Y.Z``: the installed package's version (its metadata, from
    pyproject.toml), or ``unknown`` when the package is not installed."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return f"denoc-bench {dist_version('denoc-bench')}"
    except PackageNotFoundError:
        return "denoc-bench unknown (not installed: pip install -e .)"


def build_parser(only: str | None = None) -> tuple[argparse.ArgumentParser, dict]:
    """The parser; with ``only`` (a command name) just that command's module is imported, so
    that a command starts without importing the others' dependencies (init-scenario's pulls in
    the whole scenarios package and numba: ~1 s of a refusal's start-up)."""
    parser = argparse.ArgumentParser(
        prog="denoc-bench",
        description="Force-control simulation bench for serial robots: DeNOC dynamics "
        "cross-validated against Pinocchio, MuJoCo, PyBullet and Drake (Udai & Saha 2018).",
    )
    parser.add_argument("--version", action="version", version=version())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    mods = {}
    for name in COMMANDS if only is None else [only]:
        mod = _load(name)
        if mod is None:
            continue
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        mods[name] = mod
        _SUBPARSERS[name] = p
    return parser, mods


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else list(argv)
    first = words[0] if words else None
    if words == ["--version"]:  # as argparse's action does, without importing every command
        print(version())
        raise SystemExit(EXIT_OK)
    parser, mods = build_parser(first if first in COMMANDS else None)
    args, extra = parser.parse_known_args(argv)
    if extra:  # as parse_args does, but from the command's parser: `denoc-bench CMD: error:`
        (_SUBPARSERS.get(args.command) or parser).error(
            f"unrecognized arguments: {' '.join(extra)}"
        )
    if not args.command:
        parser.print_help()
        err_console.print(
            "denoc-bench: error: no command given (the commands are listed above)", markup=False
        )
        return EXIT_USAGE
    from reports.cli.signals import Terminated, terminate_like_interrupt

    terminate_like_interrupt()  # SIGTERM stops a command as Ctrl-C does (exit 143)
    try:
        try:
            return int(mods[args.command].run(args))
        except Exception as exc:
            if not isinstance(exc, user_errors()):
                raise
            err_console.print(f"denoc-bench {args.command}: error: {exc}", markup=False)
            return EXIT_USAGE
    except Terminated:
        err_console.print(
            f"denoc-bench {args.command}: terminated (SIGTERM); finished runs are kept",
            markup=False,
        )
        return 143
    except KeyboardInterrupt:
        err_console.print(f"denoc-bench {args.command}: interrupted", markup=False)
        return 130
    except OSError as exc:  # an output that failed mid-way (full disk, read-only directory)
        from reports.runs.outdir import os_error_line

        err_console.print(f"denoc-bench {args.command}: error: {os_error_line(exc)}", markup=False)
        return EXIT_FAIL
