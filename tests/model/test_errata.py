"""Tests of the errata list: the paper's Appendix A against the Lagrangian derivation."""

from __future__ import annotations

import os
import random
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

from sebic.model.errata import PRINTED, classify, compare, derived_entries, errata, errata_markdown
from sebic.model.symbolic import symbols

REPO = Path(__file__).resolve().parents[2]

#: The exact errata: entry name to kind. Changing this needs a reason in the math.
EXPECTED_ERRATA = {
    "D13": "sign",
    "D23": "missing",
    "C2": "factor",
    "C3": "sign",
    "C4": "sign",
}

Q, V, P = symbols()
TH, TK = Q[0], Q[1]
WH, WK = V[0], V[1]
M1, M2, L1, L2, D, G = (P[n] for n in ("m1", "m2", "l1", "l2", "d", "g"))


def _numeric_points(n: int = 5, seed: int = 7) -> list[dict[sp.Symbol, float]]:
    rng = random.Random(seed)
    syms = [*Q, *V, *P.values()]
    return [{s: rng.uniform(0.3, 2.0) for s in syms} for _ in range(n)]


def _numerically_equal(a: sp.Expr, b: sp.Expr) -> bool:
    return all(abs(float((a - b).subs(pt))) < 1e-9 for pt in _numeric_points())


# --- the printed entries ---------------------------------------------------------------------------


def test_printed_names_cover_every_entry() -> None:
    names = [f"D{i}{j}" for i in range(1, 5) for j in range(i, 5)]
    names += [f"C{i}" for i in range(1, 5)] + [f"G{i}" for i in range(1, 5)]
    names += [f"E{i}{j}" for i in range(1, 3) for j in range(1, 5)]
    assert list(PRINTED) == names
    assert [n for n, e in PRINTED.items() if e is None] == ["D23"]
    assert list(derived_entries()) == names


def test_printed_uses_only_the_model_symbols() -> None:
    allowed = {*Q, *V, *P.values()}
    for name, expr in PRINTED.items():
        if expr is not None:
            assert expr.free_symbols <= allowed, name


# --- the errata list -------------------------------------------------------------------------------


def test_exact_errata_and_kinds() -> None:
    assert {e.entry: e.kind for e in errata()} == EXPECTED_ERRATA
    assert all(e.kind != "ok" for e in errata())
    assert len(compare()) == len(PRINTED)


@pytest.mark.parametrize("entry", [n for n in PRINTED if n not in EXPECTED_ERRATA])
def test_ok_entries_equal_the_derivation(entry: str) -> None:
    by_name = {e.entry: e for e in compare()}
    e = by_name[entry]
    assert e.kind == "ok"
    assert e.printed is not None
    assert sp.simplify(e.printed - e.derived) == 0
    assert _numerically_equal(e.printed, e.derived)


@pytest.mark.parametrize("entry", sorted(set(EXPECTED_ERRATA) - {"D23"}))
def test_errata_really_differ(entry: str) -> None:
    e = next(x for x in compare() if x.entry == entry)
    assert e.printed is not None
    assert not _numerically_equal(e.printed, e.derived)


def test_d23_is_missing_and_nonzero() -> None:
    e = next(x for x in compare() if x.entry == "D23")
    assert e.printed is None
    assert sp.simplify(e.derived + L2 * M2 * sp.sin(TH + TK) / 2) == 0


def test_corrected_printed_entries_match_the_derivation() -> None:
    """Applying the stated corrections by hand to the printed entries gives the derivation."""
    derived = derived_entries()
    half = sp.Rational(1, 2)
    corrected = {
        "D13": -M2 * L2 * sp.sin(TH + TK) * half - M2 * L1 * sp.sin(TH) - L1 * M1 * sp.sin(TH) * half,
        "C2": WH**2 * L2 * M2 * L1 * sp.sin(TK) / 2,
        "C3": -(WH**2) * M2 * L1 * sp.cos(TH)
        - M2 * L2 * sp.cos(TH + TK) * (WH + WK) ** 2 * half
        - WH**2 * L1 * M1 * sp.cos(TH) * half,
        "C4": -(WH**2) * M2 * L1 * sp.sin(TH)
        - M2 * L2 * sp.sin(TH + TK) * (WH + WK) ** 2 * half
        - WH**2 * L1 * M1 * sp.sin(TH) * half,
    }
    for name, expr in corrected.items():
        assert sp.simplify(expr - derived[name]) == 0, name


def test_errata_details_name_the_wrong_terms() -> None:
    by_name = {e.entry: e for e in errata()}
    term_m2l1_sin = sp.latex(L1 * M2 * sp.sin(TH))
    term_m2l2_cos = sp.latex(M2 * L2 * sp.cos(TH + TK) * (WH + WK) ** 2 / 2)
    term_m2l2_sin = sp.latex(M2 * L2 * sp.sin(TH + TK) * (WH + WK) ** 2 / 2)
    term_m2l1_wh_sin = sp.latex(L1 * M2 * WH**2 * sp.sin(TH))
    assert by_name["D13"].detail == f"wrong sign of ${term_m2l1_sin}$"
    assert by_name["C3"].detail == f"wrong sign of ${term_m2l2_cos}$"
    assert term_m2l1_wh_sin in by_name["C4"].detail
    assert term_m2l2_sin in by_name["C4"].detail
    assert "$2$ times" in by_name["C2"].detail


# --- the classifier on synthetic cases -------------------------------------------------------------


A = L1 * M1 * sp.sin(TH)
B = L2 * M2 * sp.cos(TH + TK)


def test_classifier_ok_across_trig_forms() -> None:
    expanded = L2 * M2 * (sp.cos(TH) * sp.cos(TK) - sp.sin(TH) * sp.sin(TK))
    assert classify(A + expanded, A + B)[0] == "ok"
    assert classify(M1 * (sp.sin(TH) ** 2 + sp.cos(TH) ** 2), M1)[0] == "ok"
    assert classify(sp.sin(2 * TH), 2 * sp.sin(TH) * sp.cos(TH))[0] == "ok"


def test_classifier_whole_entry_sign_and_factor() -> None:
    assert classify(-(A + B), A + B) == ("sign", "the whole entry has the wrong sign")
    kind, detail = classify(3 * (A + B), A + B)
    assert kind == "factor"
    assert "$3$" in detail
    kind, detail = classify((A + B) / 2, A + B)
    assert kind == "factor"
    assert sp.latex(sp.Rational(1, 2)) in detail


def test_classifier_term_sign_flip() -> None:
    kind, detail = classify(A - B, A + B)
    assert kind == "sign"
    assert detail == f"wrong sign of ${sp.latex(-B)}$"  # the term as printed
    # the printed term may be written differently from the derived one (grouped vs expanded)
    grouped = M2 * sp.cos(TH + TK) * (WH + WK) ** 2
    kind, detail = classify(A + grouped, A - sp.expand(grouped))
    assert kind == "sign"
    assert sp.latex(grouped) in detail
    assert sp.latex(A) not in detail


def test_classifier_term_factor() -> None:
    kind, detail = classify(A + 2 * B, A + B)
    assert kind == "factor"
    assert sp.latex(2 * B) in detail
    assert "$2$ times" in detail
    # a sign flip mixed with a factor is a factor erratum
    kind, _ = classify(-A + 2 * B, A + B)
    assert kind == "factor"


def test_classifier_missing() -> None:
    assert classify(None, A)[0] == "missing"
    assert classify(None, sp.Integer(0))[0] == "ok"


def test_classifier_wrong_terms() -> None:
    # a term with the wrong angle
    assert classify(A + L2 * M2 * sp.cos(TH), A + B)[0] == "wrong terms"
    # a term with the wrong symbols (the ratio is not a number)
    assert classify(L1 * M2 * sp.sin(TH), A)[0] == "wrong terms"
    # a spurious extra term, and a missing one
    kind, detail = classify(A + B, A)
    assert kind == "wrong terms"
    assert "spurious" in detail
    assert classify(A, A + B)[0] == "wrong terms"
    # a printed zero where the derivation is not, and the reverse
    assert classify(sp.Integer(0), A)[0] == "wrong terms"
    assert classify(A, sp.Integer(0))[0] == "wrong terms"


# --- the Markdown section --------------------------------------------------------------------------


def test_markdown_section() -> None:
    md = errata_markdown()
    assert md.startswith("## Errata: the paper's Appendix A against the derivation\n")
    assert "| entry | printed | derived | kind | detail |" in md
    assert "source of truth" in md
    assert "I_2" in md
    rows = [line for line in md.splitlines() if line.startswith("| $")]
    assert len(rows) == len(EXPECTED_ERRATA)
    for row, (name, kind) in zip(rows, EXPECTED_ERRATA.items(), strict=True):
        cells = [c.strip() for c in row.strip("|").split(" | ")]
        assert cells[0] == f"${name[0]}_{{{name[1:]}}}$"
        assert cells[3] == kind


def test_markdown_is_deterministic_across_processes() -> None:
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    code = "import sys; from sebic.model.errata import errata_markdown; sys.stdout.write(errata_markdown())"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, check=True
    ).stdout
    assert out == errata_markdown()
