"""Limits on user files, and the one way a user file is read (size, encoding, TOML depth).

A robot or scenario file is input from anyone: it is refused *before* it is parsed when it is
larger than a limit, and each limit names itself and the environment variable that raises it
(docs/reliability.md):

=========================  =========  ======================================================
environment variable       default    what it bounds
=========================  =========  ======================================================
``DENOC_MAX_TOML_BYTES``   256 KiB    size of a robot or scenario TOML file (parse: ~1 s)
``DENOC_MAX_URDF_BYTES``   32 MiB     size of a URDF file
``DENOC_MAX_JOINTS``       1000       joints (URDF: ``<joint>`` elements; TOML: ``[[joints]]``)
=========================  =========  ======================================================

Physical magnitudes are bounded too (:data:`MAX_MASS` ...): beyond them double precision
cannot form a mass matrix (1e308 kg overflows to inf in M), so they are refused at load.

Every refusal is a :class:`~denoc.errors.RobotFileError`-like error built by the caller's
``error(field, problem)`` factory, so that scenario files raise ScenarioError.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: (environment variable, default) of each limit
TOML_BYTES = ("DENOC_MAX_TOML_BYTES", 256 << 10)
URDF_BYTES = ("DENOC_MAX_URDF_BYTES", 32 << 20)
JOINTS = ("DENOC_MAX_JOINTS", 1000)

#: physical bounds of robot data (kg, m, kg m^2, m/s^2); a value beyond them is refused
MAX_MASS = 1e9
MIN_MASS = 1e-12
MAX_LENGTH = 1e6
MAX_INERTIA = 1e12
MAX_GRAVITY = 1e6

#: characters of a value quoted in an error message
EXCERPT_CHARS = 60

ErrorFactory = Callable[[str, str], Exception]


def limit(spec: tuple[str, int]) -> int:
    """The limit's value: its environment variable when set to a positive integer, else the
    default (a malformed variable is ignored rather than trusted)."""
    var, default = spec
    raw = os.environ.get(var, "").strip()
    try:
        v = int(float(raw)) if raw else default
    except ValueError:
        return default
    return v if v > 0 else default


def too_many(spec: tuple[str, int], n: int, what: str) -> str | None:
    """The refusal message when ``n`` exceeds the limit, else None."""
    cap = limit(spec)
    if n <= cap:
        return None
    return (
        f"{n} {what}, more than the limit of {cap} "
        f"(raise it with the environment variable {spec[0]}={n})"
    )


def too_much(spec: tuple[str, int], n: float, what: str) -> str | None:
    """:func:`too_many` for a count computed from user numbers (``n`` may be a float, even inf
    or 1e300): the refusal message when ``n`` exceeds the limit, else None.  The count is
    written compactly, so a message stays one short line."""
    cap = limit(spec)
    if n <= cap:  # nan is refused by the caller's finiteness check, not here
        return None
    shown = f"{n:.3g}" if n >= 1e15 else f"{math.ceil(n)}"
    raise_to = f"={math.ceil(n)}" if n < 1e15 else " to a larger value"
    return (
        f"{shown} {what}, more than the limit of {cap} "
        f"(raise it with the environment variable {spec[0]}{raise_to})"
    )


def excerpt(value: Any, n: int = EXCERPT_CHARS) -> str:
    """``repr(value)`` cut to about ``n`` characters: an error quotes a short excerpt of a
    value, never a whole 5 MB array."""
    if isinstance(value, list) and len(value) > 8:
        text = repr(value[:4])[:-1] + f", ... ({len(value)} entries)]"
    else:
        text = repr(value)
    if len(text) > n:
        text = text[: n - 12] + f"... ({len(text)} chars)"
    return text


def read_user_text(path: str | Path, spec: tuple[str, int], kind: str, error: ErrorFactory) -> str:
    """The text of a user file, refusing (``error(field, problem)``) a file that cannot be
    read, is larger than the limit ``spec`` (checked on the size before reading) or is not
    UTF-8 (``kind`` names what the file must be, e.g. "UTF-8 TOML")."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if not p.is_file():
            raise IsADirectoryError(21, "not a regular file")
    except OSError as exc:
        raise error("file", f"cannot read: {exc.strerror or exc}") from None
    cap = limit(spec)
    if size > cap:
        raise error(
            "file",
            f"{size} bytes, more than the limit of {cap} bytes for a {kind} file "
            f"(raise it with the environment variable {spec[0]}={size})",
        )
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise error("file", f"cannot read: {exc.strerror or exc}") from None
    if len(data) > cap:  # it grew between stat and read
        raise error("file", f"more than the limit of {cap} bytes (environment variable {spec[0]})")
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise error("file", f"is UTF-16 encoded; a {kind} file must be UTF-8")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            "file",
            f"not UTF-8 (byte {data[exc.start]:#04x} at offset {exc.start}); a {kind} file "
            "must be UTF-8 text",
        ) from None
    if "\x00" in text:
        raise error("file", f"holds NUL bytes (a binary file?); a {kind} file must be UTF-8 text")
    return text.removeprefix("\ufeff")


def parse_toml(text: str, error: ErrorFactory) -> dict[str, Any]:
    """``tomllib.loads(text)``, refusing malformed TOML and nesting too deep for the parser
    (tomllib recurses once per level: a 1e5-deep array exhausts the stack)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error("TOML", f"malformed: {exc}") from None
    except RecursionError:
        raise error("TOML", "nested too deeply (arrays or tables inside each other)") from None


def load_toml_file(path: str | Path, error: ErrorFactory) -> dict[str, Any]:
    """A user TOML file, size-limited (``DENOC_MAX_TOML_BYTES``), UTF-8, parsed."""
    return parse_toml(read_user_text(path, TOML_BYTES, "UTF-8 TOML", error), error)
