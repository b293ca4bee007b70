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
