"""The paper's Table II and method names, read from ``paper_table2.json``.

The file ships with the package (package data of ``mjcbf.experiments``) and
is read on first use. Its ``rows`` give, per ``(N, method)``, the success
rate (fraction), collisions per run, simulation time in [s] and computation
time per iteration in [ms], the last three as the paper prints them
(``"mean±std"`` strings).
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from typing import Any

DATA_FILE = "paper_table2.json"

PaperRow = tuple[float, str, str, str]
"""``(success rate, collisions, simulation time [s], computation [ms])``."""


@lru_cache(maxsize=None)
def _document() -> dict[str, Any]:
    text = resources.files(__package__).joinpath(DATA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


def paper_names() -> dict[str, str]:
    """Method -> its name in the paper (``{"cbfvo": "Ours", ...}``), in the paper's order."""
    return dict(_document()["names"])


def paper_table2() -> dict[tuple[int, str], PaperRow]:
    """``(N, method)`` -> the paper's Table II row."""
    return {(int(r["N"]), str(r["method"])):
            (float(r["success_rate"]), r["collisions"], r["sim_time"], r["compute_ms"])
            for r in _document()["rows"]}


def paper_overrides() -> tuple[str, ...]:
    """The paper's parameters (Table I) that differ from the authors' code, as
    ``--set`` assignments (``("timestep=0.01", "params.alpha_vo=10")``)."""
    return tuple(_document()["table1"]["overrides"])


def __getattr__(name: str) -> Any:
    # PAPER_NAMES and PAPER_TABLE2 as constants, read from the file on first use.
    if name == "PAPER_NAMES":
        return paper_names()
    if name == "PAPER_TABLE2":
        return paper_table2()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
