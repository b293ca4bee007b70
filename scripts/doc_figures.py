"""Every number the docs quote from a ``results/`` file, as data, checked against that file.

:data:`FIGURES` lists, for each quoted figure: the doc file, the exact text
snippet around it (``{}`` marks each quoted value), the results file it comes
from and how to find each value there (a markdown-table cell, a regular
expression, or a small computation over a table). Whitespace in a snippet
matches any whitespace (the docs may be re-wrapped); a snippet must occur
exactly once in its doc.

Usage::

    python scripts/doc_figures.py --check    # exit 1 and list every mismatch
    python scripts/doc_figures.py --write    # rewrite the quoted values from the results files
    python scripts/doc_figures.py --list     # every covered figure and its value

Numbers the docs quote from one-off measurements (no results file), parameter
values and definitions are not listed; ``results/README.md`` says which
commands regenerate the results files.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
TOKEN = re.compile(r"-?\d+(?:\.\d+)?(?:e[+-]?\d+)?|[A-Za-z]+")
"""A number or a word inside a cell ("0 (0)" -> "0", "0"; "0.2 m / none" -> "0.2", "m", "none")."""


# ---------------------------------------------------------------------------
# Reading results files.


class Results:
    """One results file: its text and its markdown tables (each with the last heading above it)."""

    def __init__(self, path: Path):
        self.path = path
        self.text = path.read_text()
        self.tables: list[tuple[str, list[str], list[list[str]]]] = []
        heading, lines = "", self.text.splitlines()
        i = 0
        while i < len(lines):
            line = lines[i]
            if line.startswith("#"):
                heading = line
            if (line.startswith("|") and i + 1 < len(lines)
                    and re.match(r"^\|\s*:?-{3}", lines[i + 1])):
                header = _cells(line)
                rows, i = [], i + 2
                while i < len(lines) and lines[i].startswith("|"):
                    rows.append(_cells(lines[i]))
                    i += 1
                self.tables.append((heading, header, rows))
                continue
            i += 1

    def rows(self, section: str | None = None, has: tuple[str, ...] = ()) -> list[dict[str, str]]:
        """Rows (column -> cell) of every table under a heading containing
        ``section`` whose header has the columns ``has``."""
        out = []
        for heading, header, rows in self.tables:
            if section is not None and section not in heading:
                continue
            if not all(c in header for c in has):
                continue
            out += [dict(zip(header, r)) for r in rows]
        return out

    def cell(self, col: str, where: dict[str, str], section: str | None = None) -> str:
        """The one cell in column ``col`` of the row whose cells equal ``where``."""
        hits = [r[col] for r in self.rows(section, (col, *where))
                if all(_plain(r.get(k, "")) == v for k, v in where.items())]
        if len(hits) != 1:
            raise LookupError(f"{len(hits)} rows with {where} and a column {col!r}"
                              + (f" under a heading with {section!r}" if section else ""))
        return hits[0]


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _plain(cell: str) -> str:
    return cell.replace("**", "").replace("`", "").strip()


# ---------------------------------------------------------------------------
# Locators: how one quoted value is found in a results file.


def fmt_value(value: str, fmt: str | None) -> str:
    """``value`` formatted: None (as written), ``rN`` (rounded to N decimals,
    no trailing zeros), ``sN`` (N significant digits), or a format spec (``.2f``)."""
    if fmt is None:
        return value
    x = float(value)
    if fmt[0] == "r":
        return f"{round(x, int(fmt[1:])):g}"
    if fmt[0] == "s":
        digits = int(fmt[1:]) - 1 - math.floor(math.log10(abs(x))) if x else 0
        y = round(x, digits)
        return f"{y:.{max(digits, 0)}f}"
    return format(x, fmt)


@dataclass(frozen=True)
class Cell:
    """A markdown-table cell: column ``col`` of the row matching ``where``;
    ``piece`` = (separator, index) splits the cell, ``part`` takes the n-th
    number or word of it, ``fmt`` formats it (see :func:`fmt_value`)."""

    col: str
    where: dict
    section: str | None = None
    piece: tuple[str, int] | None = None
    part: int | None = None
    fmt: str | None = None
    src: str | None = None

    def find(self, res: Results) -> str:
        value = res.cell(self.col, self.where, self.section)
        if self.piece is not None:
            value = value.split(self.piece[0])[self.piece[1]].strip()
        if self.part is not None:
            value = TOKEN.findall(value)[self.part]
        return fmt_value(_plain(value), self.fmt)

    def describe(self) -> str:
        where = ", ".join(f"{k}={v}" for k, v in self.where.items())
        return (f"table{f' under {self.section!r}' if self.section else ''}: row {where}, "
                f"column {self.col!r}" + (f", piece {self.piece}" if self.piece else "")
                + (f", token {self.part}" if self.part is not None else "")
                + (f", format {self.fmt}" if self.fmt else ""))


@dataclass(frozen=True)
class Match:
    """Group ``group`` of the first match of regular expression ``pattern``."""

    pattern: str
    group: int = 1
    fmt: str | None = None
    src: str | None = None

    def find(self, res: Results) -> str:
        m = re.search(self.pattern, res.text)
        if m is None:
            raise LookupError(f"no match of {self.pattern!r}")
        return fmt_value(m.group(self.group), self.fmt)

    def describe(self) -> str:
        return f"regex {self.pattern!r} group {self.group}" + (f", format {self.fmt}" if self.fmt else "")


@dataclass(frozen=True)
class Calc:
    """A value computed from the file (counts, ranges, ratios); ``how`` says what."""

    fn: Callable[[Results], str]
    how: str
    src: str | None = None

    def find(self, res: Results) -> str:
        return str(self.fn(res))

    def describe(self) -> str:
        return f"computed: {self.how}"


@dataclass(frozen=True)
class Figure:
    doc: str
    text: str
    source: str
    values: tuple = field(default_factory=tuple)

    def pattern(self) -> re.Pattern:
        parts = self.text.split("{}")
        if len(parts) != len(self.values) + 1:
            raise ValueError(f"{len(parts) - 1} values in the snippet, {len(self.values)} locators")
        if not parts[-1].strip():
            raise ValueError("a snippet must not end with a value")
        lit = [r"\s+".join(re.escape(w) for w in re.split(r"\s+", p)) for p in parts]
        return re.compile(r"(\S+?)".join(lit))


# ---------------------------------------------------------------------------
# Helpers that keep the table below short.


def T(setting: str, n: int, method: str, col: str, part: int | None = 0, fmt=None) -> Cell:
    """A cell of results/table.md (Table II, extended)."""
    label = {"cbfvo": "cbfvo (Ours)", "vo": "vo (VO)", "rvo": "rvo (RVO)", "hvo": "hvo (hVO)",
             "ovvo": "ovvo (OVVO)"}.get(method, method)
    return Cell(col, {"N": str(n), "method": label}, section=f"Setting `{setting}`", part=part,
                fmt=fmt, src="results/table.md")


def table_values(res: Results, setting: str, method: str, col: str, ns=(2, 4, 8, 12)) -> list[float]:
    return [float(TOKEN.findall(T(setting, n, method, col).find(res))[0]) for n in ns]


def _sooner(r: Results) -> list[float]:
    """results/solver_runs.md: of the scenes where the exact run leaves the
    PIQP run sooner than the accurate run does, the largest lead [s] of each
    (accurate minus exact over the distances), ascending."""
    col_e = "exact leaves PIQP [s] (1e-06 / 0.0001 / 0.01 m)"
    leads = []
    for row in r.rows(has=(col_e, "leaves no sooner")):
        if _plain(row["leaves no sooner"]) == "yes":
            continue
        t = [[math.inf if x == "never" else float(x) for x in row[c].split(" / ")]
             for c in (col_e, "accurate leaves PIQP [s]")]
        leads.append(max(a - e for e, a in zip(*t)))
    return sorted(leads)


def same(values) -> str:
    """The common value of ``values``, or a mismatch marker naming them all."""
    values = list(values)
    return values[0] if len(set(values)) == 1 else "differs:" + ",".join(values)


def t_range(setting: str, method: str, col: str) -> Calc:
    def fn(r):
        v = table_values(r, setting, method, col)
        return f"{min(v):g}–{max(v):g}"
    return Calc(fn, f"min–max over N of {method} {col!r} ({setting})", src="results/table.md")


def all_n(setting: str, method: str, col: str, fmt=None, ns=(2, 4, 8, 12)) -> Calc:
    return Calc(lambda r: same(T(setting, n, method, col, fmt=fmt).find(r) for n in ns),
                f"{method} {col!r} ({setting}), equal at N = {ns}", src="results/table.md")


def jerk_ratio(setting: str, ns, lo_fmt, hi_fmt, inverse: bool) -> Calc:
    def fn(r):
        col = "jerk² (m²/s⁶)"
        ours = table_values(r, setting, "cbfvo", col, ns)
        ratios = [(o / b if not inverse else b / o) for m in ("vo", "rvo")
                  for o, b in zip(ours, table_values(r, setting, m, col, ns))]
        return f"{lo_fmt(min(ratios))}–{hi_fmt(max(ratios))}"
    return Calc(fn, f"range of CBF-VO's jerk² {'/' if not inverse else 'into'} VO's and RVO's "
                    f"({setting}, N = {ns})", src="results/table.md")


def guarantee(kind: str, sign: str, what: str) -> Calc:
    """Counts over a table of results/guarantee_line.md: rows with h_c(0) of ``sign``."""
    section = "passive agent" if kind == "passive" else "static disc"

    def fn(r):
        rows = r.rows(section, ("h_c(0) [m]",))
        if sign == "+":
            rows = [x for x in rows if float(x["h_c(0) [m]"]) >= 0]
        elif sign == "-":
            rows = [x for x in rows if float(x["h_c(0) [m]"]) < 0]
        contact = [x for x in rows if int(x["contacts"]) > 0]
        free = len(rows) - len(contact)
        return {"rows": len(rows), "contact": len(contact), "free": free,
                "all_free": len(rows) if not contact else f"not-all:{free}"}[what]
    return Calc(fn, f"{what} among rows of the {section} table with h_c(0) {sign or 'any'}")


def soak_explained(word: str) -> Calc:
    return Calc(lambda r: sum(word in x["explanation"] for x in r.rows(has=("explanation",))),
                f"contacts whose explanation mentions {word!r}")


def scene(name: str, method: str, col: str, part=None, fmt=None) -> Cell:
    return Cell(col, {"scene": name, "method": method}, part=part, fmt=fmt)


JOINT = "results/safety_joint.md"
HARD_FB = "relaxed fallbacks (runs); failed joint QPs certified infeasible"
"""results/hard.md's fallback column: tokens 0 answers, 1 runs, then (where joint QPs
failed) 2 certified, 3 "of", 4 failed."""


def sj(setting: str, n: int, mode: str, col: str, part=0) -> Cell:
    """A cell of results/safety_joint.md (conflicts solved jointly)."""
    return Cell(col, {"setting": setting, "N": str(n), "conflicts": mode}, part=part, src=JOINT)


def sj_fallbacks(setting: str, n: int) -> Calc:
    """Relaxed plus braking fallback answers of the joint row."""
    def f(r):
        cell = r.cell("fallback relaxed / brake", {"setting": setting, "N": str(n),
                                                   "conflicts": "joint"})
        return str(sum(int(x) for x in TOKEN.findall(cell)))
    return Calc(f, f"relaxed + brake fallbacks, {setting} N={n} joint", src=JOINT)


def sj_row(label: str, setting: str, n: int) -> Figure:
    both = lambda col, part=0: (sj(setting, n, "fallback", col, part),  # noqa: E731
                                sj(setting, n, "joint", col, part))
    return Figure(S, f"| {label} | {n} | {{}}/10 / {{}}/10 | {{}} / {{}} | {{}}/10 / {{}}/10 | "
                     "{} / {} | {} | {} | {} / {} |", JOINT,
                  (*both("S.R."), *both("contacts"), *both("runs by construction"),
                   *both("QP failures (certified conflicts)"),
                   sj(setting, n, "joint", "solved jointly"), sj_fallbacks(setting, n),
                   *both("episode time [s] mean (max)")))


def _certified(res: Results, row: str, part: int) -> str:
    """results/hard.md's certified conflicts (``part`` 2) or failed joint QPs
    (4) of ``row``'s ``cbfvo+deadlock`` cell; "0" where no joint QP failed."""
    toks = TOKEN.findall(res.cell(HARD_FB, {"row": row, "method": "cbfvo+deadlock"}))
    return toks[part] if len(toks) > part else "0"


def hard_successes(res: Results, method: str, random20: bool) -> list[str]:
    """Successful runs of ``method``'s hard-suite rows: random20's only, or
    every other row's."""
    return [x["success"].split("/")[0] for x in res.rows(has=("row", "method", "success"))
            if x["method"] == method and (x["row"] == "random20") == random20]


SC_QP = ("QP failures (certified conflicts) / solved jointly / relaxed fallbacks (of the "
         "failed joint QPs, certified infeasible)")
"""results/scenes.md's QP column: tokens 0 failures, 1 certified conflicts, 2 solved
jointly, 3 relaxed fallbacks, then (where joint QPs failed) 4 certified of 6 failed."""


def joint_scene_row(k: str) -> Figure:
    """docs/safety.md: the scene library with the fallback alone
    (results/scenes_fallback.md) against the default (results/scenes.md)."""
    fb = lambda c, part=None: Cell(c, {"scene": k, "method": "cbfvo"}, part=part,  # noqa: E731
                                   src="results/scenes_fallback.md")
    return Figure(S, f"| {k} | {{}} / {{}} | {{}} / {{}} / {{}} | {{}} / {{}} | {{}}/10 / {{}}/10 |",
                  "results/scenes.md",
                  (fb(SC_QP, 0), fb(SC_QP, 3), scene(k, "cbfvo", SC_QP, 0),
                   scene(k, "cbfvo", SC_QP, 2), scene(k, "cbfvo", SC_QP, 3),
                   fb("min h_c [m]"), scene(k, "cbfvo", "min h_c [m]"),
                   fb("success", 0), scene(k, "cbfvo", "success", 0)))


def rob(level_section: str, method: str, scene_: str, level: str, piece: int, part=None) -> Cell:
    return Cell(level, {"method": method, "scene": scene_}, section=f"### {level_section}",
                piece=(" / ", piece), part=part)


def rob_sum(pert: str, method: str, piece: int) -> Cell:
    return Cell(f"{method}: zero contacts up to / first contact at", {"perturbation": pert},
                section="Largest level", piece=(" / ", piece), part=0)


def cars_row(vehicle: str, n: int) -> tuple:
    w = {"vehicle": vehicle, "N": str(n)}
    return (Cell("S.R.", w), Cell("contact events / run", w), Cell("episode time (s)", w),
            Cell("min clearance (m), min / mean", w, part=0), Cell("QP failures (total)", w))


def library_row(name: str) -> tuple:
    return (scene(name, "cbfvo", "success"), scene(name, "cbfvo+deadlock", "success"),
            scene(name, "cbfvo", "agent-agent contacts (runs)", part=0),
            scene(name, "cbfvo", "agent-obstacle contacts (runs)", part=0),
            scene(name, "rvo", "success"))


def bench(n: int, col: str, part=0) -> Cell:
    return Cell(col, {"N": str(n)}, part=part, src="results/bench.md")


def scale(scene_: str, method: str, col: str, part=0, fmt=None) -> Cell:
    return Cell(col, {"scene": scene_, "method": method}, part=part, fmt=fmt,
                src="results/scale_runs.md")


# ---------------------------------------------------------------------------
# The figures. Each entry: doc, snippet ("{}" = a quoted value), results file,
# one locator per value.

TB, TO, B = "results/table.md", "results/table_ours.md", "docs/baselines.md"
ST, SJ = "sim time (s)", "jerk² (m²/s⁶)"
PT, PC = "paper sim time (s)", "paper collisions"
CO, SR, QF, CU = "collisions", "S.R.", "QP fail", "compute (µs/agent-step)"
S, G, SK, RB = "docs/safety.md", "results/guarantee_line.md", "results/soak.md", "results/robustness.md"
V, O, SC, RD = "docs/vehicles.md", "docs/obstacles.md", "docs/scale.md", "docs/rendering.md"
LV = ("position_noise", "velocity_noise", "delay_steps", "disturbance_force", "mass_scale")
QUIET = "Re-measured on a quiet machine"
RR = "results/README.md"


def _pct(setting: str, fn) -> Calc:
    def calc(r):
        v = [abs(float(TOKEN.findall(x["Δ time"])[0])) for x in r.rows(has=("Δ time",))
             if x["setting"].startswith(setting)]
        return fn(v)
    return Calc(calc, f"|Δ time| of the {setting} rows", src=TO)


def _soak(row: str, col: str, part=None, fmt=None) -> Cell:
    return Cell(col, {"runs": row}, part=part, fmt=fmt)


def _coop(col, part=None, fmt=None):
    return _soak("cooperative (no passive agents)", col, part, fmt)


def _pas(col, part=None, fmt=None):
    return _soak("with passive agents", col, part, fmt)


_SOAK_ROW = "| {} | {} | {} | {} ({}) | {} ({}) | {} / {} | {} / {} | {} |"


def _soak_row(f) -> tuple:
    return (f("count"), Match(r"\*\*Crashes: (\d+)\*\*"), f("contacts (runs)", 0),
            f("contacts (runs)", 1), f("QP failures (runs)", 0), f("QP failures (runs)", 1),
            f("relaxed / brake fallback steps", 0), f("relaxed / brake fallback steps", 1),
            f("worst min clearance agents / discs [m]", 0),
            f("worst min clearance agents / discs [m]", 1),
            f("min h_c [m] (runs < 0)", 0, ".3f"))


def _rob_row(label: str, levels: str, pert: str) -> Figure:
    return Figure(S, f"| {label} | {levels} | {{}} / {{}} | {{}} / {{}} | {{}} / {{}} |", RB,
                  tuple(rob_sum(pert, m, k) for m in ("cbfvo", "orca", "rvo") for k in (0, 1)))


# docs/baselines.md, "Two readings": cells of results/baseline_readings.md.
BRR = "results/baseline_readings.md"


def br(setting: str, n: int, overlap: str, col: str, part=None, method: str = "vo") -> Cell:
    return Cell(col, {"setting": setting, "N": str(n), "method": method, "overlap": overlap},
                section="## VO and RVO", part=part, src=BRR)


def bo(n: int, combine: str, col: str, part=None) -> Cell:
    return Cell(col, {"N": str(n), "combine": combine}, section="## OVVO", part=part, src=BRR)


def br_all(method: str, col: str) -> Calc:
    return Calc(lambda r: same(x[col] for x in r.rows("## VO and RVO", (col,))
                               if x["method"] == method),
                f"{method} {col!r}, equal in every row", src=BRR)


def _br_rows() -> list[Figure]:
    vo = [Figure(B, f"| {s} | {n} | {{}} | {{}} | {{}} | {{}} | {{}} | {{}} |", BRR,
                 (br(s, n, "all", "contacts / run"), br(s, n, "approaching", "contacts / run"),
                  br(s, n, "all", "paper collisions"), br(s, n, "all", "episode time (s)"),
                  br(s, n, "approaching", "episode time (s)"), br(s, n, "all", "paper sim time (s)")))
          for s in ("code", "paper") for n in (8, 12)]
    ovvo = [Figure(B, f"| {n} | {c} | {{}} | {{}} | {{}} | {{}} | {{}} | {{}} | {{}} |", BRR,
                   (bo(n, c, "S.R."), bo(n, c, "deadlock runs"), bo(n, c, "stalled runs (agents)", 1),
                    bo(n, c, "contacts / run"), bo(n, c, "min clearance (m)"), bo(n, c, "paper S.R."),
                    bo(n, c, "paper collisions")))
            for n in (8, 12) for c in ("sum", "max")]
    return vo + ovvo + [
        Figure(B, "circle swap, seeds 0-{}, N = 8 and 12", BRR, (Match(r"seeds 0-(\d+) per row"),)),
        Figure(B, "VO's S.R. is {} in every row of both readings.", BRR, (br_all("vo", "S.R."),)),
        Figure(B, "identical under both ({} of {} runs)", BRR,
               (Match(r"rvo (\d+) of (\d+)", 1), Match(r"rvo (\d+) of (\d+)", 2))),
        Figure(B, "(smallest true gap {} m, the inflation margin, in every RVO row)", BRR,
               (br_all("rvo", "min clearance (m)"),)),
        Figure(B, "N = 8 goes from {} to {} per run (paper {}), N = 12 from {} to {} (paper {}).",
               BRR, (br("code", 8, "all", "contacts / run", 0),
                     br("code", 8, "approaching", "contacts / run", 0),
                     br("code", 8, "all", "paper collisions"),
                     br("code", 12, "all", "contacts / run", 0),
                     br("code", 12, "approaching", "contacts / run", 0),
                     br("code", 12, "all", "paper collisions"))),
        Figure(B, "cuts the contacts to {} (N = 8) and {} (N = 12) per run, still far above the "
                  "paper's {} and {} collisions.", BRR,
               (br("paper", 8, "approaching", "contacts / run", 0),
                br("paper", 12, "approaching", "contacts / run", 0),
                br("paper", 8, "all", "paper collisions", 0),
                br("paper", 12, "all", "paper collisions", 0))),
        Figure(B, "deadlocks at N = 8 ({} runs to {}), lets agents come within {} m instead of {} m "
                  "and leaves {} stalled agents instead of {}, but only {} run succeeds, at {} s "
                  "(paper S.R. {} at {} s), and no run has a contact (paper {} per run).", BRR,
               (bo(8, "sum", "deadlock runs"), bo(8, "max", "deadlock runs"),
                bo(8, "max", "min clearance (m)"), bo(8, "sum", "min clearance (m)"),
                bo(8, "max", "stalled runs (agents)", 1), bo(8, "sum", "stalled runs (agents)", 1),
                Calc(lambda r: (lambda m: {"1": "one"}.get(m.group(1), m.group(1)) if m else "none")(
                    re.search(r"success (\d+)", bo(8, "max", "outcomes").find(r))),
                    "successes among the outcomes of OVVO max, N = 8", src=BRR),
                bo(8, "max", "episode time (s)", 0), bo(8, "max", "paper S.R."),
                bo(8, "max", "paper sim time (s)", 0), bo(8, "max", "paper collisions", 0))),
    ]



def _whole_step_ms(r) -> float:
    """bench_10k.md's N = 10 000 step: exact controller (us/agent-step x 10 000
    / 1000) + mj_step + contact monitor, in [ms]."""
    def cell(col):
        return float(r.cell(col, {"N": "10000"}))
    return cell("ctrl mean, exact") * 10 + cell("mj_step [ms/step]") + \
        cell("ContactMonitor [ms/step]")

MEDIA = "results/media.md"
_VERB = {"success": "succeeds", "deadlock": "deadlocks", "timeout": "times out"}


def media(video: str, col: str, part=None, fmt=None) -> Cell:
    """A cell of results/media.md (the README's videos)."""
    return Cell(col, {"video": video}, part=part, fmt=fmt, src=MEDIA)


def media_verb(video: str) -> Calc:
    return Calc(lambda r: _VERB.get(r.cell("outcome", {"video": video}), "?"),
                f"{video}'s outcome as a verb", src=MEDIA)


_DEFAULT_ROW = (r"\| default episode \(stops at goal, [\d.]+ s\) \| (\d+) \| ([\d.]+) \| "
                r"([\d.]+) \| ([\d.]+) \|")
_L3 = "L3:"


def _pillars_piqp_runs(r):
    """results/README.md: pillars' PIQP ratios to circle12 over the six runs of
    `scripts/bench.py` on 2026-12-18 (the 01c43a4 entry)."""
    m = re.search(r"Pillars with PIQP was ([\d.,\sand]+?) times circle12 across those runs",
                  r.text)
    return [float(x) for x in re.findall(r"\d+\.\d+", m.group(1))] if m else []


FIGURES: list[Figure] = [
    # README.md
    Figure("README.md", "[doorway](docs/media/doorway.mp4) (it {} on the {} machine that rendered it; "
           "[with the deadlock scheme](docs/media/doorway_deadlock.mp4) it {})", MEDIA,
           (media_verb("doorway"), Match(r"CPU: (\w+)"), media_verb("doorway_deadlock"))),
    # docs/obstacles.md: the videos
    Figure(O, "On the {} machine that rendered the videos the run ends in a {}: an agent stalls from "
           "t = {} s, and at {} s one agent is still {} m from its goal ({} / {} contacts between "
           "agents / with the wall).", MEDIA,
           (Match(r"CPU: (\w+)"), media("doorway", "outcome"), media("doorway", "how it ended", 4),
            media("doorway", "simulated [s]", fmt="r0"), media("doorway", "how it ended", -3),
            media("doorway", "contacts (agents / obstacles)", 0),
            media("doorway", "contacts (agents / obstacles)", 1))),
    Figure(O, "[doorway with the deadlock scheme](media/doorway_deadlock.mp4): {} at {} s ({} / {} "
           "contacts;", MEDIA,
           (media("doorway_deadlock", "outcome"), media("doorway_deadlock", "episode time [s]"),
            media("doorway_deadlock", "contacts (agents / obstacles)", 0),
            media("doorway_deadlock", "contacts (agents / obstacles)", 1))),
    Figure(O, "opposing flows in a 3 m corridor ({} at {} s, {} / {} contacts)", MEDIA,
           (media("corridor", "outcome"), media("corridor", "episode time [s]"),
            media("corridor", "contacts (agents / obstacles)", 0),
            media("corridor", "contacts (agents / obstacles)", 1))),
    Figure(O, "over {} jittered seeds plain CBF-VO succeeds in {} (`results/scenes.md`",
           "results/scenes.md", (Match(r"(\d+) seeds per cell"), Calc(lambda r: r.cell("success", {"scene": "doorway",
                                                                   "method": "cbfvo"}).split("/")[0],
                                      "doorway cbfvo successes"),)),
    Figure("README.md", "In short: in the {}\ncooperative soak runs the only failed exact QP", SK,
           (_coop("count"),)),
    Figure("README.md", "swap (10 seeds) the only QP failures, {}, are certified conflicts", TO,
           (Cell("QP failures (total)", {"setting": "code (dt 0.05 s, α_vo 100)", "N": "12"}),)),
    Figure("README.md", "neighbours, so all {} runs hold by construction", JOINT,
           (sj("code", 12, "joint", "runs by construction", 0),)),
    # docs/baselines.md
    Figure(B, "position error\"; its VO/RVO times at N = 2 ({}–{} s) match", TB,
           (Calc(lambda r: f"{min(float(T('code', 2, m, PT).find(r)) for m in ('vo', 'rvo')):.1f}",
                 "min paper sim time of VO, RVO at N = 2", src=TB),
            Calc(lambda r: f"{max(float(T('code', 2, m, PT).find(r)) for m in ('vo', 'rvo')):.1f}",
                 "max paper sim time of VO, RVO at N = 2", src=TB))),
    Figure(B, "# {} runs, 10 seeds; {} s from scratch on 2 cores", TB,
           (Match(r"\n(\d+) runs \("), Match(r"wall time of this call (\d+) s"))),
    Figure(B, "ran all {} runs from scratch in **{} s wall**", TB,
           (Match(r"\n(\d+) runs \("), Match(r"wall time of this call (\d+) s"))),
    Figure(B, "**CBF-VO**: S.R. {} and {} MuJoCo contacts in every row of both settings ({} runs).",
           TB, (Calc(lambda r: same(x[SR] for x in r.rows(has=(SR,)) if x["method"] == "cbfvo (Ours)"),
                     "S.R. of every cbfvo row"),
                Calc(lambda r: same(fmt_value(TOKEN.findall(x[CO])[0], "r1") for x in r.rows(has=(CO,))
                                    if x["method"] == "cbfvo (Ours)"), "collisions of every cbfvo row"),
                Calc(lambda r: sum(int(x["runs"]) for x in r.rows(has=("runs",))
                                   if x["method"] == "cbfvo (Ours)"), "runs of the cbfvo rows"))),
    Figure(B, "Episode times, `code`: {} / {} / {} / {} s for N = 2 / 4 / 8 / 12 "
              "(paper {} / {} / {} / {}: {}–{} % faster); `paper`: {} / {} / {} / {} s "
              "(N = 12 is {} % slower,", TB,
           tuple(T("code", n, "cbfvo", ST) for n in (2, 4, 8, 12))
           + tuple(T("code", n, "cbfvo", PT) for n in (2, 4, 8, 12))
           + (_pct("code", lambda v: f"{min(v):g}"), _pct("code", lambda v: f"{max(v):g}"))
           + tuple(T("paper", n, "cbfvo", ST) for n in (2, 4, 8)) + (T("paper", 12, "cbfvo", ST, None),)
           + (Cell("Δ time", {"setting": "paper (dt 0.01 s, α_vo 10)", "N": "12"}, part=0,
                   fmt="r0", src=TO),)),
    Figure(B, "(`code`: {} / {} / {} / {} s vs {} / {} / {} / {}), but far more collisions: "
              "{} / {} / {} / {} contact onsets per run (paper {} / {} / {} / {});", TB,
           tuple(T("code", n, "vo", c) for c in (ST, PT) for n in (2, 4, 8, 12))
           + tuple(T("code", n, "vo", CO, fmt="r1") for n in (2, 4, 8, 12))
           + tuple(T("code", n, "vo", PC, fmt=f) for n, f in zip((2, 4, 8, 12), ("r1", "r1", ".1f", ".1f")))),
    Figure(B, "At `paper` it is worse ({} / {} / {} onsets).", TB,
           tuple(T("paper", n, "vo", CO, fmt="r0") for n in (4, 8, 12))),
    Figure(B, "(paper: {} at N = 12). Times agree at N = 2, 4 ({} / {} s vs {} / {}) and are "
              "slower at N = 8, 12 ({} / {} s vs {} / {}, about {} %).", TB,
           (T("code", 12, "rvo", PC, fmt="r1"),)
           + tuple(T("code", n, "rvo", c) for ns in ((2, 4), (8, 12)) for c in (ST, PT) for n in ns)
           + (Calc(lambda r: fmt_value(str(100 * (sum(float(T("code", n, "rvo", ST).find(r))
                                                      / float(T("code", n, "rvo", PT).find(r))
                                                      for n in (8, 12)) / 2 - 1)), "r0"),
                   "mean RVO time / paper time - 1 at N = 8, 12, %"),)),
    Figure(B, "at `code` it stops on an infeasible QP at t = {} s (the second step)", TB,
           (all_n("code", "hvo", ST),)),
    Figure(B, "N = 2 S.R. {} ({} s vs {}), N = 4 S.R. {} (paper {}), N = 8, 12 S.R. {}, "
              "stopped at {} / {} s (paper {} / {} s;", TB,
           (T("paper", 2, "hvo", SR, None), T("paper", 2, "hvo", ST), T("paper", 2, "hvo", PT),
            T("paper", 4, "hvo", SR, None), T("paper", 4, "hvo", "paper S.R.", None),
            all_n("paper", "hvo", SR, ns=(8, 12)), T("paper", 8, "hvo", ST), T("paper", 12, "hvo", ST),
            T("paper", 8, "hvo", PT), T("paper", 12, "hvo", PT))),
    Figure(B, "N = 2 agrees (S.R. {}, {} s vs {}); N = 4 S.R. {} but slower ({} s vs {}); "
              "N = 8, 12 S.R. {} like or worse than the paper ({} / {})", TB,
           (T("code", 2, "ovvo", SR, None), T("code", 2, "ovvo", ST), T("code", 2, "ovvo", PT),
            T("code", 4, "ovvo", SR, None), T("code", 4, "ovvo", ST, None),
            T("code", 4, "ovvo", PT, None), all_n("code", "ovvo", SR, ns=(8, 12)),
            T("code", 8, "ovvo", "paper S.R.", None), T("code", 12, "ovvo", "paper S.R.", None))),
    Figure(B, "(all {} runs; smallest surface gaps {} m at N = 8 and {} m at N = 12, {} contacts) "
              "where the paper's fail by collisions ({} / {}).", TB,
           (Calc(lambda r: sum(int(T("code", n, "ovvo", "deadlocks").find(r)) for n in (8, 12)),
                 "deadlocks of OVVO at N = 8, 12"),
            T("code", 8, "ovvo", "min clearance (m)", fmt="r1"),
            T("code", 12, "ovvo", "min clearance (m)", fmt="r1"),
            all_n("code", "ovvo", CO, fmt="r1", ns=(8, 12)),
            T("code", 8, "ovvo", PC, fmt="r1"), T("code", 12, "ovvo", PC, fmt="r1"))),
    Figure(B, "S.R. {} / {} / {} / {} and **{} contacts**\n  in every row; at N = 2 all {} runs "
              "deadlock head-on for a while (the two\n  agents brake and hold {} m apart", TB,
           tuple(T("code", n, "cbf", SR, None) for n in (2, 4, 8, 12))
           + (all_n("code", "cbf", CO, fmt="r1"), T("code", 2, "cbf", "deadlocks"),
              T("code", 2, "cbf", "min clearance (m)", fmt=".2f"))),
    Figure(B, "slide past). {} / {} / {} / {} failed exact QPs over 10 runs (CBF-VO:\n  "
              "{} / {} / {} / {}):", TB,
           tuple(T("code", n, m, QF) for m in ("cbf", "cbfvo") for n in (2, 4, 8, 12))),
    Figure(B, "QP failures over 10 runs, `code`: {} / {} / {} / {}, `paper`: {} / {} / {} / {}.",
           TB, tuple(T(st, n, "cbfvo", QF) for st in ("code", "paper") for n in (2, 4, 8, 12))),
    Figure(B, "**ORCA** (peer): N = 2 S.R. {} in {} s", TB,
           (T("code", 2, "orca", SR, None), T("code", 2, "orca", ST))),
    Figure(B, "**Computation**: CBF-VO {} µs per agent-step", TB, (t_range("code", "cbfvo", CU),)),
    Figure(B, "against {} (VO), {} (RVO), {} (OVVO): the QP", TB,
           tuple(t_range("code", m, CU) for m in ("vo", "rvo", "ovvo"))),
    Figure(B, "ORCA (C++) {} µs.", TB, (t_range("code", "orca", CU),)),
    Figure(B, "| `code` (dt 0.05, alpha_vo 100) | {} / {} / {} / {} | {} / {} / {} / {} | "
              "{} / {} / {} / {} |", TB,
           tuple(T("code", n, "cbfvo", SJ, fmt="r0") for n in (2, 4, 8, 12))
           + tuple(T("code", n, "vo", SJ, fmt=f) for n, f in zip((2, 4, 8, 12), ("r1", "r0", "r0", "r0")))
           + tuple(T("code", n, "rvo", SJ, fmt="r1") for n in (2, 4, 8, 12))),
    Figure(B, "| `paper` (dt 0.01, alpha_vo 10) | {} / {} / {} / {} | {} / {} / {} / {} | "
              "{} / {} / {} / {} |", TB,
           tuple(T("paper", n, m, SJ, fmt="r2") for m in ("cbfvo", "vo", "rvo") for n in (2, 4, 8, 12))),
    Figure(B, "(CBF-VO has {}x the squared jerk of VO and RVO at every N:", TB,
           (jerk_ratio("code", (2, 4, 8, 12), math.floor, math.ceil, False),)),
    Figure(B, "**supported in the paper's setting at N = 2, 4, 8** ({}x less than VO and RVO:", TB,
           (jerk_ratio("paper", (2, 4, 8), lambda x: fmt_value(str(x), "s2"),
                       lambda x: fmt_value(str(x), "s2"), True),)),
    Figure(B, "**but not at N = 12** ({} vs {} / {}, where CBF-VO also needs {} s on average).", TB,
           tuple(T("paper", 12, m, SJ, fmt="r2") for m in ("cbfvo", "vo", "rvo"))
           + (T("paper", 12, "cbfvo", ST),)),
    *_br_rows(),
    Figure(B, "at 20 (`alpha_vo dt` = 1) the input jerk drops only from {} to\n{} and QP failures "
              "rise from {} to {}; at 10 the jerk is {} but the episode\ntakes {} s instead of {} s.",
           "results/chatter.md",
           (Cell("input jerk² (m²/s⁶)", {"alpha_vo": "100"}), Cell("input jerk² (m²/s⁶)", {"alpha_vo": "20"}),
            Cell("QP failures (total)", {"alpha_vo": "100"}), Cell("QP failures (total)", {"alpha_vo": "20"}),
            Cell("input jerk² (m²/s⁶)", {"alpha_vo": "10"}),
            Cell("episode time (s)", {"alpha_vo": "10"}, part=0),
            Cell("episode time (s)", {"alpha_vo": "100"}, part=0))),
    Figure(B, "S.R. {} / {}\nat N = 2, {} / {} at N = 4 (paper {}), and at N = 8, 12 both stop on an\n"
              "infeasible QP at {} / {} s", BRR,
           (Cell("S.R.", {"N": "2", "method": "hvo"}), Cell("S.R.", {"N": "2", "method": "hvo_all"}),
            Cell("S.R.", {"N": "4", "method": "hvo"}), Cell("S.R.", {"N": "4", "method": "hvo_all"}),
            Cell("paper S.R.", {"N": "4", "method": "hvo"}),
            Cell("sim time (s)", {"N": "8", "method": "hvo_all"}, part=0),
            Cell("sim time (s)", {"N": "12", "method": "hvo_all"}, part=0))),
    Figure(S, "bicycle N = 2 / 4 / 8:\n{} / {} / {} with `\"stopping\"` against {} / {} / {} with "
              "`\"continuous\"`;\nwheeled car: {} / {} / {} against {} / {} / {}.",
           "results/table_cars.md",
           tuple(Cell("QP failures (total)", {"vehicle": v, "N": str(n)}, src=src)
                 for v in ("bicycle", "ackermann")
                 for src in ("results/table_cars_stopping.md", "results/table_cars.md")
                 for n in (2, 4, 8))),
    Figure(S, "With `\"stopping\"` the bicycle N = 8 row has S.R. {} and\n{} contact events per run,",
           "results/table_cars_stopping.md",
           (Cell("S.R.", {"vehicle": "bicycle", "N": "8"}),
            Cell("contact events / run", {"vehicle": "bicycle", "N": "8"}, part=0, fmt="r2"))),
    *[Figure(S, f"| {v} | {n} | {{}} / {{}} | {{}} | {{}} / {{}} | {{}} | {{}} |",
             "results/table_cars_sampled.md",
             (Cell("S.R.", {"vehicle": v, "N": str(n)}),
              Cell("S.R.", {"vehicle": v, "N": str(n)}, src="results/table_cars.md"),
              Cell("contact events / run", {"vehicle": v, "N": str(n)}, part=0, fmt="r2"),
              Cell("QP failures (total)", {"vehicle": v, "N": str(n)}),
              Cell("QP failures (total)", {"vehicle": v, "N": str(n)}, src="results/table_cars.md"),
              Cell("QP conflicts", {"vehicle": v, "N": str(n)}),
              Cell("min h_c (m)", {"vehicle": v, "N": str(n)})))
      for v in ("bicycle", "ackermann") for n in (2, 4, 8)],
    Figure("docs/deadlock.md", "take longer: `circle16_r3-paper` mean episode {} s against {} s,\n"
           "`circle32_r6-paper` {} s against {} s", "results/hard.md",
           tuple(Cell("episode time [s] mean (max)", {"row": r, "method": m}, part=0, src=src)
                 for r in ("circle16_r3-paper", "circle32_r6-paper")
                 for m, src in (("cbfvo+deadlock", None),
                                ("cbfvo+deadlock+noyield", "results/hard_noyield.md")))),
    Figure("docs/deadlock.md", "`random20`\ngoes from {} to {} (seeds", "results/hard.md",
           (Cell("success", {"row": "random20", "method": "cbfvo+deadlock+noyield"},
                 src="results/hard_noyield.md"),
            Cell("success", {"row": "random20", "method": "cbfvo+deadlock"}))),
    Figure("docs/deadlock.md", "reaches every goal in {} runs and with yielding in {}. The",
           "results/random20_seeds40.md",
           (Cell("success", {"row": "random20", "method": "cbfvo+deadlock+noyield"}),
            Cell("success", {"row": "random20", "method": "cbfvo+deadlock"}))),
    Figure("docs/deadlock.md", "run) the default reaches every goal in {} runs and the option in {}: the",
           "results/random20_ymove.md",
           (Cell("success", {"row": "random20", "method": "cbfvo+deadlock"}),
            Cell("success", {"row": "random20", "method": "cbfvo+deadlock+ymove"}))),
    Figure("docs/deadlock.md", "speed trigger reaches every goal in {} runs, the progress trigger in {}\n(it",
           "results/random20_trigger.md",
           (Cell("success", {"row": "random20", "method": "cbfvo+deadlock"}),
            Cell("success", {"row": "random20", "method": "cbfvo+deadlock+progress"}))),
    Figure("README.md", "`controller_setup_s` of `metrics.json` was {} s for circle12 and {} s for\n"
           "sphere16 (a", "results/compile_time.md",
           (Cell("setup, cold [s]", {"scene": "circle12"}),
            Cell("setup, cold [s]", {"scene": "sphere16"}))),
    Figure("README.md", "controller is built ({} s), never", "results/compile_time.md",
           (Cell("setup, warm [s]", {"scene": "circle12"}),)),
    Figure("docs/scale.md", "was {} s for circle12 and {} s for sphere16 (`results/compile_time.md`",
           "results/compile_time.md",
           (Cell("setup, cold [s]", {"scene": "circle12"}),
            Cell("setup, cold [s]", {"scene": "sphere16"}))),
    Figure("docs/scale.md", "loads them when it is built ({} s, `controller_setup_s`",
           "results/compile_time.md", (Cell("setup, warm [s]", {"scene": "circle12"}),)),
    Figure("docs/scale.md", "| exact solver: {} s wall ({} s simulated, {} contacts); PIQP: {} s wall "
           "({} s, {} contacts) |", "results/episode_wall.md",
           tuple(Cell(col, {"scene": "crossing1000", "solver": solver})
                 for solver in ("exact", "piqp")
                 for col in ("wall [s]", "simulated [s]", "MuJoCo contacts"))),
    Figure("docs/api.md", "| without filter | {} | {} | {} | - | - | - | {} |",
           "results/filter_greedy.md",
           tuple(Cell(col, {"circle12, greedy nominal, 10 seeds": "without filter"})
                 for col in ("contacts (total)", "runs with contacts", "success",
                             "mean episode time [s]"))),
    *[Figure("docs/api.md", f"| with {m} filter | {{}} | {{}} | {{}} | {{}} | {{}} / {{}} "
             "| {} ({}) | {} |", "results/filter_greedy.md",
             tuple(Cell(col, {"circle12, greedy nominal, 10 seeds": f"with {m} filter"})
                   for col in ("contacts (total)", "runs with contacts", "success",
                               "mean correction [m/s^2]"))
             + tuple(Cell("fallbacks / agent-steps",
                          {"circle12, greedy nominal, 10 seeds": f"with {m} filter"},
                          piece=(" / ", k)) for k in (0, 1))
             + tuple(Cell("QP failures (solved jointly)",
                          {"circle12, greedy nominal, 10 seeds": f"with {m} filter"}, part=k)
                     for k in (0, 1))
             + (Cell("mean episode time [s]",
                     {"circle12, greedy nominal, 10 seeds": f"with {m} filter"}),))
      for m in ("cbfvo", "cbf", "hvo")],
    *[Figure("docs/deadlock.md", f"| {c} | {s} | {{}} | {{}} | {{}} | {{}} | {{}} |",
             "results/deadlock.md",
             (Cell("success", w), Cell("contacts (runs)", w, part=0),
              Cell("stalled agents (runs) / at end", w, piece=(" / ", 1)),
              Cell("QP failures (runs)", w, part=0), Cell("episode time mean [s]", w)))
      for c in ("doorway", "doorway_narrow", "circle16_r3-paper", "cross4_fast")
      for s in ("none", "symmetry/speed", "symmetry/progress", "right_hand")
      for w in [{"scene": c, "scheme": s}]],
    # docs/safety.md: the uneven split
    *[Figure(S, f"| {k} | {{}} / {{}} | {{}} / {{}} | {{}}/10 / {{}}/10 |", "results/scenes.md",
             (scene(k, "cbfvo", SC_QP, 0),
              Cell(SC_QP, {"scene": k, "method": "cbfvo"}, part=0, src="results/scenes_pinned.md"),
              scene(k, "cbfvo", "min h_c [m]"),
              Cell("min h_c [m]", {"scene": k, "method": "cbfvo"}, src="results/scenes_pinned.md"),
              scene(k, "cbfvo", "success", 0),
              Cell("success", {"scene": k, "method": "cbfvo"}, part=0,
                   src="results/scenes_pinned.md")))
      for k in ("doorway", "pillars", "crossing4", "doorway_narrow")],
    Figure(S, "doorway goals ({}/10 even and {}/10 uneven).", "results/scenes.md",
           (scene("doorway", "cbfvo+deadlock", "success", 0),
            Cell("success", {"scene": "doorway", "method": "cbfvo+deadlock"}, part=0,
                 src="results/scenes_pinned.md"))),
    # docs/safety.md: conflicts solved jointly
    *[sj_row(label, st, n) for label, st, ns in (("code", "code", (2, 4, 8, 12)),
                                                 ("paper", "paper", (2, 4, 8, 12)),
                                                 ("sphere (3-D)", "sphere", (8, 16, 32)))
      for n in ns],
    *[joint_scene_row(k) for k in ("doorway", "pillars", "crossing4", "doorway_narrow")],
    Figure(S, "the 140 cooperative runs have {} QP failure(s) either way; in the 60 with passive "
              "agents (which never brake, and whose starts may break `h_c(0) >= 0`) the relaxed "
              "fallback answers {} steps with the joint QP and {} without.", "results/soak.md",
           (Calc(lambda r: same([r.cell("QP failures (runs)",
                                        {"runs": "cooperative (no passive agents)"}).split()[0],
                                 Results(ROOT / "results/soak_fallback.md").cell(
                                     "QP failures (runs)",
                                     {"runs": "cooperative (no passive agents)"}).split()[0]]),
                 "cooperative QP failures, the same in soak.md and soak_fallback.md"),
            Cell("relaxed / brake fallback steps", {"runs": "with passive agents"}, part=0),
            Cell("relaxed / brake fallback steps", {"runs": "with passive agents"}, part=0,
                 src="results/soak_fallback.md"))),
    Figure(S, "the fallback acts only in doorway_narrow ({} answers; {} of the {} agents whose "
              "joint QP failed are certified infeasible) and in the row that keeps the "
              "previous reading of disc-car pairs, mixed_cars_discs-whole ({} answers; *Discs "
              "and cars*, above); mixed_cars_discs itself, with the shared barrier, has {} QP "
              "failures.", "results/hard.md",
           (Cell(HARD_FB, {"row": "doorway_narrow", "method": "cbfvo+deadlock"}, part=0),
            Cell(HARD_FB, {"row": "doorway_narrow", "method": "cbfvo+deadlock"}, part=2),
            Cell(HARD_FB, {"row": "doorway_narrow", "method": "cbfvo+deadlock"}, part=4),
            Cell(HARD_FB, {"row": "mixed_cars_discs-whole", "method": "cbfvo+deadlock"}, part=0),
            Cell("QP failures (runs)", {"row": "mixed_cars_discs", "method": "cbfvo+deadlock"},
                 part=0))),
    Figure(S, "`min h` stays at or above 0 (against {} m with each side taking the pair",
           "results/hard.md",
           (Cell("min h_c [m]", {"row": "mixed_cars_discs-whole", "method": "cbfvo+deadlock"}),)),
    *(Figure(S, f"| {label} | {{}}/10 | {{}} | {{}} ({{}}) | {{}} ({{}}) | {{}} of {{}} | {{}} | "
                "{} ({}) |", "results/hard.md",
             (Cell("success", {"row": row, "method": "cbfvo+deadlock"}, part=0),
              Calc(lambda r, row=row: str(sum(int(r.cell(c, {"row": row,
                                                               "method": "cbfvo+deadlock"}
                                                         ).split()[0])
                                               for c in ("agent-agent contacts (runs)",
                                                         "agent-obstacle contacts (runs)"))),
                   f"contacts of {row}, agents and obstacles"),
              Cell("QP failures (runs)", {"row": row, "method": "cbfvo+deadlock"}, part=0),
              Cell("QP failures (runs)", {"row": row, "method": "cbfvo+deadlock"}, part=1),
              Cell(HARD_FB, {"row": row, "method": "cbfvo+deadlock"}, part=0),
              Cell(HARD_FB, {"row": row, "method": "cbfvo+deadlock"}, part=1),
              Calc(lambda r, row=row: _certified(r, row, 2), f"certified conflicts of {row}"),
              Calc(lambda r, row=row: _certified(r, row, 4), f"failed joint QPs of {row}"),
              Cell("min h_c [m]", {"row": row, "method": "cbfvo+deadlock"}),
              Cell("episode time [s] mean (max)", {"row": row, "method": "cbfvo+deadlock"},
                   part=0),
              Cell("episode time [s] mean (max)", {"row": row, "method": "cbfvo+deadlock"},
                   part=1)))
      for label, row in (("shared (the default)", "mixed_cars_discs"),
                         ("whole", "mixed_cars_discs-whole"))),
    Figure(S, "Success is {}/10 in every row, and the\npaper-setting circles take {} s and {} s "
              "on average", "results/hard.md",
           (Calc(lambda r: same([x["success"].split("/")[0]
                                 for x in r.rows(has=("row", "method", "success"))
                                 if x["method"] == "cbfvo+deadlock"]),
                 "successes of every cbfvo+deadlock row (one common value)"),
            *(Cell("episode time [s] mean (max)", {"row": c, "method": "cbfvo+deadlock"}, part=0)
              for c in ("circle16_r3-paper", "circle32_r6-paper")))),
    Figure("docs/deadlock.md", "and `circle16_r3-paper`\nkeeps {} with yielding (the breaker alone: {});",
           "results/hard.md",
           (Cell("success", {"row": "circle16_r3-paper", "method": "cbfvo+deadlock"}),
            Cell("success", {"row": "circle16_r3-paper", "method": "cbfvo+deadlock+noyield"},
                 src="results/hard_noyield.md"))),
    Figure("docs/deadlock.md", "(`yield_room = false`, `results/circle16_room.md`) {} runs\n"
           "arrive, with the check (`results/hard.md`) {}; over random20's\n"
           "seeds 0-39 (`results/random20_room.md`, both in one run) the check reaches\n"
           "every goal in {} runs and the previous rule in {}.", "results/circle16_room.md",
           (Cell("success", {"row": "circle16_r3-paper", "method": "cbfvo+deadlock+noroom"}),
            Cell("success", {"row": "circle16_r3-paper", "method": "cbfvo+deadlock"},
                 src="results/hard.md"),
            Cell("success", {"row": "random20", "method": "cbfvo+deadlock"},
                 src="results/random20_room.md"),
            Cell("success", {"row": "random20", "method": "cbfvo+deadlock+noroom"},
                 src="results/random20_room.md"))),
    # docs/safety.md: after a conflict, the cluster's relaxed QP
    Figure(S, "deadlock scheme, `results/hard_fallback.md`): {} relaxed fallbacks and min `h_c` "
              "{} m with each agent's own QP, {} and {} m with the cluster's; success {}/10 with "
              "each.", "results/hard_fallback.md",
           (Cell(HARD_FB, {"row": "doorway_narrow", "method": "cbfvo+deadlock+peragent"}, part=0),
            Cell("min h_c [m]", {"row": "doorway_narrow", "method": "cbfvo+deadlock+peragent"}),
            Cell(HARD_FB, {"row": "doorway_narrow", "method": "cbfvo+deadlock"}, part=0),
            Cell("min h_c [m]", {"row": "doorway_narrow", "method": "cbfvo+deadlock"}),
            Calc(lambda r: same([r.cell("success", {"row": "doorway_narrow", "method": m}
                                        ).split("/")[0]
                                 for m in ("cbfvo+deadlock", "cbfvo+deadlock+peragent")]),
                 "doorway_narrow successes with either fallback (one common value)"))),
    Figure(S, "doorway_narrow had {} certified conflicts, min `h_c` {} m and {} MuJoCo contact "
              "with each agent's own QP (`results/shake_agent.md`), and {} conflicts, {} m and "
              "{} contacts with the cluster's (`results/shake.md`).", "results/shake.md",
           tuple(c for src in ("results/shake_agent.md", "results/shake.md") for c in (
               Cell("joint QPs failed / certified", {"scene": "doorway_narrow",
                                                     "nudge [m]": "1e-12"},
                    piece=("/", 1), src=src),
               Cell("min h_c [m]", {"scene": "doorway_narrow", "nudge [m]": "1e-12"},
                    src=src),
               Cell("contacts", {"scene": "doorway_narrow", "nudge [m]": "1e-12"}, src=src)))),
    Figure("README.md", "(`mjcbf/qp/farkas.py`; {} of {} such agents in `results/scenes.md`)",
           "results/scenes.md",
           (scene("doorway_narrow", "cbfvo", SC_QP, 4), scene("doorway_narrow", "cbfvo", SC_QP, 6))),
    Figure(S, "In `results/scenes.md` {} of the {} agents whose joint QP failed", "results/scenes.md",
           (scene("doorway_narrow", "cbfvo", SC_QP, 4), scene("doorway_narrow", "cbfvo", SC_QP, 6))),
    # docs/baselines.md: 3-D
    Figure("docs/baselines.md",
           "RVO succeeds with {} / {} / {} contacts at N = 8 / 16 / 32, VO succeeds with {} / {} / {} "
           "contacts in total, and OVVO deadlocks in {} / {} / {} runs", "results/table_3d.md",
           tuple(Cell("contacts (total)", {"N": n, "method": "rvo"}) for n in ("8", "16", "32"))
           + tuple(Cell("contacts (total)", {"N": n, "method": "vo"}) for n in ("8", "16", "32"))
           + tuple(Cell("outcomes", {"N": n, "method": "ovvo"}, part=1)
                   for n in ("8", "16", "32"))),
    # docs/scale.md: N = 10 000
    Figure("docs/scale.md", "1 run) | PIQP {} us, exact {} us per agent-step; exact / ORCA "
           "`doStep` {}; per step `mj_step` {} ms + contact monitor {} ms + exact controller ~{} ms; "
           "peak RSS {} MB |", "results/bench_10k.md",
           (Cell("ctrl mean [us/agent-step]", {"N": "10000"}),
            Cell("ctrl mean, exact", {"N": "10000"}),
            Cell("exact / ORCA", {"N": "10000"}),
            Cell("mj_step [ms/step]", {"N": "10000"}),
            Cell("ContactMonitor [ms/step]", {"N": "10000"}),
            Calc(lambda r: f"{float(r.cell('ctrl mean, exact', {'N': '10000'})) * 10:.0f}",
                 "exact us/agent-step x 10 000 agents / 1000"),
            Cell("peak RSS [MB]", {"N": "10000"}))),
    Figure("docs/scale.md", "building the world (`World(scene)`, `results/bench_10k.md`) | {} s |",
           "results/bench_10k.md", (Cell("World build [s]", {"N": "10000"}),)),
    Figure("docs/scale.md", "issue 17: exact <= 5 us: {};", "results/bench_10k.md",
           (Calc(lambda r: "met" if float(r.cell("ctrl mean, exact", {"N": "10000"})) <= 5.0
                 else "missed", "met if the exact controller at N = 10 000 <= 5 us/agent-step"),)),
    Figure("docs/scale.md", "a whole step <= 50 ms: {} (~{} ms: the sum of the three;",
           "results/bench_10k.md",
           (Calc(lambda r: "met" if _whole_step_ms(r) <= 50.0 else "missed",
                 "met if exact controller + mj_step + contact monitor <= 50 ms per step"),
            Calc(lambda r: f"{_whole_step_ms(r):.0f}",
                 "exact controller + mj_step + contact monitor, ms per step"))),
    Figure("docs/scale.md", "doorway / corridor / pillars | PIQP {} / {} / {}; exact with compiled "
                            "stretches (`mjcbf.run`) {} / {} / {}; exact a step at a time in Python "
                            "{} / {} / {} | issue", "results/bench.md",
           tuple(Cell("/ circle12", {"scene": sc, "solver": so})
                 for so in ("PIQP", "exact, stretches", "exact")
                 for sc in ("doorway", "corridor", "pillars"))),
    Figure("docs/scale.md", "issue target <= 1.5x with either solver: PIQP {} / {} / {}; exact with "
                            "compiled stretches {} / {} / {}, a step at a time in Python {} / {} / {} "
                            "(doorway / corridor / pillars;", "results/bench.md",
           tuple(Calc(lambda r, sc=sc, so=so: "met" if float(r.cell(
                      "/ circle12", {"scene": sc, "solver": so})) <= 1.5 else "missed",
                      f"met if {sc}'s {so} ratio to circle12 <= 1.5")
                 for so in ("PIQP", "exact, stretches", "exact")
                 for sc in ("doorway", "corridor", "pillars"))),
    Figure("docs/scale.md", "a step at a time,\nits steps with a failed QP took {} % of its "
                            "controller time)", "results/bench.md",
           (Calc(lambda r: r.cell("steps with a failed QP (their share of the controller time)",
                                  {"scene": "doorway", "solver": "exact"}).split("(")[1].split()[0],
                 "doorway's exact-solver share of controller time in steps with a failed QP"),)),
    Figure("docs/vehicles.md", "With them cars8 takes {} us per agent-step with PIQP and {} with "
                               "the exact solver, ackermann8 {} and {} (`results/bench.md`; "
                               "circle12 {} and {} in the same process)", "results/bench.md",
           tuple(Cell("ctrl mean [us/agent-step]", {"scene": sc, "solver": so},
                      section="## Car scenes beside circle12")
                 for sc in ("cars8", "ackermann8", "circle12") for so in ("PIQP", "exact"))),
    Figure("docs/vehicles.md", "in the same process), and quad16 {} and {} (its section's "
                               "circle12: {} and {}).", "results/bench.md",
           tuple(Cell("ctrl mean [us/agent-step]", {"scene": sc, "solver": so},
                      section="## 3-D scenes beside circle12")
                 for sc in ("quad16", "circle12") for so in ("PIQP", "exact"))),
    # docs/scale.md: results/overhead.md
    *(Figure("docs/scale.md", f"| {row} | {{}} | {{}} | {{}} | {{}} |", "results/overhead.md",
             tuple(Cell(col, {"scene": sc}) for sc in ("circle12", "doorway", "corridor",
                                                         "pillars")))
      for row, col in (("run loop: controller", "run loop: controller"),
                       ("of it the kernel call", "of it the kernel call"),
                       ("`mjcbf.run`, compiled stretches", "mjcbf.run, stretches: controller"),
                       ("compiled loop: controller", "compiled loop: controller"))),
    Figure("docs/scale.md", "In the run loop the obstacle scenes take {} / {} / {} times circle12's",
           "results/overhead.md", tuple(Cell("/ circle12 (run loop)", {"scene": sc})
                                        for sc in ("doorway", "corridor", "pillars"))),
    Figure("docs/scale.md", "(doorway / corridor / pillars), in the compiled loop\n{} / {} / {} (same order).",
           "results/overhead.md", tuple(Cell("/ circle12 (compiled loop)", {"scene": sc})
                                        for sc in ("doorway", "corridor", "pillars"))),
    Figure("docs/scale.md", "same process: {}x\nin the run loop, {}x in the compiled loop.",
           "results/overhead.md", (Match(r"run loop (\S+)x, mjcbf\.run"),
                                   Match(r"compiled loop (\S+)x\.\s*$"))),
    Figure("docs/scale.md", "statistics and final state; {} of {} scenes the same);",
           "results/stretch_check.md", (Match(r"\*\*(\d+) of \d+ scenes the same"),
                                        Match(r"\*\*\d+ of (\d+) scenes the same"))),
    Figure("docs/scale.md", "every step by the replay's mean difference. Success and MuJoCo contacts are\n"
           "the same with either solver in {} of {} scenes, and no run of the table has a\n"
           "contact ({} in {} runs). On identical states both solvers' QPs fail at as many\n"
           "steps in {} of {} scenes. The fuller outcome (QP failures, fallbacks, joint\n"
           "QPs too) is the same in {} of {};", "results/solver_runs.md",
           (Match(r"either solver: (\d+) of \d+\s+scenes; MuJoCo"),
            Match(r"either solver: \d+ of (\d+)\s+scenes; MuJoCo"),
            Match(r"runs of the table: (\d+)\."), Match(r"contacts in all (\d+) runs"),
            Match(r"as many steps in (\d+) of \d+"), Match(r"as many steps in \d+ of (\d+)"),
            Match(r"joint QPs\) the same with either solver: (\d+) of"),
            Match(r"joint QPs\) the same with either solver: \d+ of (\d+)"))),
    Figure("docs/scale.md", "its outcome in {} of those {}).", "results/solver_runs.md",
           (Match(r"changes its outcome in (\d+) of \d+"),
            Match(r"changes its outcome in \d+ of (\d+)"))),
    Figure("docs/scale.md", "most the perturbed run's in {} of {} scenes, and at most the larger of the\n"
           "perturbed and the accurate run's (the default PIQP run's own error,\n"
           "amplified) in {} of {}; the exact run is closer to the accurate PIQP run\n"
           "than to the default one in {} of {}.", "results/solver_runs.md",
           (Match(r"within the perturbed run's in (\d+) of \d+"),
            Match(r"within the perturbed run's in \d+ of (\d+)"),
            Match(r"PIQP run's gap\) in (\d+) of \d+"),
            Match(r"PIQP run's gap\) in \d+ of (\d+)"),
            Match(r"than to the default one in (\d+) of \d+"),
            Match(r"than to the default one in \d+ of (\d+)"))),
    Figure("docs/scale.md", "does, at each of the three distances, in {} of {} scenes, at the same "
           "recorded times in {}; at 1e-6 m alone, no sooner in {} of {}. Its", "results/solver_runs.md",
           (Match(r"at each distance, in (\d+) of \d+"), Match(r"at each distance, in \d+ of (\d+)"),
            Match(r"at the same recorded times in (\d+);"), Match(r"m alone in (\d+) /"),
            Match(r"at each distance, in \d+ of (\d+)"))),
    Figure("docs/scale.md", "is sooner, it is by at most {} s in {} of the {} scenes; "
           "hard/mixed_cars_discs leaves 1 cm at {} s against the accurate run's {} s.",
           "results/solver_runs.md",
           (Calc(lambda r: f"{_sooner(r)[-2]:.2f}", "the second-largest of the sooner rows' "
                 "largest lead (accurate minus exact leaving PIQP)"),
            Calc(lambda r: str(len(_sooner(r)) - 1), "the sooner rows but the largest"),
            Calc(lambda r: str(len(_sooner(r))), "rows where the exact run leaves sooner"),
            Cell("exact leaves PIQP [s] (1e-06 / 0.0001 / 0.01 m)",
                 {"scene": "hard/mixed_cars_discs"}, piece=(" / ", 2)),
            Cell("accurate leaves PIQP [s]", {"scene": "hard/mixed_cars_discs"},
                 piece=(" / ", 2)))),
    Figure("docs/scale.md", "stays\nwith the accurate PIQP run at least as long as either stays with the "
           "default\none in {} of {}. In circle12 the runs part from 1e-6 m at {} s to 1 cm at\n{} s:",
           "results/solver_runs.md",
           (Match(r"either stays with the default one in (\d+) of \d+"),
            Match(r"either stays with the default one in \d+ of (\d+)"),
            Cell("exact leaves PIQP [s] (1e-06 / 0.0001 / 0.01 m)", {"scene": "circle12"},
                 piece=(" / ", 0)),
            Cell("exact leaves PIQP [s] (1e-06 / 0.0001 / 0.01 m)", {"scene": "circle12"},
                 piece=(" / ", 2)))),
    Figure("docs/scale.md", "circle12's setup {} s cold with the exact solver,\nagainst {} s with PIQP",
           "results/compile_time.md",
           (Cell("setup, cold [s]", {"scene": "circle12 (exact solver)"}),
            Cell("setup, cold [s]", {"scene": "circle12"}))),
    Figure("docs/scale.md", "that gives circle12 {} us\nper agent-step with the exact solver, {}x ORCA's",
           "results/bench.md", (Match(r"N = 12: (\S+) us/agent-step, \S+x ORCA"),
                                Match(r"N = 12: \S+ us/agent-step, (\S+)x ORCA"))),
    Figure("docs/scale.md", "and the obstacle\nscenes {} / {} / {} times circle12's (doorway / corridor",
           "results/bench.md", tuple(Cell("/ circle12", {"scene": sc, "solver": "exact, stretches"})
                                     for sc in ("doorway", "corridor", "pillars"))),
    # docs/safety.md
    Figure(S, "head-on at a resting CBF-VO agent, {} cases", G, (guarantee("passive", "", "rows"),)),
    Figure(S, "**`h_c(0) >= 0`: no contact in every case ({} of {})**", G,
           (guarantee("passive", "+", "free"), guarantee("passive", "+", "rows"))),
    Figure(S, "(3 m/s from 6 m: {} QP failures, min clearance {} m)", G,
           (Cell("QP failures", {"speed w [m/s]": "3", "start distance [m]": "6"}),
            Cell("min clearance [m]", {"speed w [m/s]": "3", "start distance [m]": "6"}, fmt=".2f"))),
    Figure(S, "**`h_c(0) < 0`: contact in {} of {} cases.** The exception is 2 m/s from 3 m "
              "(`h_c(0)` = {} m, just inside the line)", G,
           (guarantee("passive", "-", "contact"), guarantee("passive", "-", "rows"),
            Cell("h_c(0) [m]", {"speed w [m/s]": "2", "start distance [m]": "3"}))),
    Figure(S, "inflation margin). Deeper inside, e.g. 2.5 m/s from 3 m (`h_c(0)` = {} m)", G,
           (Cell("h_c(0) [m]", {"speed w [m/s]": "2.5", "start distance [m]": "3"}),)),
    Figure(S, "as hard as the rows give, and the agent ends {} m clear (min `h_c`\n  {} m,", G,
           (Cell("min clearance [m]", {"speed w [m/s]": "2", "start distance [m]": "3"}, fmt=".2f"),
            Cell("min h_c [m]", {"speed w [m/s]": "2", "start distance [m]": "3"}))),
    Figure(S, "All {} cases with `h_c(0) > 0` had no contact and no QP failure. Of\nthe {} with "
              "`h_c(0) < 0`, {} had a contact; the fourth, at {} m, ended\n{} m clear.", G,
           (guarantee("disc", "+", "all_free"), guarantee("disc", "-", "rows"),
            guarantee("disc", "-", "contact"),
            Calc(lambda r: same(x["h_c(0) [m]"] for x in r.rows("static disc", ("h_c(0) [m]",))
                                if float(x["h_c(0) [m]"]) < 0 and x["contacts"] == "0"),
                 "h_c(0) of the disc rows with h_c(0) < 0 and no contact"),
            Calc(lambda r: same(x["min clearance [m]"]
                                for x in r.rows("static disc", ("h_c(0) [m]",))
                                if float(x["h_c(0) [m]"]) < 0 and x["contacts"] == "0"),
                 "min clearance of the disc rows with h_c(0) < 0 and no contact"))),
    Figure(S, "(2-core machine, {} s, commit {}):", SK,
           (Match(r"wall time (\d+) s"), Match(r"Code: commit (\w+)"))),
    Figure(S, _SOAK_ROW.replace("{}", "cooperative (no passive agents)", 1), SK, _soak_row(_coop)),
    Figure(S, _SOAK_ROW.replace("{}", "with passive agents", 1), SK, _soak_row(_pas)),
    Figure(S, "Of the {} contacts of the passive runs, {} are between two passive\nagents and {} "
              "between a passive agent and a static disc", SK,
           (_pas("contacts (runs)", 0), soak_explained("two passive agents"),
            soak_explained("static disc"))),
    Figure(S, "in {} runs one exact QP\nfailed", SK, (_coop("count"),)),
    Figure(S, "(`results/robustness.md`; {} runs,\n{} s in one sweep", RB,
           (Match(r"wall time \d+ s, (\d+) runs"), Match(r"wall time (\d+) s, \d+ runs"))),
    _rob_row("position noise [m]", "0.05, 0.1, 0.2", LV[0]),
    _rob_row("velocity noise [m/s]", "0.1, 0.2, 0.5", LV[1]),
    _rob_row("delay [steps of 0.05 s]", "2, 4, 8", LV[2]),
    _rob_row("disturbance force [N]", "0.25, 0.5, 1", LV[3]),
    _rob_row("mass scale [x]", "1.3, 2, 4", LV[4]),
    Figure(S, "CBF-VO keeps zero contacts through {} m position noise, {} m/s velocity noise, a {} s "
              "delay, {} N random forces", RB,
           (rob_sum(LV[0], "cbfvo", 0), rob_sum(LV[1], "cbfvo", 0),
            Calc(lambda r: fmt_value(str(0.05 * float(rob_sum(LV[2], "cbfvo", 0).find(r))), "r3"),
                 "cbfvo's zero-contact delay (steps) x 0.05 s"),
            rob_sum(LV[3], "cbfvo", 0))),
    Figure(S, "and a {}x mass error.", RB, (rob_sum(LV[4], "cbfvo", 0),)),
    Figure(S, "({} over the 10 unperturbed swap runs, {} at 0.2 m position noise)", RB,
           (rob(LV[0], "cbfvo", "circle12", "0", 3), rob(LV[0], "cbfvo", "circle12", "0.2", 3))),
    Figure(S, "(swap: {} of 10 at 0.2 m position noise, {} of 10 at an 8-step delay)", RB,
           (rob(LV[0], "cbfvo", "circle12", "0.2", 2, 0), rob(LV[2], "cbfvo", "circle12", "8", 2, 0))),
    Figure(S, "delay ({} contacts in {} of 10 swap runs); with the continuous row the largest", RB,
           (rob(LV[2], "cbfvo", "circle12", "8", 0, 0), rob(LV[2], "cbfvo", "circle12", "8", 0, 1))),
    Figure(S, "noise and delay did, from {} m, {} m/s and {} steps.", RB,
           tuple(rob_sum(p, "orca", 1) for p in LV[:3])),
    Figure(S, "except mass (first at {}x).", RB, (rob_sum(LV[4], "rvo", 1),)),
    # docs/vehicles.md
    *[Figure(V, f"| {v} | {n} | {{}} | {{}} | {{}} | {{}} | {{}} |", "results/table_cars.md",
             cars_row(v, n)) for v in ("bicycle", "ackermann") for n in (2, 4, 8)],
    Figure(V, "cars' exact QP failed {} times over the 10 runs (fallbacks by\nbraking: {};",
           "results/table_cars.md",
           (Cell("QP failures (total)", {"vehicle": "ackermann", "N": "8"}),
            Calc(lambda r: (lambda c: "none" if c == "0" else c)(
                TOKEN.findall(r.cell("fallbacks, relaxed / brake",
                                     {"vehicle": "ackermann", "N": "8"}))[1]),
                 "fallbacks, relaxed / brake: the brake count"))),
    # docs/obstacles.md
    Figure(O, "(2-core machine, {} s for the {} runs;", "results/scenes.md",
           (Match(r"Total wall time (\d+) s"),
            Calc(lambda r: len(r.rows(has=("scene", "method"))) * int(
                re.search(r"(\d+) seeds per cell", r.text).group(1)), "rows x seeds per cell"))),
    Figure(O, "| doorway | {} | **{}** | {} / {} | {} | {} (all with a deadlock spell) |",
           "results/scenes.md", library_row("doorway") + (scene("doorway", "orca", "success"),)),
    *[Figure(O, f"| {k} | {{}} | {{}} | {{}} / {{}} | {{}} | {{}} |", "results/scenes.md",
             library_row(k) + (scene(k, "orca", "success"),))
      for k in ("pillars", "crossing4", "passive_cross")],
    *[Figure(O, f"| {label} | {{}} | {{}} | {{}} / {{}} | {{}} ({{}} / {{}} contacts) | {{}} |",
             "results/scenes.md",
             library_row(k) + (scene(k, "rvo", "agent-agent contacts (runs)", 0),
                               scene(k, "rvo", "agent-obstacle contacts (runs)", 0),
                               scene(k, "orca", "success")))
      for k, label in (("corridor", "corridor"), ("overtake", "overtake"),
                       ("doorway_narrow", "doorway_narrow (extra stress case)"))],
    Figure(O, "(doorway: {} without it, {} with it, the slowest run arriving at {} s)",
           "results/scenes.md",
           (scene("doorway", "cbfvo", "success"), scene("doorway", "cbfvo+deadlock", "success"),
            scene("doorway", "cbfvo+deadlock", "episode time [s] mean (max)", 1))),
    Figure(O, "finds the opening only slowly ({} within its 60 s)", "results/scenes.md",
           (scene("doorway_narrow", "cbfvo+deadlock", "success"),)),
    Figure(O, "(hence its {} m obstacle clearance in the doorway)", "results/scenes.md",
           (scene("doorway", "rvo", "min clearance agent / obstacle [m]", 1, "r2"),)),
    Figure(O, "keep the full inflation margin (min obstacle clearance {} m).", "results/scenes.md",
           (scene("doorway", "cbfvo", "min clearance agent / obstacle [m]", 1, ".2f"),)),
    # docs/scale.md
    Figure(SC, "four groups crossing a square (~{} min)", "results/scale_runs.md",
           (scale("crossing1000", "cbfvo", "wall time"),)),
    Figure(SC, "the jam to clear ({} of 1000 arrived at 300 s)", "results/scale_runs.md",
           (Cell("at goal", {"t [s]": "300.0"}),)),
    Figure(SC, "sets 900 s (all arrive at {} s; `results/scale_runs.md`)", "results/scale_runs.md",
           (scale("crossing1000", "cbfvo", "episode / simulated time [s]", None),)),
    Figure(SC, "| the same with `params.qp_solver = \"exact\"`, N = 12 / 100 / 1000 (bench) | {}x / {}x "
               "/ {}x; N = 12 with compiled stretches (`mjcbf.run`): {}x | issue target 3x / 2x / "
               "2x: {} / {} / {} |", "results/bench.md",
           tuple(Cell("exact / ORCA", {"N": str(n)}, part=0) for n in (12, 100, 1000))
           + (Match(r"N = 12: \S+ us/agent-step, (\S+)x ORCA"),)
           + tuple(Calc(lambda r, n=n, t=t: "met" if float(TOKEN.findall(r.cell(
                        "exact / ORCA", {"N": str(n)}))[0]) <= t else "missed",
                        f"met if exact / ORCA at N = {n} <= {t}")
                   for n, t in ((12, 3.0), (100, 2.0), (1000, 2.0)))),
    Figure(SC, "answer about {} % of circle12's agent-steps and {}-{} % of the crossings'",
           "results/bench.md",
           (bench(12, "closed form"),
            Calc(lambda r: min(int(TOKEN.findall(x["closed form"])[0]) for x in r.rows(has=("N", "closed form"))
                               if x["N"] != "12"), "min closed-form share, N > 12"),
            Calc(lambda r: max(int(TOKEN.findall(x["closed form"])[0]) for x in r.rows(has=("N", "closed form"))
                               if x["N"] != "12"), "max closed-form share, N > 12"))),
    Figure(SC, "(median of 5 runs) | {} us/agent-step mean (runs {} / {} / {} / {} / {}; CPU {}) |",
           "results/bench.md",
           (bench(12, "ctrl mean [us/agent-step]", None),
            *[bench(12, "ctrl mean, each run", k) for k in range(5)],
            bench(12, "ctrl CPU mean", None))),
    Figure(SC, "*compiled step's calls*) | {} and {} of the controller's {} us/agent-step: together "
           "{} us; the rest, {} us, the Python around them | issue target <= 15 us with PIQP: {}.",
           "results/bench.md",
           (bench(12, "PIQP's calls [us/agent-step]", None),
            bench(12, "compiled step's calls", None),
            bench(12, "ctrl mean [us/agent-step]", None),
            Match(r"compiled step's \S+: together (\S+) us"),
            Match(r"the rest, (\S+) us, the Python around them"),
            Calc(lambda r: "met" if float(r.cell("ctrl mean [us/agent-step]", {"N": "12"})) <= 15
                 else "missed", "N = 12 PIQP controller time <= 15 us"))),
    Figure(SC, "PIQP's calls and the compiled step leave {} us per agent-step of the 15 for the "
               "Python around them, which takes {} (", "results/bench.md",
           (Calc(lambda r: format(15 - float(re.search(r"compiled step's \S+: together (\S+) us",
                                                        r.text).group(1)), ".1f"),
                 "15 us less PIQP's and the compiled step's calls"),
            Match(r"the rest, (\S+) us, the Python around them"))),
    Figure(SC, "| {} us (whole {} s episode, at {}: {}) | <= 150 |", "results/bench.md",
           (bench(1000, "ctrl mean [us/agent-step]", None),
            scale("crossing1000", "cbfvo", "episode / simulated time [s]", fmt="r0"),
            Match(r"commit (\w+), the sampled-data", src="results/scale_runs.md"),
            scale("crossing1000", "cbfvo", "controller [us/agent-step] mean (p95)"))),
    Figure(SC, "| growth N = 100 -> 1000 (bench) | {}x |", "results/bench.md",
           (Match(r"N = 1000: ([\d.]+)x wall"),)),
    Figure(SC, "N = 100 / 1000 (bench) | {} / {} | reported |", "results/bench.md",
           (bench(100, "CBF-VO / ORCA", None), bench(1000, "CBF-VO / ORCA", None))),
    *[Figure(SC, f"| {k}: success, MuJoCo contacts (ORCA) | {{}} s, {{}} (ORCA: {{}} s, {{}}) |",
             "results/scale_runs.md",
             (scale(k, "cbfvo", "episode / simulated time [s]", None), scale(k, "cbfvo", "collisions"),
              scale(k, "orca", "episode / simulated time [s]", None), scale(k, "orca", "collisions")))
      for k in ("circle100", "crossing1000")],
    Figure(SC, "| crossing1000 full run peak RSS | {} MB |", "results/scale_runs.md",
           (scale("crossing1000", "cbfvo", "peak RSS"),)),
    # results/README.md (wall times the results files record)
    Figure(RR, "`python scripts/reproduce_table.py --force --quiet` | {} s ({} runs from scratch) |",
           TB, (Match(r"wall time of this call (\d+) s"), Match(r"\n(\d+) runs \("))),
    Figure(RR, "--workers 2` | {} s (44 s when", "results/table_cars.md",
           (Match(r"\((\d+) s wall on a shared"),)),
    Figure(RR, "--out results/scenes.md` | {} s |", "results/scenes.md",
           (Match(r"Total wall time (\d+) s"),)),
    Figure(RR, "--out results/scenes_pinned.md` | {} s |", "results/scenes_pinned.md",
           (Match(r"Total wall time (\d+) s"),)),
    Figure(RR, "--out results/formations_3d.md` | {} s |", "results/formations_3d.md",
           (Match(r"runs, (\d+) s wall"),)),
    Figure(RR, "`python scripts/soak.py` | {} s |", SK, (Match(r"wall time (\d+) s"),)),
    Figure(RR, "ORCA and RVO, {} runs |", RB, (Match(r"wall time \d+ s, (\d+) runs"),)),
    Figure(RR, "circle12,random20` | {} s (one sweep) |", RB,
           (Match(r"wall time (\d+) s, \d+ runs"),)),
    Figure(RR, "circle100 {} s (ORCA {} s); crossing1000 {} min {} s (ORCA {} s); 300 s cut {} min {} s |",
           "results/scale_runs.md",
           (scale("circle100", "cbfvo", "wall time", 0), scale("circle100", "orca", "wall time", 0),
            scale("crossing1000", "cbfvo", "wall time", 0), scale("crossing1000", "cbfvo", "wall time", 2),
            scale("crossing1000", "orca", "wall time", 0),
            scale("crossing1000, duration 300 s", "cbfvo", "wall time", 0),
            scale("crossing1000, duration 300 s", "cbfvo", "wall time", 2))),
    Figure(RR, "30 s episode: {} s process wall on the quiet machine ({} s rendering) |",
           "results/render_timing.md",
           (Cell("process wall [s]", {"run": "30 s episode, 640x480, 30 fps"}, section=QUIET),
            Cell("rendering [s]", {"run": "30 s episode, 640x480, 30 fps"}, section=QUIET))),
    # docs/rendering.md
    Figure(RD, "{} frames for the {} s circle12 episode, {} for a 30 s one.",
           "results/render_timing.md",
           (Match(r"\| default episode \(stops at goal, [\d.]+ s\) \| (\d+) \|"),
            Match(r"\| default episode \(stops at goal, ([\d.]+) s\) \|"),
            Cell("frames", {"run": "30 s episode, 640x480, 30 fps"}, section=QUIET))),
    Figure(RD, "on the quiet machine, {} s of rendering for the {} frames of a 30 s episode",
           "results/render_timing.md",
           (Cell("rendering [s]", {"run": "30 s episode, 640x480, 30 fps"}, section=QUIET),
            Cell("frames", {"run": "30 s episode, 640x480, 30 fps"}, section=QUIET))),
    Figure(RD, "makes each frame {}-{}x slower on a CPU renderer.", "results/render_timing.md",
           (Match(r"made a bare frame (\d+)-(\d+)x slower", 1),
            Match(r"made a bare frame (\d+)-(\d+)x slower", 2))),
    # Figures the doc audit of this session found unchecked: docs/deadlock.md,
    # docs/safety.md, docs/vehicles.md, docs/rendering.md, docs/scale.md, README.md.
    # "(seeds 1, 5 and 6 arrive)": the random20 runs of the breaker alone that fell
    # short (results/hard_noyield.md), each absent from results/hard.md's list.
    Figure("docs/deadlock.md", "(seeds {}, {} and {} arrive)", "results/hard_noyield.md",
           tuple(Calc(lambda r, k=k: (lambda seeds, hard: seeds[k] if len(seeds) == 3
                                      and f"- random20 cbfvo+deadlock seed {seeds[k]}:" not in hard
                                      else "differs:" + ",".join(seeds))(
                          re.findall(r"- random20 cbfvo\+deadlock\+noyield seed (\d+):", r.text),
                          Results(ROOT / "results/hard.md").text),
                      f"random20 noyield run {k} of the 3 that fell short, arriving in hard.md")
                 for k in range(3))),
    # "the exact start ends as a `timeout` ...; a start jittered by 1 mm ends in a
    # flagged stall instead": cross4_fast without a scheme, seeds 0 and 1.
    Figure("docs/deadlock.md", "so the exact start ends as a `{}` with no stalled\nagent flagged",
           "results/deadlock.md", (Match(r"- cross4_fast none seed 0: (\w+)"),)),
    Figure("docs/deadlock.md", "a start jittered by 1 mm ends in a {} stall instead",
           "results/deadlock.md",
           (Calc(lambda r: "flagged" if "- cross4_fast none seed 1: deadlock" in r.text
                 else "not-flagged", "flagged if cross4_fast none seed 1 ends in a deadlock"),)),
    # yield_moving on seed 6 (results/random20_ymove.md): the default arrives, the
    # option's run times out.
    Figure("docs/deadlock.md",
           "there the default {} every goal and the option's run ends in a\n{}.",
           "results/random20_ymove.md",
           (Calc(lambda r: "misses" if "- random20 cbfvo+deadlock seed 6:" in r.text else "reaches",
                 "reaches if random20 cbfvo+deadlock seed 6 is not among the runs that fell short"),
            Match(r"- random20 cbfvo\+deadlock\+ymove seed 6: (\w+)"))),
    # "it reaches every goal of seed 6, and so does the default"
    # (results/random20_trigger.md: seed 6 in neither method's list of short runs).
    Figure("docs/deadlock.md", "it {} every goal of seed 6, and so does the default, but",
           "results/random20_trigger.md",
           (Calc(lambda r: "reaches" if not any(f"- random20 {m} seed 6:" in r.text for m in
                                                ("cbfvo+deadlock", "cbfvo+deadlock+progress"))
                 else "misses", "reaches if seed 6 is in neither method's runs that fell short"),)),
    # docs/vehicles.md: the videos (results/media.md)
    Figure(V, "--fps 20 --size 640x480`,\n{} at {} s, {} / {} contacts (agents / obstacles); the "
              "same for\n`ackermann8`, {} at {} s, {} / {} contacts; `results/media.md`)", MEDIA,
           (media("cars8", "outcome"), media("cars8", "episode time [s]"),
            media("cars8", "contacts (agents / obstacles)", 0),
            media("cars8", "contacts (agents / obstacles)", 1),
            media("ackermann8", "outcome"), media("ackermann8", "episode time [s]"),
            media("ackermann8", "contacts (agents / obstacles)", 0),
            media("ackermann8", "contacts (agents / obstacles)", 1))),
    # docs/safety.md: the sampled bicycle barrier's H_TOL (with it: the table's bicycle N = 8)
    Figure(S, "with it {} (`results/table_cars_sampled.md`, bicycle\nN = 8)",
           "results/table_cars_sampled.md",
           (Cell("QP failures (total)", {"vehicle": "bicycle", "N": "8"}),)),
    # docs/safety.md: the sampled bicycles' deadlocks (rows bicycle N = 2 and 8, S.R. < 1)
    Figure(S, "`d = delta` (min clearance {} m in both rows, exactly the inflation",
           "results/table_cars_sampled.md",
           (Calc(lambda r: same(TOKEN.findall(x["min clearance (m), min / mean"])[0]
                                for x in r.rows(has=("vehicle", "S.R."))
                                if x["vehicle"] == "bicycle" and float(x["S.R."]) < 1),
                 "min clearance (token 0) of the bicycle rows with S.R. < 1, all equal"),)),
    # docs/safety.md: soak run counts, the same in soak.md and soak_fallback.md
    Figure(S, "against `results/soak_fallback.md`, {}\nruns) the {} cooperative runs have", SK,
           tuple(Calc(lambda r, row=row: same([
                          r.cell("count", {"runs": row}),
                          Results(ROOT / "results/soak_fallback.md").cell("count", {"runs": row})]),
                      f"count of the {row!r} row, the same in soak.md and soak_fallback.md")
                 for row in ("all", "cooperative (no passive agents)"))),
    Figure(S, "either way; in the {}\nwith passive agents (which never brake", SK,
           (Calc(lambda r: same([
                r.cell("count", {"runs": "with passive agents"}),
                Results(ROOT / "results/soak_fallback.md").cell(
                    "count", {"runs": "with passive agents"})]),
                "count of the passive row, the same in soak.md and soak_fallback.md"),)),
    # docs/safety.md: the soak's L3 contacts (results/soak.md, contacts table)
    Figure(S, "the other {} (seed {}) are a CBF-VO agent squeezed\nbetween two passive agents, "
              "after {} and {} QP failure steps in the 2 s\nbefore each", SK,
           (soak_explained(_L3),
            Calc(lambda r: same(x["seed"] for x in r.rows(has=("seed", "explanation"))
                                if _L3 in x["explanation"]),
                 "seed of the contacts explained L3, all equal"),
            *(Calc(lambda r, k=k: sorted(
                       int(re.search(r"after (\d+) QP failure", x["explanation"]).group(1))
                       for x in r.rows(has=("seed", "explanation"))
                       if _L3 in x["explanation"])[k],
                   f"QP failure steps before the L3 contacts, ascending, number {k + 1}")
              for k in (0, 1)))),
    # docs/rendering.md: the default circle12 episode on the quiet machine
    Figure(RD,
           "records\n{} frames, {} s of rendering ({} s of it encoding) and {} s of\nsimulation.",
           "results/render_timing.md",
           tuple(Match(_DEFAULT_ROW, k) for k in (1, 2, 3, 4))),
    # docs/scale.md, "Exact shortcuts": the sparse block-diagonal QP against the
    # per-agent dense solves (results/bench.md, last table of the PIQP part).
    Figure(SC, "at the end of `results/bench.md`): it was {} faster (the sparse setup is",
           "results/bench.md",
           (Calc(lambda r: (lambda m: "not" if float(m.group(2)) >= float(m.group(1))
                            else "differs:sparse-faster")(
                 re.search(r"\| mean over 3 steps \| ([\d.]+) \| ([\d.]+) \|", r.text)),
                 "'not' if the sparse block's ms per step >= the dense per-agent solves'"),)),
    Figure(SC, "its solution differs from\n  theirs by up to {} (*max |dx|*, with the same PIQP",
           "results/bench.md",
           (Match(r"\| mean over 3 steps \| [\d.]+ \| [\d.]+ \| (\S+) \|"),)),
    # docs/scale.md, "Measured": the commits the speed files ran at.
    Figure(SC, "(`bench.md` at {} and `episode_wall.md` and `bench_10k.md` at {}, "
               "on an Intel Xeon",
           RR,
           (Match(r"`python scripts/bench.py` \| [^|\n]*? at (\w+) \|"),
            Match(r"Code: commit (\w+)\.", src="results/episode_wall.md"))),
    # docs/scale.md, "Measured", the obstacle row: how much the ratios move.
    Figure(SC, "on the AMD EPYC pillars' ratio with PIQP was {} to {} in {} runs on one day, "
               "and its ratio in compiled "
               "stretches {} at 01c43a4 and {} at bd61958, `results/README.md`)", RR,
           (Calc(lambda r: f"{min(_pillars_piqp_runs(r)):.2f}",
                 "smallest of pillars' PIQP ratios over the six bench runs of 2026-12-18"),
            Calc(lambda r: f"{max(_pillars_piqp_runs(r)):.2f}",
                 "largest of pillars' PIQP ratios over the six bench runs of 2026-12-18"),
            Calc(lambda r: str(len(_pillars_piqp_runs(r))),
                 "number of pillars' PIQP ratios listed for those runs"),
            Match(r"pillars' ([\d.]+) at 01c43a4 is now"),
            Match(r"pillars' [\d.]+ at 01c43a4 is now\s+([\d.]+):"))),
    # docs/scale.md, "Measured", the N = 10 000 row: the contact monitor before c9db030.
    Figure(SC, "the contact monitor's step had taken {} ms before its clearance search", RR,
           (Match(r"Re-run at c9db030: `bench_10k.md` \(contact\s+monitor\s+([\d.]+)\s+->",
                 fmt="r1"),)),
    # README.md, "Barriers": the sampled bicycle row on the car swap.
    Figure("README.md", "held step: {} QP failures on the car swap",
           "results/table_cars_sampled.md",
           (Calc(lambda r: str(sum(int(TOKEN.findall(x["QP failures (total)"])[0])
                                   for x in r.rows(has=("vehicle", "QP failures (total)")))),
                 "QP failures (total) summed over every row (bicycle and ackermann, N = 2/4/8)"),)),
]


# ---------------------------------------------------------------------------
# Check and write.


def expected(fig: Figure, cache: dict) -> list[str]:
    out = []
    for loc in fig.values:
        src = loc.src or fig.source
        if src not in cache:
            cache[src] = Results(ROOT / src)
        out.append(loc.find(cache[src]))
    return out


def run(mode: str, figures=None, root: Path = ROOT) -> list[str]:
    """Check (or ``write``, or ``list``) every figure; returns the problems, one line each."""
    figures = FIGURES if figures is None else figures
    problems, cache, docs = [], {}, {}
    for fig in figures:
        text = docs.setdefault(fig.doc, (root / fig.doc).read_text())
        where = f"{fig.doc}: {' '.join(fig.text.split())[:90]!r}"
        try:
            want = expected(fig, cache)
        except (LookupError, OSError, ValueError, IndexError) as exc:
            problems.append(f"{where}: results file {fig.source}: {exc}")
            continue
        try:
            hits = list(fig.pattern().finditer(text))
        except ValueError as exc:
            problems.append(f"{where}: {exc}")
            continue
        if len(hits) != 1:
            problems.append(f"{where}: snippet found {len(hits)} times in the doc (need 1)")
            continue
        got = list(hits[0].groups())
        if mode == "list":
            for value, loc in zip(want, fig.values):
                print(f"{fig.doc}: {value} <- {loc.src or fig.source}: {loc.describe()}")
        if got == want:
            continue
        bad = [f"{g!r} (results: {w!r})" for g, w in zip(got, want) if g != w]
        problems.append(f"{where}: quotes {', '.join(bad)}")
        if mode == "write":
            m = hits[0]
            for k in range(len(got), 0, -1):
                text = text[:m.start(k)] + want[k - 1] + text[m.end(k):]
            docs[fig.doc] = text
    if mode == "write":
        for doc, text in docs.items():
            if (root / doc).read_text() != text:
                (root / doc).write_text(text)
    return problems


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--check", action="store_true", help="exit 1 listing every mismatch")
    g.add_argument("--write", action="store_true", help="rewrite the docs' quoted values")
    g.add_argument("--list", action="store_true", help="print every covered figure")
    args = ap.parse_args(argv)
    mode = "write" if args.write else "list" if args.list else "check"
    problems = run(mode)
    for p in problems:
        print(("fixed: " if mode == "write" and "quotes" in p else "") + p)
    n = sum(len(f.values) for f in FIGURES)
    print(f"{len(FIGURES)} snippets, {n} quoted values, {len(problems)} "
          f"{'fixed or unfixable' if mode == 'write' else 'mismatches'}", file=sys.stderr)
    if mode == "write":
        return int(any("quotes" not in p for p in problems))
    return int(bool(problems))


if __name__ == "__main__":
    sys.exit(main())
