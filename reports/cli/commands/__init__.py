"""One module per ``denoc-bench`` sub-command.

Each module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``
(0 success, 1 failed check or gate, 2 bad input).  :data:`COMMANDS` lists them in help order.
"""

COMMANDS = [
    "list", "init-scenario", "run", "matrix", "sweep", "accuracy", "report", "gate", "check",
    "export", "render", "bench"
]  # fmt: skip
