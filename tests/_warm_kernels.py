"""Fill numba's on-disk cache of mjcbf's kernels, one half per process.

``python tests/_warm_kernels.py shared [DIR]`` and ``... planar [DIR]``, run
at the same time (tests/conftest.py does, when the cache is cold), split a
cold compile of about two minutes between two cores; each touches
``DIR/<half>.done`` when it ends, and the test processes then load every
kernel from the cache. Without it each pytest-xdist worker compiled all of
them itself, the same work twice in parallel, at the start of the run.

``shared`` compiles what planar and spatial controllers both use, then the
3-D solvers and the cars' kernels; ``planar`` the 2-D solvers, the compiled
group step and the whole step of a circle12 controller. The planar group step
calls kernels of the shared half (the pair rows first): compiled there
first, they are loaded here from the cache (or compiled twice, at worst).
"""

from __future__ import annotations

import sys


def shared() -> None:
    from mjcbf import qp
    from mjcbf.qp import bicycle_kernel, mixed_kernel

    qp.warm_up((3,))   # (every controller's kernels first, then the 3-D solvers)
    bicycle_kernel.warm_up()
    mixed_kernel.warm_up()
    tests_own()


def tests_own() -> None:
    """Signatures only tests call (tests/test_cells.py, test_step_overhead.py):
    compiled here, in this phase, instead of inside those tests."""
    import numpy as np

    from mjcbf import cells
    from mjcbf.qp import packed

    cells.pairs_within(np.random.default_rng(0).uniform(-5.0, 5.0, (50, 2)), 1.0)
    f, i = np.ones(3), np.ones(3, dtype=np.int64)
    packed.pack((f,) * 12, (i,) * 8)
    from mjcbf.sim import clearance   # (the contact monitor's: compiled when it is built)

    e3 = np.zeros((2, 3))
    clearance.min_gap_dense(e3, np.ones(2), 2)
    clearance.min_gap_to_spheres(e3, np.ones(2), e3, np.ones(2), 2)
    clearance.gap_candidates(e3, np.ones(2), e3, np.zeros((2, 9)), np.ones((2, 6)), 0.0)


def planar() -> None:
    from pathlib import Path

    from mjcbf.controllers import make_controller
    from mjcbf.qp import exact
    from mjcbf.scenefile import load_scene
    from mjcbf.world import World

    exact.warm_up()
    scene = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "circle12.toml")
    world = World(scene)
    make_controller(scene.method, world)   # (qp.warm_up((2,)), then the whole step's)


if __name__ == "__main__":
    try:
        {"shared": shared, "planar": planar}[sys.argv[1]]()
    finally:   # (the tests wait for it, failed or not)
        if len(sys.argv) > 2:
            from pathlib import Path

            Path(sys.argv[2], f"{sys.argv[1]}.done").touch()
