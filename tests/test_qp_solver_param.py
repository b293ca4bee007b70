"""``params.qp_solver``: PIQP (default) or the compiled exact solver, chosen
per scene; the exact solver is verified against PIQP in tests/test_exact.py."""

from __future__ import annotations

import pytest

import mjcbf
from mjcbf.errors import SceneError


def test_the_exact_solver_runs_a_swap_safely():
    scene = mjcbf.load_scene("scenes/circle8.toml", overrides=['params.qp_solver="exact"'])
    m = mjcbf.run(scene).metrics
    assert m["success"] and m["collisions"] == 0
    assert m["exact_solves"] > 100 and m["qp_solves"] <= m["exact_solves"] // 10
    assert m["params"]["qp_solver"] == "exact"


def test_piqp_is_the_default_and_uses_no_exact_solve():
    m = mjcbf.run(mjcbf.load_scene("scenes/circle4.toml")).metrics
    assert m["params"]["qp_solver"] == "piqp" and m["exact_solves"] == 0 and m["qp_solves"] > 0


def test_an_unknown_solver_is_one_line():
    with pytest.raises(SceneError, match=r"params.qp_solver: unknown solver 'osqp' \(valid: piqp, exact\)"):
        mjcbf.load_scene("scenes/circle4.toml", overrides=['params.qp_solver="osqp"'])
