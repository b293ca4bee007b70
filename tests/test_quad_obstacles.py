"""Quadrotors among boxes: the frame lies inside the ball of the agent's
radius (``Quadrotor.within_radius``), so the static rows use that ball's
analytic closest points instead of every obstacle's bounding sphere."""

import mjcbf
from mjcbf.controllers.cbfvo.static import StaticRows
from mjcbf.vehicles.quadrotor import BOX_CORNER
from mjcbf.world import World


def _doc(duration=15.0):
    return {"name": "quad_box", "dynamics": "quadrotor", "method": "cbfvo", "timestep": 0.01,
            "duration": duration, "seed": 0, "params": {"inflation": 0.5},
            "obstacles": [{"shape": "box", "position": [0.0, 0.0, 1.0], "size": [0.1, 0.3, 0.3]}],
            "agents": [{"position": [-1.5, 0.45, 0.05], "goal": [1.5, 0.45, 1.0]},
                       {"position": [1.5, -0.45, 0.05], "goal": [-1.5, -0.45, 1.0]}]}


def test_quadrotor_rows_use_the_ball_not_the_bounding_sphere():
    world = World(mjcbf.load_scene(_doc()))
    assert all(a.radius > BOX_CORNER for a in world.scene.agents)
    rows = StaticRows(world)
    assert rows.exact and not rows.as_disc.any()


def test_quadrotors_pass_a_box_without_contact():
    m = mjcbf.run(mjcbf.load_scene(_doc())).metrics
    assert m["success"] and m["collisions"] == 0 and m["obstacle_collisions"] == 0
    assert m["quadrotor"]["crashes"] == 0 and m["qp_failures"] == 0
