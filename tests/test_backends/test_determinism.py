"""Two runs of one scenario on every available backend give byte-identical trajectory CSVs.

The same code on the same inputs on the same machine must give the same bits: any difference
is hidden state (a cache, a random seed, an uninitialised buffer, an order that depends on a
hash) and would make resumed and fresh matrices disagree.  The scenario is rp-hybrid (the
hybrid law: position and force rows, the contact event and its chattering guard) shortened to
0.5 s, past its first contact at ~0.36 s; each run is ``denoc-bench run`` in a fresh
interpreter, into a directory of its own.  No backend is skipped: every label of
:func:`scenarios.loops.available_labels` is run and compared, and the test fails if one left no
CSV.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import ROOT, cli

from reports.runs.paths import slugify
from scenarios.loops import available_labels

# slow: two CLI runs on every backend
pytestmark = pytest.mark.slow


def test_two_runs_give_byte_identical_csvs_on_every_backend(tmp_path: Path) -> None:
    text = (ROOT / "scenarios" / "library" / "rp-hybrid.toml").read_text(encoding="utf-8")
    text = text.replace('name = "rp-hybrid"', 'name = "det-rp-hybrid"')
    assert "duration = 1.0" in text
    text = text.replace("duration = 1.0", "duration = 0.5", 1)
    scenario = tmp_path / "det.toml"
    scenario.write_text(text, encoding="utf-8")
    labels = available_labels()
    assert "denoc" in labels and len(labels) >= 2, labels
    backend_args = [a for b in labels for a in ("--backend", b)]
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        res = cli("run", str(scenario), *backend_args, "--out", str(out), timeout=1200)
        assert res.returncode == 0, res.stdout + res.stderr
    for b in labels:
        csvs = [out / "det-rp-hybrid" / f"{slugify(b)}.csv" for out in outs]
        assert all(p.is_file() for p in csvs), f"{b}: no trajectory CSV"
        a, c = (p.read_bytes() for p in csvs)
        assert len(a) > 1000, f"{b}: a nearly empty trajectory"
        assert a == c, f"{b}: the two runs differ"
