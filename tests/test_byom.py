"""mjcbf.attach on a user's own MJCF: agents, radii, actuators and obstacles
read from the model; commands reach MuJoCo as accelerations; a swap to the
antipodes under the safety filter has no MuJoCo contact."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import mjcbf
from mjcbf.errors import MjcbfError
from mjcbf.filter import SafetyFilter
from mjcbf.sim.contacts import ContactMonitor

R_CIRCLE = 3.0


def _agent(i: int, n: int) -> tuple[str, str]:
    """Agents 0-3 spheres on slides (gear = mass), 4-5 cylinders on slides
    (mass 2, gear 1, limited ctrl), 6-7 free spheres (forces)."""
    a = 2.0 * math.pi * i / n
    pos = f"{R_CIRCLE * math.cos(a):.6f} {R_CIRCLE * math.sin(a):.6f} 0.5"
    name = f"bot{i}"
    if i >= 6:
        return (f'<body name="{name}" pos="{pos}"><freejoint/>'
                f'<geom type="sphere" size="0.3" mass="1.5"/></body>'), ""
    geom, gear = ('<geom type="cylinder" size="0.35 0.25" mass="2"/>', 1.0) if i >= 4 else \
        ('<geom type="sphere" size="0.3" mass="0.8"/>', 0.8)
    body = (f'<body name="{name}" pos="{pos}">'
            f'<joint name="{name}x" type="slide" axis="1 0 0"/>'
            f'<joint name="{name}y" type="slide" axis="0 1 0"/>{geom}'
            f'<geom type="box" size="0.05 0.05 0.05" pos="0 0 0.4" mass="0" '
            f'contype="0" conaffinity="0"/></body>')
    acts = "".join(f'<motor name="{name}{c}" joint="{name}{c}" gear="{gear}" '
                   f'ctrlrange="-2.5 2.5"/>' for c in "xy")
    return body, acts


def model_xml(n: int = 8, extra: str = "") -> str:
    parts = [_agent(i, n) for i in range(n)]
    return f"""<mujoco model="users_own">
  <option timestep="0.02" gravity="0 0 0" integrator="Euler"/>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.1" contype="2" conaffinity="2"/>
    <geom name="crate" type="box" size="0.4 0.25 0.5" pos="0.9 -0.4 0.5" euler="0 0 20"/>
    <geom name="lamp" type="box" size="0.3 0.3 0.1" pos="0 0 3"/>
    <geom name="decal" type="box" size="0.3 0.3 0.5" pos="-1 1 0.5" contype="4"
          conaffinity="4"/>
    {extra}
    {''.join(b for b, _ in parts)}
  </worldbody>
  <actuator>{''.join(a for _, a in parts)}</actuator>
</mujoco>"""


def _attach(xml: str | None = None, **kw):
    model = mujoco.MjModel.from_xml_string(xml or model_xml())
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    bodies = [b for b in range(model.nbody) if model.body(b).name.startswith("bot")]
    starts = data.xpos[bodies, :2].copy()
    kw.setdefault("goals", -starts)
    return mjcbf.attach(model, agents="bot*", data=data, **kw), starts


def test_attach_reads_agents_radii_actuators_and_obstacles():
    world, starts = _attach()
    assert world.n == 8 and isinstance(world, mjcbf.World)
    np.testing.assert_allclose(world.radius, [0.3] * 4 + [0.35] * 2 + [0.3] * 2)
    _, P, V = world.read(world.data)
    np.testing.assert_allclose(P, starts, atol=1e-12)   # body origins, not qpos
    assert np.all(V == 0)
    b = world.bindings
    assert [x.free for x in b] == [False] * 6 + [True] * 2
    np.testing.assert_allclose(b[0].scale, [1.0, 1.0])  # gear = mass: ctrl is u
    np.testing.assert_allclose(b[4].scale, [2.0, 2.0])  # mass 2, gear 1
    assert np.all(b[6].ctrl == -1)                      # free: forces
    # The crate only: the floor is a plane, the lamp is above the agents, the
    # decal's contact bits never meet the agents'.
    model = world.model
    assert [model.geom(g).name for g in world.obstacle_geoms] == ["crate"]
    (crate,) = world.scene.obstacles
    assert crate.shape == "box" and crate.size == pytest.approx((0.4, 0.25))
    assert crate.yaw == pytest.approx(math.radians(20))
    assert crate.position == pytest.approx((0.9, -0.4))
    assert all(len(g) == 1 for g in world.agent_geoms)  # the bodies' decor does not collide


def test_obstacle_shapes_from_geoms():
    extra = ('<geom name="ball" type="sphere" size="0.2" pos="2 2 0.5"/>'
             '<geom name="post" type="cylinder" size="0.15 1" pos="-2 2 0.5"/>'
             '<geom name="bar" type="capsule" size="0.1 0.6" pos="2 -2 0.5" '
             'zaxis="0.866025403784 0.5 0"/>'
             '<geom name="log" type="cylinder" size="0.1 0.6" pos="-2 -2 0.5" euler="90 0 0"/>')
    world, _ = _attach(model_xml(extra=extra))
    names = [world.model.geom(g).name for g in world.obstacle_geoms]
    by = dict(zip(names, world.scene.obstacles))
    assert by["ball"].shape == "disc" and by["ball"].radius == pytest.approx(0.2)
    assert by["post"].shape == "disc" and by["post"].radius == pytest.approx(0.15)
    assert by["bar"].shape == "capsule" and by["bar"].length == pytest.approx(1.2)
    assert math.cos(by["bar"].yaw - math.radians(30)) == pytest.approx(1.0, abs=1e-9) or \
        math.cos(by["bar"].yaw - math.radians(30)) == pytest.approx(-1.0, abs=1e-9)
    assert by["log"].shape == "box" and by["log"].size == pytest.approx((0.6, 0.1))


def test_commands_are_accelerations():
    world, _ = _attach()
    f = SafetyFilter(world)
    model, data = world.model, world.data
    U = np.tile([[0.3, -0.2]], (8, 1)) * np.arange(1, 9)[:, None] / 8
    f.apply(data, U)
    mujoco.mj_step(model, data)
    _, _, V = world.read(data)
    np.testing.assert_allclose(V, U * model.opt.timestep, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("n", [8, 4])
def test_swap_under_the_filter_has_no_contact(n):
    """8: spheres, cylinders and free bodies (the crate is a bounding disc to
    the filter); 4: sphere agents only (the crate's rows come from MuJoCo's
    distance to the box itself)."""
    results = {}
    for use in (False, True):
        world, _ = _attach(model_xml(n))
        f = SafetyFilter(world)
        assert f.controller.static.active == (n == 4)
        model, data = world.model, world.data
        monitor = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms)
        for _ in range(1500):
            _, P, V = world.read(data)
            e = world.goal - P
            dist = np.linalg.norm(e, axis=1, keepdims=True)
            u = 2.0 * (e / np.maximum(dist, 1e-9) * np.minimum(1.0, np.sqrt(dist)) - V)
            U = u * np.minimum(1.0, 1.0 / np.maximum(np.linalg.norm(u, axis=1, keepdims=True),
                                                     1e-12))
            if use:
                U, diag = f.filter(data, U)
                # every failure answered: jointly with its neighbours, or by the fallback
                assert diag.fallbacks + diag.joint_resolved == diag.qp_failures
            f.apply(data, U)
            mujoco.mj_step(model, data)
            monitor.update(data)
            if np.all(world.at_goal(world.read(data)[1])):
                break
        mujoco.mj_forward(model, data)
        monitor.update(data)
        rep = monitor.report
        results[use] = (rep.collisions + rep.obstacle_collisions,
                        bool(np.all(world.at_goal(world.read(data)[1]))))
    assert results[False][0] > 0
    assert results[True] == (0, True)


def test_filter_arrays_on_an_attached_world():
    world, _ = _attach()
    f = SafetyFilter(world)
    _, P, V = world.read(world.data)
    nominal = -P / np.linalg.norm(P, axis=1, keepdims=True)   # everyone to the centre
    U1, _ = f.filter(world.data, nominal)
    U2, _ = f.filter_arrays(P, V, nominal)
    np.testing.assert_allclose(U1, U2, rtol=0, atol=1e-12)


def test_agent_list_radius_actuators_and_passive():
    xml = model_xml()
    model = mujoco.MjModel.from_xml_string(xml)
    world = mjcbf.attach(model, agents=["bot5", "bot0", "bot6"], radius=0.5,
                         actuators=[("bot5x", "bot5y"), None, None], passive=["bot6"],
                         params={"u_max": 1.2})
    assert [b.name for b in world.bindings] == ["bot5", "bot0", "bot6"]
    np.testing.assert_array_equal(world.radius, [0.5, 0.5, 0.5])
    assert list(world.controlled) == [0, 1] and world.passive[2]
    assert world.param_array("u_max").tolist() == [1.2, 1.2, 1.2]
    # Swapped actuators: x is driven by "bot5y" (which moves y): refused.
    with pytest.raises(MjcbfError, match="does not drive body 'bot5' along world x"):
        mjcbf.attach(model, agents=["bot5"], actuators=[("bot5y", "bot5x")])


def test_attach_from_a_path_and_reset(tmp_path):
    path = tmp_path / "own.xml"
    path.write_text(model_xml())
    world = mjcbf.attach(path, agents="bot*")
    P0 = world.read(world.data)[1].copy()
    world.data.qpos[:] += 0.1
    world.reset()
    np.testing.assert_allclose(world.read(world.data)[1], P0)


@pytest.mark.parametrize("edit,message", [
    (("bot*", "nobody*"), "agents: no body matches 'nobody\\*'"),
    (('axis="0 1 0"/><geom type="sphere" size="0.3" mass="0.8"/>',
      ('axis="0 1 0"/><joint type="hinge" axis="1 0 0"/><geom type="sphere" size="0.3" '
       'mass="0.8"/>')), "is not an x/y slide or a hinge about z"),
    (('ctrlrange="-2.5 2.5"', 'ctrlrange="-0.5 0.5"'), "cannot reach u_max = 1 m/s\\^2"),
    (('<motor name="bot0y" joint="bot0y"', '<motor name="bot0y" joint="bot0x"'),
     "expected one actuator on joint 'bot0x', found 2"),
    (('<motor name="bot0x" joint="bot0x" gear="0.8"', '<motor name="bot0x" joint="bot0x" gear="0"'),
     "'bot0x': gain x gear is 0: cannot drive body 'bot0' along world x"),
])
def test_user_errors_are_one_line(edit, message):
    xml = model_xml()
    agents = "bot*"
    if edit[0] == "bot*":
        agents = edit[1]
    else:
        xml = xml.replace(edit[0], edit[1], 1)
    model = mujoco.MjModel.from_xml_string(xml)
    with pytest.raises(MjcbfError, match=message) as err:
        mjcbf.attach(model, agents=agents)
    assert "\n" not in str(err.value)


def test_missing_file_and_bad_goals(tmp_path):
    with pytest.raises(MjcbfError, match="model: no such file"):
        mjcbf.attach(tmp_path / "none.xml")
    model = mujoco.MjModel.from_xml_string(model_xml())
    with pytest.raises(MjcbfError, match=r"goals: expected shape \(8, 2\), got \(3, 2\)"):
        mjcbf.attach(model, agents="bot*", goals=np.zeros((3, 2)))
    with pytest.raises(MjcbfError, match=r"radius: expected one value or 8 .one per agent"):
        mjcbf.attach(model, agents="bot*", radius=[0.3] * 3)
