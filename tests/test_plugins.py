"""Plug-ins from outside the package: a method, an obstacle shape and a metric,
each one module of a separate (toy) distribution, registered through entry
points only — no edit of mjcbf. (Vehicles: tests/test_vehicle_registry.py;
formations: tests/test_formations.py.)"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import mjcbf
from mjcbf.controllers import METHODS
from mjcbf.experiments.spec import RunSpec
from mjcbf.experiments.tables import aggregate, format_markdown
from mjcbf.shapes import SHAPES
from mjcbf.sim.metrics import METRICS

METHOD = '''
"""A method that drives straight at the goal (no avoidance)."""
import numpy as np
from mjcbf.controllers.base import Controller


class Straight(Controller):
    name = "straight"

    def compute(self, data):
        states, _, _ = self.observe(data)
        out = []
        for gi, (g, X, rows) in enumerate(zip(self.world.groups, states, self.controlled_rows)):
            U = self.reference(gi, X, self.world.goal[g.index], self.world.scene.timestep)
            out.append(U[rows])
        return out


def make(world):
    return Straight(world)
'''

SHAPE = '''
"""A vertical post: a cylinder, planar-identical to a disc."""
import numpy as np
from mjcbf.shapes.base import Shape


class Post(Shape):
    name = "post"
    is_disc = True
    fields = ("radius",)

    def parse(self, f):
        return {"radius": f.number("radius", positive=True)}

    def document(self, o):
        return {"radius": o.radius}

    def bounding_radius(self, o):
        return o.radius

    def signed_distance(self, o, point):
        return float(np.linalg.norm(point - np.array(o.position)) - o.radius)

    def add_geom(self, body, o, z, **common):
        body.add("geom", type="cylinder", size=[o.radius, max(z, 0.5)], **common)
'''

METRIC = '''
"""Mean speed of the controlled agents over the run, in [m/s]."""
import numpy as np


def mean_speed(record):
    vel = np.asarray(record.trajectory["vel"])[:, record.world.controlled]
    return float(np.linalg.norm(vel, axis=2).mean())
'''


@pytest.fixture
def toyplug(tmp_path, monkeypatch):
    pkg = tmp_path / "toyplug"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name, text in (("method", METHOD), ("shape", SHAPE), ("metric", METRIC)):
        (pkg / f"{name}.py").write_text(textwrap.dedent(text))
    dist = tmp_path / "toyplug-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: toyplug\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(textwrap.dedent("""
        [mjcbf.methods]
        straight = toyplug.method:make

        [mjcbf.shapes]
        post = toyplug.shape:Post

        [mjcbf.metrics]
        mean_speed = toyplug.metric:mean_speed
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    for reg in (METHODS, SHAPES, METRICS):
        reg.refresh()
    yield
    METHODS.unregister("straight")
    SHAPES.unregister("post")
    METRICS.unregister("mean_speed")


SCENE = {"name": "plug", "duration": 30.0, "method": "straight",
         "agents": [{"position": [-4.0, 0.0], "goal": [4.0, 0.0]}],
         "obstacles": [{"shape": "post", "position": [0.0, 3.0], "radius": 0.5}]}


def test_method_shape_and_metric_from_entry_points(toyplug):
    assert {"straight"} <= set(METHODS.names()) and "post" in SHAPES.names()
    scene = mjcbf.load_scene(SCENE)
    res = mjcbf.run(scene)
    m = res.metrics
    assert m["method"] == "straight" and m["success"] and m["obstacle_collisions"] == 0
    assert 0.3 < m["mean_speed"] < 1.0
    # The post is a MuJoCo cylinder geom of the obstacle's radius.
    geom = res.world.model.geom(int(res.world.obstacle_geoms[0]))
    assert geom.type == 5 and np.isclose(geom.size[0], 0.5)   # mjGEOM_CYLINDER
    # The metric gets a column of the sweep tables, without naming it anywhere.
    spec = RunSpec(scene="scenes/circle2.toml", agents=2, method="straight", seed=0)
    rows = aggregate([(spec, m)])
    assert rows[0]["mean_speed_mean"] == pytest.approx(m["mean_speed"])
    assert "mean_speed_mean" in format_markdown(rows)


def test_an_unknown_shape_lists_the_plugins(toyplug):
    doc = dict(SCENE, obstacles=[{"shape": "ring", "position": [0.0, 3.0], "radius": 0.5}])
    with pytest.raises(mjcbf.SceneError, match="post"):
        mjcbf.load_scene(doc)
