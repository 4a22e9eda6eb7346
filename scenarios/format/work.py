"""The work a scenario implies, bounded before a run allocates for it (docs/reliability.md).

A run holds one row per output sample (a trajectory of ``duration / output.dt + 1`` rows), one
segment end per control sample (``duration * control.rate_hz``) and takes one engine step per
``native.ENGINE.dt``: each count is computed from the scenario's numbers when the file (or a
``--set``) is loaded, and refused past its limit with one line naming the key and the
environment variable that raises the limit (the pattern of :mod:`denoc.limits`):

==============================  ==========  =================================================
environment variable            default     what it bounds
==============================  ==========  =================================================
``DENOC_MAX_OUTPUT_SAMPLES``    1000000     output samples of a run (``duration / output.dt``)
``DENOC_MAX_CONTROL_STEPS``     1000000     control samples (``duration * control.rate_hz``)
``DENOC_MAX_NATIVE_STEPS``      10000000    engine steps of a native run (``duration / dt``)
==============================  ==========  =================================================

A million output samples of the KUKA (50 columns) are 400 MB as floats; a million control
samples ~100 MB of segment ends; ten million engine steps take minutes, not memory.
"""

from __future__ import annotations

from denoc.limits import too_much
from scenarios.format._parse import Table

OUTPUT_SAMPLES = ("DENOC_MAX_OUTPUT_SAMPLES", 1_000_000)
CONTROL_STEPS = ("DENOC_MAX_CONTROL_STEPS", 1_000_000)
NATIVE_STEPS = ("DENOC_MAX_NATIVE_STEPS", 10_000_000)


def check_work(t: Table, key: str, count: float, spec: tuple[str, int], what: str) -> None:
    """Refuse (``t.error(key, ...)``, a ScenarioError) ``count`` units of work past ``spec``'s
    limit; ``what`` names the unit and how it was counted."""
    msg = too_much(spec, count, what)
    if msg is not None:
        raise t.error(key, msg)
