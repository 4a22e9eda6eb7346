"""The ``denoc-bench`` command line: the entry point (:func:`main`), one module per
sub-command (``commands/``), the terminal tables (``term``) and the error form."""

from reports.cli.main import main

__all__ = ["main"]
