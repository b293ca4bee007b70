"""The uneven split of the sampled braking row (mjcbf.controllers.cbfvo.pinning)."""

import math

import numpy as np
import pytest

import mjcbf
from mjcbf import barriers
from mjcbf.controllers.cbfvo import pinning

DT = 0.05
CAP = math.cos(math.pi / 16)


def test_nonbraking_h_is_the_braking_barrier_with_the_agents_capacity():
    rng = np.random.default_rng(0)
    P_i, V_i = rng.normal(size=(4, 2)) * 3, rng.normal(size=(4, 2))
    P_o, V_o = rng.normal(size=(5, 2)) * 3 + 8, rng.normal(size=(5, 2))
    R_i, R_o, cap = rng.uniform(0.3, 0.6, 4), rng.uniform(0.2, 1.0, 5), rng.uniform(0.5, 2, 4)
    h = pinning.nonbraking_h(P_i, V_i, R_i, cap, P_o, V_o, R_o)
    for k in range(4):
        ref = [barriers.h_brake(P_o[o] - P_i[k], V_o[o] - V_i[k], R_i[k] + R_o[o], cap[k])[0]
               for o in range(5)]
        assert h[k] == pytest.approx(min(ref), rel=1e-12)
    assert np.all(np.isinf(pinning.nonbraking_h(P_i, V_i, R_i, cap, P_o[:0], V_o[:0], R_o[:0])))


def test_pins_ramp_from_the_range_to_contact_and_are_off_at_zero_range():
    h = np.array([-0.1, 0.0, 0.5, 1.0, 3.0, 0.2])
    rng = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.0])
    np.testing.assert_allclose(pinning.pins(h, rng, 0.5), [0.5, 0.5, 0.25, 0.0, 0.0, 0.0])


def _squeeze(pin_range, s0=1.0, w=0.5, gap_wall=0.002, h_pair=0.1):
    """Agent 0 moving at s0 toward a disc obstacle it can just stop short of
    (h_c = gap_wall), agent 1 closing on it from behind at w (h_c = h_pair)."""
    d_o = 1.1 + s0 ** 2 / (2 * CAP) + gap_wall
    d = 1.1 + w ** 2 / (2 * CAP) + h_pair
    doc = {"name": "pin_squeeze", "dynamics": "double_integrator", "method": "cbfvo",
           "timestep": DT, "duration": 0.05, "seed": 0, "params": {"pin_range": pin_range},
           "obstacles": [{"shape": "disc", "position": [-d_o, 0.0], "radius": 0.5}],
           "agents": [{"position": [0.0, 0.0], "goal": [-9.0, 0.0], "velocity": [-s0, 0.0]},
                      {"position": [d, 0.0], "goal": [-9.0, 0.0], "velocity": [-s0 - w, 0.0]}]}
    return mjcbf.run(mjcbf.load_scene(doc)).metrics


def test_the_uneven_split_resolves_a_wall_and_neighbour_squeeze():
    """Even split: the wall's row and agent 0's half of the pair's row leave it
    no admissible input (a certified conflict). With agent 0 pinned, agent 1
    takes more of the pair's row and both QPs are solved exactly."""
    even = _squeeze(0.0)
    assert even["qp_failures"] == 1 and even["qp_conflicts"] == 1
    uneven = _squeeze(0.1)
    assert uneven["qp_failures"] == 0 and uneven["min_h_c"] >= 0.0


def test_pin_parameters_are_validated():
    with pytest.raises(mjcbf.MjcbfError, match="params.pin_share"):
        mjcbf.Params(pin_share=1.5)
    with pytest.raises(mjcbf.MjcbfError, match="params.pin_range"):
        mjcbf.Params(pin_range=-1.0)
