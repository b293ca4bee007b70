"""scripts/overhead.py's compiled loop: the run loop's trajectory to the bit,
with the steps that leave an agent to Python done by the controller."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.slow, pytest.mark.skipif(sys.platform != "linux",
                                                   reason="the script needs Linux")]


def _script():
    sys.path.insert(0, str(ROOT / "scripts"))
    spec = importlib.util.spec_from_file_location("overhead", ROOT / "scripts" / "overhead.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_compiled_loop_follows_the_run_loop_through_doorways_fallback_steps():
    oh = _script()
    import bench

    from mjcbf.controllers.cbfvo import kernel

    loop = oh._make_loop(kernel.step)
    scene = bench.named_scene("doorway", "exact")
    original = kernel.step
    run, q_run = oh.run_loop(scene, 230, kernel)
    assert kernel.step is original   # (the timing wrapper is removed again)
    assert run["failures"] > 0      # doorway's first failed QPs come before step 230
    compiled, q_c = oh.compiled_loop(scene, run["steps"], loop)
    # The first step and each step with a failed QP were the controller's; the rest compiled.
    assert 2 <= compiled["by_python"] < run["steps"] // 10
    assert np.array_equal(q_run, q_c)
    assert compiled["ctrl"] > 0.0 and run["kernel"] > 0.0
    # Started from another PD memory, the compiled loop's trajectory differs.
    def zeroing(start, n, *args):
        args = list(args)
        args[7] = np.zeros_like(args[7])   # (prev)
        return loop(start, n, *args)

    _, q_other = oh.compiled_loop(scene, 40, zeroing)
    assert not np.array_equal(q_other, q_run[:40])
