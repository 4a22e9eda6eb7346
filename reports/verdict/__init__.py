"""Verdicts: the summary row of a run and its deviations from the reference, the agreement gate
and its tolerance profile, the paper's numbers.  Pure judging: imports neither the runners
(:mod:`reports.runs`), the pages nor the CLI."""
