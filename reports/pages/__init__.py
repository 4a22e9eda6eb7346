"""The HTML pages (matrix report, sweep and study pages), the paper-style figures, the replay,
the set-up card, the embedded assets and the colours.  Never imports :mod:`reports.cli`."""
