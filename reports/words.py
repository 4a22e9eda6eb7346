"""Words shared by the terminal (:mod:`reports.cli.term`) and the pages: counted nouns."""


def plural(n: int, word: str, many: str | None = None) -> str:
    """``1 run``, ``2 runs``, ``0 runs``; ``many`` for an irregular plural."""
    return f"{n} {word if n == 1 else (many or word + 's')}"
