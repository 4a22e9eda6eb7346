"""Errors for scenario files: each names the file, the field and the problem."""

from __future__ import annotations


class ScenarioError(ValueError):
    """A scenario is malformed.  ``str()`` reads ``SOURCE: FIELD: PROBLEM``.

    ``reports.cli`` catches it and exits with code 2.
    """

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.source}: {field}: {problem}")
