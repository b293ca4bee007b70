"""Property tests: random cooperative CBF-VO scenes of 2-8 agents over 20 s.

For every generated scene (seed, agent count, radius range, static discs) the
run never raises, its metrics are finite, and MuJoCo reports no contact
whenever every exact QP was solved. A run with QP failures is still checked
for contacts when its barrier audit stayed above the inflation margin (then
``h_c <= d - (1 + inflation)(ri + rj)`` leaves a positive true gap).

The default run is bounded (a few examples); ``pytest
--hypothesis-profile=long tests/test_properties.py`` runs many more.
"""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mjcbf  # noqa: F401
from mjcbf.formations.random import random_scene_document
from mjcbf.scenefile import load_scene
from mjcbf.sim import run

LONG = settings.get_current_profile_name() == "long"

FINITE_KEYS = ("sim_time", "min_clearance", "path_length_ratio", "min_h_c", "wall_time_s")


@st.composite
def cooperative_scene(draw) -> dict:
    n = draw(st.integers(2, 8))
    lo = draw(st.floats(0.2, 0.6))
    hi = draw(st.floats(lo, 0.8))
    return random_scene_document(draw(st.integers(0, 2**31 - 1)), n,
                                 obstacles=draw(st.integers(0, 2)), radius_range=(lo, hi),
                                 duration=20.0)


@settings(max_examples=200 if LONG else 6, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(doc=cooperative_scene())
def test_cooperative_random_scenes_are_safe(doc):
    scene = load_scene(doc)
    m = run(scene).metrics
    for key in FINITE_KEYS:
        assert m[key] is not None and math.isfinite(m[key]), key
    assert m["qp_time_us"]["mean"] >= 0 and math.isfinite(m["controller_time_us"]["p95"])
    assert not m["diverged"]
    contacts = m["collisions"] + m["obstacle_collisions"]
    if m["qp_failures"] == 0:
        assert contacts == 0
    r_min = min(min(a.radius for a in scene.agents),
                min((o.radius for o in scene.obstacles), default=math.inf))
    if m["min_h_c"] > -scene.params.inflation * 2 * r_min:
        assert contacts == 0
