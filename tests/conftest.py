import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"


@pytest.fixture
def scenes_dir() -> Path:
    return SCENES


@pytest.fixture(autouse=True)
def _reset_mjcb_control():
    """set_mjcb_control is process-global: never let one test leak it."""
    yield
    import mujoco

    mujoco.set_mjcb_control(None)

# Hypothesis profiles: `pytest --hypothesis-profile=long` makes the property and
# fuzz tests (tests/test_properties.py, tests/test_loader_fuzz.py) run ten to
# thirty times as many examples; they read the profile name at import.
from hypothesis import settings as _hyp_settings  # noqa: E402

_hyp_settings.register_profile("long", deadline=None)


# MJCBF_TEST_SHAKE=1e-12 moves every world's initial qpos by that much (a fixed
# pattern): a test that then fails depends on one machine's rounding (which seed
# of a jammed scene fails, at which step), which another CPU may not share.
# Used by hand to audit the suite (docs/architecture.md); off by default. Tests
# marked exact_symmetry need an exactly symmetric start and are skipped then.
_SHAKE = float(os.environ.get("MJCBF_TEST_SHAKE", "0") or 0)
if _SHAKE:
    import numpy as _np

    from mjcbf import world as _world

    _reset = _world.World.reset

    def _shaken_reset(self):
        _reset(self)
        import mujoco

        n = self.model.nq
        self.data.qpos[:] += _SHAKE * _np.sin(1.0 + _np.arange(n))
        mujoco.mj_forward(self.model, self.data)

    _world.World.reset = _shaken_reset


def pytest_collection_modifyitems(config, items):
    if not _SHAKE:
        return
    skip = pytest.mark.skip(reason="MJCBF_TEST_SHAKE breaks the exact symmetry this test needs")
    for item in items:
        if "exact_symmetry" in item.keywords:
            item.add_marker(skip)
