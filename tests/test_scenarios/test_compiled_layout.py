"""The compiled loop's packed arrays, generated from one table (scenarios/compiled/_layout.py).

The table gives each field of I, F and R a shape in the run's sizes; the numba constants
(``I_N``, ``F_PLANE``, ``R_TAU``, ...) and the packer's offsets are made from it.  Here: the
generated layout is consistent for many sizes (no two fields overlap, every block lies inside
its array and inside what its field reserves, nothing of I or F is left unclaimed), a packed
library scenario holds the scenario's own numbers where the constants say (read in Python and
in numba), a gain looked up by name is the one element a full repack with that gain changed
moves, and a run with a gain set through its slot is the run of the scenario with that gain.
The private-name rules of the package are checked at the end.
"""

from __future__ import annotations

import ast
import copy
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from numba import njit

import scenarios.compiled
from scenarios import list_scenarios, load_scenario
from scenarios.compiled import layout, pack_scenario

ROOT = Path(__file__).resolve().parents[2]
COMPILED = Path(scenarios.compiled.__file__).resolve().parent
LIBRARY = [s["name"] for s in list_scenarios()]


def _sizes(n, m, nz, ng, nseg):
    sz = {"n": n, "m": m, "nz": nz, "ng": ng, "d": max(m, n, 1), "nseg": nseg}
    sz["w"] = layout.width(sz)
    return sz


SIZE_CASES = [
    _sizes(n, m, nz, ng, nseg)
    for n, m, nz, ng, nseg in itertools.product(
        (1, 2, 6, 7, 13, 40), (1, 2, 3, 6), (0, 1, 3, 20), (0, 1, 4), (1, 3)
    )
]


def _extents(sz):
    """{(array, name): (first, end)} in elements (I, F) or rows (R), for the sizes ``sz``."""
    I = np.zeros(layout.NI, dtype=np.int64)
    at = layout.place(sz)
    for key, slot in (("G", layout.I_OG), ("V", layout.I_OV), ("SEG", layout.I_OSEG)):
        I[slot] = at[key]
    out = {}
    for array, name, *_ in layout.LAYOUT:
        o = layout.offset(array, name, I)
        out[array, name] = (o, o + layout.reserved(array, name, sz))
    for name in ("OG", "OV", "OSEG"):  # the generated offset slots
        o = layout.offset("I", name)
        out["I", name] = (o, o + 1)
    return out, at["NF"]


def test_no_two_fields_overlap_and_each_lies_inside_its_array():
    for sz in SIZE_CASES:
        ext, nf = _extents(sz)
        total = {"I": layout.NI, "F": nf, "R": layout.NR}
        for array in "IFR":
            spans = sorted(v for (a, _), v in ext.items() if a == array)
            for (_, a1), (b0, _) in itertools.pairwise(spans):
                assert a1 <= b0, (array, spans, sz)
            assert spans[0][0] >= 0 and spans[-1][1] <= total[array], (array, spans, total)
            if array in "IF":
                # nothing unclaimed: every element of I and F belongs to a field
                covered = sum(e - s for s, e in spans)
                assert covered == total[array], (array, covered, total[array], sz)


def test_every_block_fits_what_its_field_reserves():
    for sz, (array, name, *_) in itertools.product(SIZE_CASES, layout.LAYOUT):
        shp = layout.shape(array, name, sz)
        assert all(k >= 0 for k in shp), (name, shp)
        room = layout.reserved(array, name, sz) * (sz["w"] if array == "R" else 1)
        assert math.prod(shp) <= room, (array, name, shp, room, sz)
        if array == "R" and len(shp) == 2:
            # a 2-d block in R is read with row stride shp[1]; rows of R are w wide
            assert shp[1] <= sz["w"], (name, shp, sz)


def test_the_constants_are_the_table_s_offsets_in_declaration_order():
    # a field's first element is the sum of what the fields before it reserve (the fixed ones)
    top = {"I": 0, "F": 0, "R": 0}
    for array, name, shp, res, _ in layout.LAYOUT:
        if array == "F" and name in ("G", "V", "SEG"):
            continue  # run-sized: after the fixed part, at I_O*
        assert getattr(layout, f"{array}_{name}") == top[array], name
        top[array] += eval(res or shp, dict(layout.CONSTANTS))  # noqa: S307 (the table's text)
    assert top["F"] == layout.NFP and top["R"] == layout.NR
    assert layout.I_OG >= top["I"] and layout.NI == top["I"] + 3


@pytest.fixture(scope="module", params=LIBRARY)
def packed(request):
    sc = load_scenario(request.param)
    return sc, *pack_scenario(sc)[:2]


def test_a_packed_scenario_holds_its_numbers_where_the_constants_say(packed):
    """The packer's I and F read through the generated constants and layout.field give back
    the scenario's own numbers (from the scenario, not from the packer)."""
    sc, prob, y0 = packed
    I, F = prob[0], prob[1]
    n, m = sc.robot_model.dof, sc.task.dim
    nz = len(sc.make_controller().states())
    assert I.dtype == layout.DTYPES["I"] and F.dtype == layout.DTYPES["F"]
    assert len(I) == layout.NI
    assert (I[layout.I_N], I[layout.I_M], I[layout.I_NZ]) == (n, m, nz)
    assert I[layout.I_NY] == 2 * n + nz and I[layout.I_D] == max(m, n, 1)
    assert I[layout.I_NG] == len(sc.controller_cls.gains)
    assert list(I[layout.I_IDX : layout.I_IDX + m]) == list(sc.task.idx)
    assert np.array_equal(F[layout.F_PLANE : layout.F_PLANE + 6], sc.plane.packed)
    assert F[layout.F_SIGMA] == sc.setup.sigma_min
    assert F[layout.F_TEND] == sc.duration
    assert len(F) == layout.place(layout.sizes(I))["NF"]
    G = layout.field(F, "F", "G", I)
    for k, name in enumerate(["K_vq", *sc.controller_cls.gains]):
        g = np.asarray(sc.gains[name], dtype=float)
        assert np.array_equal(G[k, : g.shape[0], : g.shape[1]], g), name
        G_rest = G[k].copy()
        G_rest[: g.shape[0], : g.shape[1]] = 0.0
        assert not G_rest.any(), name  # zero outside the gain's own corner
    V = layout.field(F, "F", "V", I)
    for row, v in ((layout.V_XD, sc.setup.x_D), (layout.V_XDD, sc.setup.xd_D)):
        assert np.array_equal(V[row, :m], v)
    assert np.array_equal(V[layout.V_WD, :m], sc.setup.w_D)
    SEG = layout.field(F, "F", "SEG", I)
    assert np.array_equal(SEG, np.asarray(sc.plane.motion.packed, dtype=float).reshape(-1, 4))
    # R: X's desired rows hold V's, where the law reads them (scenarios/kernels/law.py)
    from scenarios.compiled import Run
    from scenarios.kernels.law import X_POSE_D

    R = Run(prob, y0).R  # the scratch a run starts from
    assert R.shape == (layout.NR, max(n, nz, layout.MIN_WIDTH))
    X = R.reshape(-1)[layout.R_X * R.shape[1] :][: 7 * m].reshape(7, m)
    assert np.array_equal(X[X_POSE_D], sc.setup.x_D)
    assert np.isnan(R[layout.R_FL, : layout.NFL]).all()


@njit(_nrt=False)
def _numba_reads(I, F):
    """What numba reads through the generated globals (frozen into the code as it compiles)."""
    d = I[layout.I_D]
    return (
        I[layout.I_N],
        I[layout.I_M],
        F[layout.F_SIGMA],
        F[layout.F_PLANE + 3],
        F[I[layout.I_OG] + d * d],  # the law's first gain, (0, 0)
        F[I[layout.I_OV] + layout.V_XD * d],  # x_D[0]
        F[I[layout.I_OSEG] + 1],  # s0 of the first plane segment
    )


def test_numba_reads_the_packed_numbers_through_the_generated_constants(packed):
    sc, (I, F, *_), _ = packed
    first_gain = next(iter(sc.controller_cls.gains))
    want = (
        sc.robot_model.dof,
        sc.task.dim,
        sc.setup.sigma_min,
        sc.plane.packed[3],
        float(np.asarray(sc.gains[first_gain])[0, 0]),
        sc.setup.x_D[0],
        float(np.asarray(sc.plane.motion.packed).reshape(-1)[1]),
    )
    assert _numba_reads(I, F) == want


def test_a_gain_found_by_name_is_the_one_number_a_repack_with_it_changed_moves(packed):
    """gain_slot against the packer itself: change one gain entry in the scenario, pack it in
    full, and exactly the element gain_slot names differs, by the change."""
    from scenarios.compiled import gain_slot

    sc, (I, F, *_), _ = packed
    for name in ["K_vq", *sc.controller_cls.gains]:
        g = np.asarray(sc.gains[name])
        for i, j in [(0, 0), (g.shape[0] - 1, g.shape[1] - 1), (0, g.shape[1] - 1)]:
            new = copy.copy(sc)
            new.gains = {k: np.array(v, dtype=float) for k, v in sc.gains.items()}
            new.gains[name][i, j] += 0.5
            I2, F2, *_ = pack_scenario(new)[0]
            moved = np.flatnonzero(F2 != F)
            assert list(moved) == [gain_slot(sc, I, name, i, j)], (name, i, j)
            assert F2[moved[0]] == F[moved[0]] + 0.5
            assert np.array_equal(I2, I)
    with pytest.raises(KeyError):
        gain_slot(sc, I, "K_nonexistent", 0, 0)
    with pytest.raises(IndexError):
        gain_slot(sc, I, "K_vq", sc.robot_model.dof, 0)


def test_a_gain_set_through_its_slot_runs_as_the_scenario_with_that_gain():
    """Where the loop and the law read them: the packed run with the diagonals of the joint
    damping K_vq (G[0]) and of the position gain (one of the law's K) set in F entry by entry is,
    bit for bit, the run of the scenario loaded with those gains (short runs of each robot)."""
    from scenarios.compiled import Run, gain_slot

    for name, gain, duration in (("rp-hybrid", "K_P", 0.3), ("kuka-impedance", "K_p", 0.05)):
        sc = load_scenario(name, {"duration": duration})
        new = copy.copy(sc)
        new.gains = {k: np.array(v, dtype=float) for k, v in sc.gains.items()}
        prob, y0, *_ = pack_scenario(sc)
        for g in ("K_vq", gain):
            for i in range(min(new.gains[g].shape)):
                new.gains[g][i, i] = 1.5 * new.gains[g][i, i] + 1.0
                prob[1][gain_slot(sc, prob[0], g, i, i)] = new.gains[g][i, i]
        a = Run(prob, y0)
        a.run()
        b = Run(*pack_scenario(new)[:2])
        b.run()
        c = Run(*pack_scenario(sc)[:2])
        c.run()
        assert np.array_equal(a.samples, b.samples) and a.counters() == b.counters()
        assert not np.array_equal(a.samples, c.samples)  # the gain matters in the run


# ------------------------------------------------------------------ private names
def _imports(path: Path):
    """(module, name or None) of every import in ``path``, relative imports resolved."""
    rel = path.relative_to(ROOT).with_suffix("")
    pkg = list(rel.parts[:-1])
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, None
        elif isinstance(node, ast.ImportFrom):
            base = pkg[: len(pkg) - node.level + 1] if node.level else []
            mod = ".".join([*base, *(node.module.split(".") if node.module else [])])
            for a in node.names:
                yield mod, a.name


def test_only_one_module_of_the_package_uses_a_private_numba_name():
    users = set()
    for path in sorted(COMPILED.glob("*.py")):
        for mod, name in _imports(path):
            parts = mod.split(".") + ([name] if name else [])
            if parts[0] == "numba" and any(p.startswith("_") for p in parts[1:]):
                users.add(path.name)
    assert users == {"_numba_private.py"}
    doc = ast.get_docstring(ast.parse((COMPILED / "_numba_private.py").read_text()))
    assert "0.68.1" in doc and "Why it cannot be avoided" in doc


def test_nothing_outside_the_package_imports_a_private_name_of_it():
    files = [p for d in ("denoc", "backends", "scenarios", "reports", "tests")
             for p in (ROOT / d).rglob("*.py")]  # fmt: skip
    bad = []
    for path in files:
        if COMPILED in path.parents:
            continue
        for mod, name in _imports(path):
            parts = mod.split(".")
            if parts[:2] != ["scenarios", "compiled"]:
                continue
            tail = parts[2:] + ([name] if name else [])
            if any(p.startswith("_") for p in tail):
                bad.append((str(path.relative_to(ROOT)), mod, name))
    assert not bad, bad
    # and every public name of the package resolves
    for name in scenarios.compiled.__all__:
        assert hasattr(scenarios.compiled, name), name
