"""Errors for user input: each names the file, the field and the problem."""

from __future__ import annotations


class RobotFileError(ValueError):
    """A robot description is malformed.  ``str()`` reads ``FILE: FIELD: PROBLEM``."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.source}: {field}: {problem}")
