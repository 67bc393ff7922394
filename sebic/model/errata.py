"""The paper's Appendix A, as printed, compared entry by entry against the Lagrangian derivation.

:data:`PRINTED` holds the entries of ``D`` (upper triangle), ``C``, ``G`` and ``E`` exactly as the
appendix prints them, written in the symbols of :mod:`sebic.model.symbolic`. Reading conventions:

* the appendix's ``q1`` is ``theta_hip`` and ``q2`` is ``theta_knee``;
* the appendix never defines ``I2``; it is read as the shank's inertia about its centre of mass,
  ``m2 (l2^2 + d^2) / 12`` (the same uniform-bar formula the appendix uses for the thigh in ``D11``);
* ``D23`` is not printed at all, so its printed value is ``None``.

:func:`compare` decides every verdict by symbolic analysis (nothing is hard-coded): an entry is
"ok" when it equals the derivation, "missing" when the paper prints nothing for a nonzero entry,
"sign" or "factor" when the whole entry, or some of its printed terms, differ from the derivation
by a sign or a constant factor, and "wrong terms" otherwise. The derivation is the source of truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from sebic.model.symbolic import derive, symbols

__all__ = [
    "PRINTED",
    "ErratumEntry",
    "classify",
    "compare",
    "derived_entries",
    "errata",
    "errata_markdown",
]


def _printed() -> dict[str, sp.Expr | None]:
    """The appendix's entries as printed (``q1`` = theta_hip, ``q2`` = theta_knee)."""
    q, v, p = symbols()
    th, tk = q[0], q[1]
    wh, wk = v[0], v[1]
    m1, m2, l1, l2, d, g = p["m1"], p["m2"], p["l1"], p["l2"], p["d"], p["g"]
    q1, q2 = th, tk
    half = sp.Rational(1, 2)
    inertia2 = m2 * (l2**2 + d**2) / 12  # the undefined I2, read as the shank inertia
    return {
        "D11": m1 * (l1**2 + d**2) / 12
        + inertia2
        + l1**2 * m1 / 4
        + l1**2 * m2
        + l2**2 * m2 / 4
        + l1 * l2 * m2 * sp.cos(tk),
        "D12": m2 * (l2**2 + d**2) / 12 + m2 * l2**2 / 4 + l1 * m2 * sp.cos(tk) * l2 * half,
        "D13": -m2 * l2 * sp.sin(th + tk) * half + m2 * l1 * sp.sin(q1) - l1 * m1 * sp.sin(th) * half,
        "D14": l2 * m2 * sp.cos(th + tk) * half + m2 * l1 * sp.cos(q1) + l1 * m1 * sp.cos(th) * half,
        "D22": m2 * l2**2 / 4 + m2 * (l2**2 + d**2) / 12,
        "D23": None,
        "D24": l2 * m2 * sp.cos(th + tk) * half,
        "D33": m1 + m2,
        "D34": sp.Integer(0),
        "D44": m1 + m2,
        "C1": -(wk**2) * l1 * l2 * m2 * sp.sin(tk) * half - wh * wk * l1 * l2 * m2 * sp.sin(tk),
        "C2": wh**2 * l2 * m2 * l1 * sp.sin(tk),
        "C3": -(wh**2) * m2 * l1 * sp.cos(q1)
        + m2 * l2 * sp.cos(q1 + q2) * (wh + wk) ** 2 * half
        - wh**2 * l1 * m1 * sp.cos(th) * half,
        "C4": wh**2 * m2 * l1 * sp.sin(q1)
        + m2 * l2 * sp.sin(q1 + q2) * (wh + wk) ** 2 * half
        - wh**2 * l1 * m1 * sp.sin(th) * half,
        "G1": g * l2 * m2 * sp.cos(th + tk) * half + g * l1 * m1 * sp.cos(th) * half + g * l1 * m2 * sp.cos(th),
        "G2": l2 * m2 * g * sp.cos(th + tk) * half,
        "G3": sp.Integer(0),
        "G4": g * (m1 + m2),
        "E11": -l1 * sp.sin(th) - l2 * sp.sin(th + tk),
        "E12": -l2 * sp.sin(th + tk),
        "E13": sp.Integer(1),
        "E14": sp.Integer(0),
        "E21": l1 * sp.cos(th) + l2 * sp.cos(th + tk),
        "E22": l2 * sp.cos(th + tk),
        "E23": sp.Integer(0),
        "E24": sp.Integer(1),
    }


#: Appendix A as printed: entry name ("D11".."D44" with i <= j, "C1".."C4", "G1".."G4",
#: "E11".."E24") to its SymPy expression, or ``None`` where the paper prints nothing.
PRINTED: dict[str, sp.Expr | None] = _printed()


@dataclass(frozen=True)
class ErratumEntry:
    """One entry's comparison: the printed and derived values, a verdict ``kind`` and a ``detail``.

    ``kind`` is one of "ok", "missing", "sign", "factor", "wrong terms".
    """

    entry: str
    printed: sp.Expr | None
    derived: sp.Expr
    kind: str
    detail: str


def derived_entries() -> dict[str, sp.Expr]:
    """The derivation's value for every name in :data:`PRINTED`, in the same order."""
    eq = derive()
    matrices = {"D": eq.D, "C": eq.C, "G": eq.G, "E": eq.E}
    out: dict[str, sp.Expr] = {}
    for name in PRINTED:
        m = matrices[name[0]]
        i = int(name[1]) - 1
        j = int(name[2]) - 1 if len(name) > 2 else 0
        out[name] = m[i, j]
    return out


# --- canonical form -------------------------------------------------------------------------------
# Trigonometric polynomials are brought to one canonical form: expand_trig rewrites sin/cos of sums
# and multiples into sin/cos of the single angles, each sin(a)/cos(a) becomes a placeholder symbol,
# and the polynomial is reduced modulo sin(a)^2 + cos(a)^2 - 1 (a Groebner basis, so the remainder
# is unique). Two trigonometric polynomials are equal exactly when their canonical forms are.


def _placeholder(func: type[sp.Function], angle: sp.Expr) -> sp.Symbol:
    return sp.Symbol(f"_{func.__name__}({angle})")


def _canonical(expr: sp.Expr) -> sp.Expr:
    """``expr`` as a reduced polynomial in placeholders for sin/cos of single angles."""
    expanded = sp.expand(sp.expand_trig(sp.expand(expr)))
    atoms = sorted(expanded.atoms(sp.sin, sp.cos), key=sp.default_sort_key)
    if not atoms:
        return expanded
    replaced = expanded.xreplace({a: _placeholder(type(a), a.args[0]) for a in atoms})
    angles = sorted({a.args[0] for a in atoms}, key=sp.default_sort_key)
    sines = [_placeholder(sp.sin, a) for a in angles]
    cosines = [_placeholder(sp.cos, a) for a in angles]
    relations = [s**2 + c**2 - 1 for s, c in zip(sines, cosines, strict=True)]
    try:
        _, remainder = sp.reduced(replaced, relations, *sines, *cosines, order="lex")
    except sp.PolynomialError:  # not polynomial in sin/cos: keep the expanded form
        return replaced
    return sp.expand(remainder)


def _is_zero(expr: sp.Expr) -> bool:
    """True when ``expr`` vanishes identically."""
    return _canonical(expr) == 0 or sp.simplify(expr) == 0


def _term_corrections(printed: sp.Expr, derived: sp.Expr) -> dict[sp.Expr, sp.Expr] | None:
    """Numbers ``c_t`` with ``sum(c_t * t) == derived`` over the printed terms ``t``, or None.

    The terms are the printed expression's top-level summands, as written. Each ``c_t`` must be a
    number (not a symbol); where the terms leave some ``c_t`` undetermined it is taken as 1.
    """
    terms = sorted(sp.Add.make_args(printed), key=sp.default_sort_key)
    cs = [sp.Dummy(f"c{i}") for i in range(len(terms))]
    residual = sp.expand(sum((c * _canonical(t) for c, t in zip(cs, terms, strict=True)), sp.Integer(0)))
    residual = sp.numer(sp.together(residual - _canonical(derived)))
    gens = sorted(residual.free_symbols - set(cs), key=sp.default_sort_key)
    try:
        equations = sp.Poly(residual, *gens).coeffs() if gens else [residual]
    except sp.PolynomialError:
        return None
    solutions = sp.linsolve(equations, cs)
    if not solutions:
        return None
    (solution,) = solutions
    free = {c: 1 for c in cs if any(c in s.free_symbols for s in solution)}
    return {t: sp.nsimplify(s.subs(free)) for t, s in zip(terms, solution, strict=True)}


def _fmt(expr: sp.Expr) -> str:
    return f"${sp.latex(expr)}$"


def classify(printed: sp.Expr | None, derived: sp.Expr) -> tuple[str, str]:
    """The verdict ``(kind, detail)`` for a printed entry against the derived one."""
    if printed is None:
        if _is_zero(derived):
            return "ok", "not printed; the derived entry is zero"
        return "missing", "not printed; the derived entry is nonzero"
    if _is_zero(printed - derived):
        return "ok", "agrees with the derivation"
    if not _is_zero(derived):
        ratio = sp.simplify(printed / derived)
        constant = not ratio.free_symbols and ratio.is_number and ratio != 0
        if constant and _is_zero(printed - ratio * derived):
            if ratio == -1:
                return "sign", "the whole entry has the wrong sign"
            return "factor", f"the printed entry is {_fmt(ratio)} times the derived one"
    corrections = _term_corrections(printed, derived)
    if corrections is None:
        return "wrong terms", f"derived minus printed is {_fmt(sp.simplify(derived - printed))}"
    spurious = [t for t, c in corrections.items() if c == 0]
    flipped = [t for t, c in corrections.items() if c == -1]
    scaled = [(t, 1 / c) for t, c in corrections.items() if c not in (0, 1, -1)]
    parts = []
    if spurious:
        parts.append("spurious " + ", ".join(_fmt(t) for t in spurious))
    if flipped:
        parts.append("wrong sign of " + ", ".join(_fmt(t) for t in flipped))
    if scaled:
        parts.append("; ".join(f"{_fmt(t)} is {_fmt(k)} times the derived term" for t, k in scaled))
    kind = "wrong terms" if spurious else "factor" if scaled else "sign"
    return kind, "; ".join(parts)


@lru_cache(maxsize=1)
def _compare() -> tuple[ErratumEntry, ...]:
    derived = derived_entries()
    out = []
    for name, printed in PRINTED.items():
        kind, detail = classify(printed, derived[name])
        out.append(ErratumEntry(name, printed, derived[name], kind, detail))
    return tuple(out)


def compare() -> list[ErratumEntry]:
    """Every printed entry against the derivation, in :data:`PRINTED` order."""
    return list(_compare())


def errata() -> list[ErratumEntry]:
    """The entries where the printed appendix differs from the derivation (kind != "ok")."""
    return [e for e in compare() if e.kind != "ok"]


def _cell(text: str) -> str:
    return text.replace("|", r"\vert ")


def _entry_latex(name: str) -> str:
    return f"${name[0]}_{{{name[1:]}}}$"


def errata_markdown() -> str:
    """The errata section of the equations document (Markdown with LaTeX; deterministic)."""
    entries = compare()
    wrong = [e for e in entries if e.kind != "ok"]
    ok = [e.entry for e in entries if e.kind == "ok"]
    lines = [
        "## Errata: the paper's Appendix A against the derivation",
        "",
        "The Lagrangian derivation (`sebic/model/symbolic.py`) is the source of truth; each printed "
        "entry is compared with it symbolically. The appendix's $q_1, q_2$ are read as "
        "$\\theta_{hip}, \\theta_{knee}$, and its undefined $I_2$ as the shank inertia "
        f"$m_2 (l_2^2 + d^2) / 12$. The other {len(ok)} entries ({', '.join(ok)}) agree.",
        "",
        "| entry | printed | derived | kind | detail |",
        "| --- | --- | --- | --- | --- |",
    ]
    for e in wrong:
        printed = "(not printed)" if e.printed is None else _fmt(e.printed)
        cells = [_entry_latex(e.entry), printed, _fmt(e.derived), e.kind, e.detail]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"
