"""The design of a sweep: ``--grid``, ``--range`` and ``--random`` into variants, and each
variant's stable id (docs/sweeps.md)."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterable, Iterator, Sequence

import numpy as np


class SweepError(ValueError):
    """Bad sweep input (a malformed --grid, an empty design): exit code 2."""


#: (environment variable, default) of the largest design: its variants (the product of the
#: grid axes times --samples) are counted before one is generated (docs/reliability.md).  Ten
#: times the 10,000-variant sweep of docs/sweeps.md; a variant and its row hold ~3 kB.
VARIANTS = ("DENOC_MAX_VARIANTS", 100_000)


def _check_size(n: float, what: str) -> None:
    from denoc.limits import too_much

    msg = too_much(VARIANTS, n, what)
    if msg is not None:
        raise SweepError(msg)


# ------------------------------------------------------------------------------------ design
def _split_values(text: str) -> list[str]:
    """Split ``V1,V2,...`` at the commas outside brackets, braces and quotes."""
    parts, depth, quote, cur = [], 0, "", []
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur).strip())
    return parts


def _key_of(flag: str, text: str) -> tuple[str, str]:
    key, eq, rest = text.partition("=")
    if not eq or not key.strip() or not rest.strip():
        raise SweepError(f"{flag} {text!r}: must be KEY=...")
    from scenarios.format.overrides import parse_key

    parse_key(key.strip(), flag)
    return key.strip(), rest.strip()


def _number(flag: str, key: str, s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise SweepError(f"{flag} {key}: {s!r} is not a number") from None
    if not math.isfinite(v):
        raise SweepError(f"{flag} {key}: {s!r} is not finite")
    return v


def parse_grid(text: str) -> tuple[str, list]:
    """``KEY=V1,V2,...`` -> (KEY, values), each a TOML value."""
    from scenarios.format.overrides import parse_value

    key, rest = _key_of("--grid", text)
    vals = [parse_value(key, v, "--grid") for v in _split_values(rest)]
    if len(vals) != len({json.dumps(v) for v in vals}):
        raise SweepError(f"--grid {key}: a value is repeated")
    return key, vals


def parse_range(text: str) -> tuple[str, list]:
    """``KEY=LO:HI:N[:log]`` -> (KEY, N values from LO to HI, evenly or log-spaced)."""
    key, rest = _key_of("--range", text)
    p = rest.split(":")
    log = len(p) == 4 and p[3] == "log"
    if len(p) not in (3, 4) or (len(p) == 4 and not log):
        raise SweepError(f"--range {key}={rest}: must be LO:HI:N or LO:HI:N:log")
    lo, hi = _number("--range", key, p[0]), _number("--range", key, p[1])
    try:
        n = int(p[2])
    except ValueError:
        raise SweepError(f"--range {key}: N {p[2]!r} is not a whole number") from None
    if n < 1 or (n == 1 and lo != hi):
        raise SweepError(f"--range {key}: N must be at least 2 (1 when LO = HI), got {n}")
    _check_size(n, f"values in --range {key}")
    if log and (lo <= 0 or hi <= 0):
        raise SweepError(f"--range {key}: a log range needs LO, HI > 0")
    vals = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    return key, [float(v) for v in vals]


def parse_random(text: str) -> tuple[str, float, float, bool]:
    """``KEY=LO:HI[:log]`` -> (KEY, LO, HI, log)."""
    key, rest = _key_of("--random", text)
    p = rest.split(":")
    log = len(p) == 3 and p[2] == "log"
    if len(p) not in (2, 3) or (len(p) == 3 and not log):
        raise SweepError(f"--random {key}={rest}: must be LO:HI or LO:HI:log")
    lo, hi = _number("--random", key, p[0]), _number("--random", key, p[1])
    if not lo < hi:
        raise SweepError(f"--random {key}: LO must be below HI")
    if log and lo <= 0:
        raise SweepError(f"--random {key}: a log range needs LO > 0")
    return key, lo, hi, log


def _scale(spec: tuple[str, float, float, bool], x: float) -> float:
    """A unit-interval coordinate ``x`` onto the range of ``spec`` (uniform in log for a log
    range)."""
    _, lo, hi, log = spec
    if log:
        return float(math.exp(math.log(lo) + x * (math.log(hi) - math.log(lo))))
    return float(lo + x * (hi - lo))


def unit_points(d: int, samples: int, seed: int, design: str = "lhs") -> np.ndarray:
    """(samples, d) float64 points in the unit cube of a scipy.stats.qmc design: a Latin
    hypercube or a scrambled Sobol sequence, seeded.  A Latin hypercube stratifies all
    ``samples`` points together, so it is drawn at once: 8 d bytes a point, the only part of a
    design that is held whole (0.8 MB per key at the 1e5-variant cap)."""
    from scipy.stats import qmc

    if design == "sobol":
        return qmc.Sobol(d, scramble=True, seed=seed).random(samples)
    return qmc.LatinHypercube(d, seed=seed).random(samples)


class Design(Sequence):
    """The variants of a sweep, made one at a time when asked for, never held whole: the
    Cartesian product of the grid axes (in the order given, the last varying fastest), each
    grid point times every point of the random design when there is one.  ``len``, indexing
    (mixed radix over the axes) and iteration in design order; each variant is a fresh
    ``{KEY: value}`` dict over the swept keys."""

    def __init__(
        self,
        axes: list[tuple[str, list]],
        randoms: list[tuple[str, float, float, bool]] = (),
        unit: np.ndarray | None = None,
    ) -> None:
        self.axes = [(k, list(v)) for k, v in axes]
        self.randoms = list(randoms)
        self.unit = unit
        self.n_random = len(unit) if self.randoms else 1
        self._n = math.prod(len(v) for _, v in self.axes) * self.n_random

    def __len__(self) -> int:
        return self._n

    def _random(self, j: int) -> dict:
        if not self.randoms:
            return {}
        return {s[0]: _scale(s, x) for s, x in zip(self.randoms, self.unit[j], strict=True)}

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(self._n))]
        i = int(i)
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(f"variant {i} of a design of {self._n}")
        rest, j = divmod(i, self.n_random)
        base = {}
        for key, vals in reversed(self.axes):
            rest, k = divmod(rest, len(vals))
            base[key] = vals[k]
        return {**{k: base[k] for k, _ in self.axes}, **self._random(j)}

    def __iter__(self) -> Iterator[dict]:
        names = [k for k, _ in self.axes]
        for combo in itertools.product(*[v for _, v in self.axes]):
            base = dict(zip(names, combo, strict=True))
            for j in range(self.n_random):
                yield {**base, **self._random(j)}


def design(
    grids: Iterable[str] = (),
    ranges: Iterable[str] = (),
    randoms: Iterable[str] = (),
    samples: int | None = None,
    seed: int = 0,
    method: str = "lhs",
) -> tuple[list[str], Design]:
    """(swept keys, variants): the Cartesian product of the grids and ranges (in the order
    given, the last varying fastest), times the random design's points when there is one.  The
    variants are a :class:`Design`, made on demand: its size is counted and capped
    (``DENOC_MAX_VARIANTS``) before anything is drawn."""
    if samples:
        _check_size(samples, "variants in --samples")
    axes = [parse_grid(g) for g in grids] + [parse_range(r) for r in ranges]
    rnd = [parse_random(r) for r in randoms]
    keys = [k for k, _ in axes] + [k for k, *_ in rnd]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise SweepError(f"{dup[0]} is swept twice")
    if not keys:
        raise SweepError("nothing to sweep: give --grid, --range or --random")
    if rnd and not samples:
        raise SweepError("--random needs --samples N")
    if samples and not rnd:
        raise SweepError("--samples is for --random")
    _check_size(
        math.prod(len(v) for _, v in axes) * (samples if rnd else 1),
        "variants in the design (the grid axes' lengths times --samples)",
    )
    unit = unit_points(len(rnd), samples, seed, method) if rnd else None
    return keys, Design(axes, rnd, unit)


def variant_id(params: dict) -> str:
    """A stable id of a variant from its parameters (order-free): ``v`` + 12 hex digits."""
    text = json.dumps(sorted((k, v) for k, v in params.items()), default=repr)
    return "v" + hashlib.sha256(text.encode()).hexdigest()[:12]
