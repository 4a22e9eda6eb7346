"""Errors for user input: each names the file, the field and the problem."""

from __future__ import annotations


class RobotFileError(ValueError):
    """A robot description is malformed.  ``str()`` reads ``FILE: FIELD: PROBLEM``.

    ``leaves``: for an ``ee_link`` error of a URDF, the tree's leaf links (else None), so that a
    caller can word its own hint (scenarios name their ``robot.ee_link`` key).
    """

    leaves: list[str] | None = None

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.source}: {field}: {problem}")
