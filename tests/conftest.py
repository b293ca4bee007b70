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


# With numba's cache cold, mjcbf's kernels are compiled in two processes at
# once (tests/_warm_kernels.py), started before pytest-xdist starts its
# workers; each worker collects its tests meanwhile and waits for them before
# its first test. Else every worker compiles all of them at its first
# controller: the same two minutes of work on each core. MJCBF_TEST_NO_WARM=1
# skips it.
_WARM_PARTS = ("shared", "planar")
_warming: dict = {}   # "t0": start time [s since the epoch], "procs": the two processes


def pytest_sessionstart(session):
    if os.environ.get("PYTEST_XDIST_WORKER") or os.environ.get("MJCBF_TEST_NO_WARM") \
            or os.environ.get("MJCBF_TEST_WARMING"):
        return
    from mjcbf.qp import kernels_cached

    if kernels_cached():
        return
    import subprocess
    import sys
    import tempfile
    import time

    done = tempfile.mkdtemp(prefix="mjcbf-warm-")
    os.environ["MJCBF_TEST_WARMING"] = done   # (the workers inherit it)
    print("\nmjcbf tests: numba's cache is cold; compiling the kernels in two processes "
          "(about a minute)", file=sys.stderr, flush=True)
    script = Path(__file__).with_name("_warm_kernels.py")
    _warming["t0"] = time.time()
    _warming["procs"] = [subprocess.Popen([sys.executable, str(script), part, done],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                          text=True) for part in _WARM_PARTS]


@pytest.fixture(scope="session", autouse=True)
def _warm_kernels_done():
    """Wait for the compile of pytest_sessionstart, if one runs."""
    done = os.environ.get("MJCBF_TEST_WARMING")
    if done:
        import time

        t_end = time.time() + 900.0
        while not all(Path(done, f"{p}.done").exists() for p in _WARM_PARTS) \
                and time.time() < t_end:
            time.sleep(0.2)
    yield


def pytest_sessionfinish(session):
    if not _warming:
        return
    import sys

    for part, p in zip(_WARM_PARTS, _warming["procs"]):
        _, err = p.communicate()
        if p.returncode:   # (not fatal: the tests then compiled what was missing themselves)
            last = (err.strip().splitlines() or ["?"])[-1]
            print(f"\nmjcbf tests: warming the {part} kernels failed ({last})", file=sys.stderr)
    done = Path(os.environ["MJCBF_TEST_WARMING"])
    ends = [f.stat().st_mtime for f in done.glob("*.done")]
    if ends:
        print(f"\nmjcbf tests: the kernels took {max(ends) - _warming['t0']:.0f} s to compile",
              file=sys.stderr)
    for f in done.glob("*.done"):
        f.unlink()
    done.rmdir()
