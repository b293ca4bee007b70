"""What a plug-in author's mistakes meet (a review that wrote plug-ins from
the docs): a metric may not replace a built-in key, a plug-in may not take a
built-in's name in silence, a shape may fill only an obstacle's fields, a
method must return one input per controlled agent; and the safety claim says
"by construction" only for a barrier that holds between control instants."""

from __future__ import annotations

import warnings
from importlib import metadata

import numpy as np
import pytest

import mjcbf
from mjcbf.cli.run import safety_claim
from mjcbf.controllers import METHODS, make_controller
from mjcbf.controllers.base import Controller
from mjcbf.errors import MjcbfError, SceneError
from mjcbf.registry import Registry
from mjcbf.shapes import SHAPES
from mjcbf.shapes.disc import Disc
from mjcbf.sim.metrics import METRICS

from conftest import SCENES


def _scene(name: str, *overrides: str) -> mjcbf.Scene:
    return mjcbf.load_scene(SCENES / f"{name}.toml", overrides=["duration=0.5", *overrides])


def test_a_plugin_metric_cannot_replace_a_built_in_key():
    METRICS.register("collisions", lambda record: 0)
    try:
        with pytest.raises(MjcbfError, match="plug-in metric 'collisions' has the name of a "
                                             "built-in metrics.json key"):
            mjcbf.run(_scene("circle2"))
    finally:
        METRICS.unregister("collisions")


def test_a_plugin_with_a_built_in_name_is_named_in_a_warning(monkeypatch):
    reg = Registry("formation", "mjcbf.test_group", {"circle": "mjcbf.formations.circle:X"})
    eps = [metadata.EntryPoint("circle", "theirs:FORMATION", "mjcbf.test_group")]
    monkeypatch.setattr(metadata, "entry_points", lambda group: eps)
    with pytest.warns(UserWarning, match=r"the plug-in formation 'circle' \(theirs:FORMATION\) "
                                         r"is not used"):
        reg.names()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        reg.refresh()   # (said once)


class Hexagon(Disc):
    name = "hexagon"

    def parse(self, f, dim: int = 2):
        return {"radius": f.number("radius", positive=True), "sides": 6}


def test_a_shape_may_fill_only_an_obstacles_fields():
    SHAPES.register("hexagon", Hexagon)
    try:
        doc = {"name": "h", "agents": [{"position": [0.0, 0.0], "goal": [4.0, 0.0]}],
               "obstacles": [{"shape": "hexagon", "position": [2.0, 3.0], "radius": 0.5}]}
        with pytest.raises(SceneError, match=r"obstacles\[0\]\.shape: 'hexagon': Shape.parse "
                                             r"returned sides, which an obstacle has no field"):
            mjcbf.load_scene(doc)
    finally:
        SHAPES.unregister("hexagon")


class AllRows(Controller):
    name = "allrows"

    def compute(self, data):
        return [np.zeros((len(g.index), g.vehicle.nu)) for g in self.world.groups]


def test_a_method_returning_rows_of_passive_agents_is_told_so():
    METHODS.register("allrows", AllRows)
    try:
        scene = _scene("passive_cross", 'method="allrows"')
        with pytest.raises(MjcbfError, match=r"method 'allrows': compute returned inputs of "
                                             r"shape .* one row per controlled agent"):
            mjcbf.run(scene)
    finally:
        METHODS.unregister("allrows")


def test_the_safety_claim_knows_which_barrier_held():
    assert mjcbf.run(_scene("circle4")).metrics["barrier_modes"] == ["sampled"]
    cars = mjcbf.run(_scene("cars4")).metrics
    assert cars["barrier_modes"] == ["continuous"]
    if cars["qp_failures"] == 0 and cars["min_h_c"] is not None and cars["min_h_c"] >= 0:
        assert safety_claim(cars).startswith("not by construction: the continuous barrier")
    m = {"min_h_c": 0.1, "qp_failures": 0, "joint_resolved": 0, "fallback_relaxed": 0,
         "fallback_brake": 0, "hard_row_violations": 0}
    assert safety_claim({**m, "barrier_modes": ["sampled"]}).startswith("by construction")
    assert safety_claim({**m, "barrier_modes": ["bicycle", "sampled"]}).startswith(
        "by construction")
    assert safety_claim({**m, "barrier_modes": ["sampled", "stopping"]}).startswith(
        "not by construction: the stopping barrier holds at the control instants only")
    assert mjcbf.run(_scene("circle4", 'method="vo"')).metrics["barrier_modes"] is None


def test_sampled_asked_of_a_vehicle_it_does_not_fit_is_a_warning():
    scene = _scene("quad4", 'params.barrier="sampled"')
    with pytest.warns(UserWarning, match="params.barrier: 'sampled' needs a vehicle whose step "
                                         "is exact under the zero-order hold"):
        make_controller("cbfvo", mjcbf.World(scene))
    with warnings.catch_warnings():   # (the quadrotor's own default says nothing)
        warnings.simplefilter("error")
        make_controller("cbfvo", mjcbf.World(_scene("quad4")))
