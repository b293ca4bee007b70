"""The vehicle interface, the same for every built-in vehicle: named results,
whole-group states, and velocity noise that means the same for each."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import mjcbf
from mjcbf.params import Params
from mjcbf.vehicles import InputRows, PointDynamics, Vehicle, params_array
from mjcbf.world import World

KINDS = ["double_integrator", "bicycle", "ackermann"]


def _group(dynamics: str, n: int = 5):
    """The vehicle of an ``n``-agent world of one kind, agents 4 m apart."""
    doc = {"name": "g", "dynamics": dynamics, "timestep": 0.05, "duration": 1.0,
           "agents": [{"position": [4.0 * i, 0.0], "goal": [4.0 * i, 10.0], "radius": 1.0}
                      for i in range(n)]}
    return World(mjcbf.load_scene(doc)).groups[0].vehicle


def _states(dynamics: str, k: int, rng: np.random.Generator) -> np.ndarray:
    X = np.empty((k, 4))
    X[:, 0:2] = rng.uniform(-5, 5, (k, 2))
    if dynamics == "double_integrator":
        X[:, 2:4] = rng.uniform(-2, 2, (k, 2))
    else:
        X[:, 2] = rng.uniform(-3 * np.pi, 3 * np.pi, k)       # hinge angles are unwrapped
        X[:, 3] = rng.uniform(0.0 if dynamics == "bicycle" else -0.3, 3.0, k)
    return X


@pytest.mark.parametrize("dynamics", KINDS)
def test_results_are_named_tuples_that_still_unpack(dynamics):
    veh = _group(dynamics)
    X = _states(dynamics, veh.k, np.random.default_rng(0))
    pd = veh.point_dynamics(X)
    assert isinstance(pd, PointDynamics)
    p, v, a, B = pd
    assert p.shape == v.shape == a.shape == (veh.k, 2) and B.shape == (veh.k, 2, veh.nu)
    assert pd.B is B
    rows = veh.input_rows(X, 0.05)
    assert isinstance(rows, InputRows)
    G_in, h_in, G_spd, h_spd = rows
    assert G_in.shape[:2] == h_in.shape and G_spd.shape[:2] == h_spd.shape
    assert rows.h_spd is h_spd


@pytest.mark.parametrize("dynamics", KINDS)
def test_a_state_of_part_of_the_group_is_refused(dynamics):
    veh = _group(dynamics)
    X = _states(dynamics, veh.k - 1, np.random.default_rng(1))
    with pytest.raises(ValueError, match="the group has 5 agents"):
        veh.point_dynamics(X)
    with pytest.raises(ValueError, match="the group has 5 agents"):
        veh.input_rows(X, 0.05)


def test_write_ctrl_takes_rows_and_no_vehicle_has_the_old_extras():
    for dynamics in KINDS:
        cls = type(_group(dynamics, 1))
        assert inspect.signature(cls.write_ctrl).parameters["rows"].default \
            is inspect.Parameter.empty
        assert not hasattr(cls, "f_g") and not hasattr(cls, "nx")
    assert "with_velocity_noise" in Vehicle.__abstractmethods__


@pytest.mark.parametrize("dynamics", KINDS)
def test_velocity_noise_offsets_the_reference_point_velocity(dynamics):
    veh = _group(dynamics)
    rng = np.random.default_rng(2)
    for _ in range(20):
        X = _states(dynamics, veh.k, rng)
        dv = rng.normal(0.0, 0.5, (veh.k, 2))
        dv[0] = 0.0
        X0 = X.copy()
        Y = veh.with_velocity_noise(X, dv)
        assert np.array_equal(X, X0)                              # input untouched
        np.testing.assert_array_equal(Y[0], X[0])                 # dv = 0: unchanged
        before, after = veh.point_dynamics(X), veh.point_dynamics(Y)
        np.testing.assert_allclose(after.v, before.v + dv, atol=1e-12)
        np.testing.assert_array_equal(after.p, before.p)          # position untouched
        if dynamics != "double_integrator":
            assert np.all(np.abs(Y[:, 2] - X[:, 2]) <= np.pi + 1e-12)   # unwrapped heading
            if dynamics == "bicycle":
                assert np.all(Y[:, 3] >= 0.0)                     # forward only
            else:
                # Rolling back, the heading closer to the old one (within 90 degrees).
                assert np.all(np.abs(Y[:, 2] - X[:, 2]) <= 0.5 * np.pi + 1e-12)


@pytest.mark.parametrize("dynamics", ["bicycle", "ackermann"])
def test_velocity_noise_on_a_car_at_rest_that_cancels_keeps_its_heading(dynamics):
    veh = _group(dynamics, 1)
    X = np.array([[0.0, 0.0, 0.7, 1.0]])
    dv = -np.array([[np.cos(0.7), np.sin(0.7)]])                 # w = 0 exactly
    Y = veh.with_velocity_noise(X, dv)
    assert Y[0, 2] == 0.7 and abs(Y[0, 3]) < 1e-15


def test_params_array_dtypes_follow_the_fields():
    ps = [Params(), Params(u_max=2.0, input_sides=8, discrete_guard=False)]
    assert params_array(ps, "u_max").dtype == np.float64
    assert params_array(ps, "input_sides").dtype == np.int64
    assert params_array(ps, "discrete_guard").dtype == np.bool_
    np.testing.assert_array_equal(params_array(ps, "u_max"), [1.0, 2.0])
