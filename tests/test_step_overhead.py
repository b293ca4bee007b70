"""The shortcuts that cut the CBF-VO step's fixed Python cost give what the
plain code gives: cached constants of the fused step, lazily unpacked row
blocks, the closest-point query inside the compiled step, and the double
integrator's slice reads and writes of MjData (issue 17)."""

import mujoco
import numpy as np
import pytest

from mjcbf.controllers import make_controller
from mjcbf.controllers.cbfvo import CbfVoController
from mjcbf.controllers.cbfvo.step import packed_blocks
from mjcbf.qp import packed
from mjcbf.qp.rows import LazyRowBlock, RowBlock, keep_rows, polygon_best, polygon_keep
from mjcbf.scenefile import load_scene
from mjcbf.state import index_span
from mjcbf.vehicles.base import InputRows
from mjcbf.vehicles.double_integrator import pair_slice
from mjcbf.world import World


def test_polygon_best_and_keep_rows_are_polygon_keep():
    rng = np.random.default_rng(0)
    for r, nv in ((8, 16), (16, 16), (5, 3)):
        G = rng.normal(size=(7, r, 2))
        verts = rng.normal(size=(7, nv, 2))
        h = rng.normal(size=(7, r)) + np.where(rng.random((7, r)) < 0.3, 10.0, 0.0)
        keep = polygon_keep(G, h, verts, 1e-6)
        assert keep.any() and not keep.all()
        assert np.array_equal(keep_rows(polygon_best(G, verts), h, 1e-6), keep)
    # Without vertices no row can bind.
    assert not keep_rows(polygon_best(G, np.empty((7, 0, 2))), h, 1e-6).any()


def test_packed_results_unpack_to_the_blocks():
    rng = np.random.default_rng(1)
    k, Qc, Qv, Qs, Qi = 3, 4, 2, 5, 6
    hmin_a, Gc, bc, sc, Gv, bv, wv, Gs, hs, Gi, hi = (
        rng.normal(size=s) for s in (k, (Qc, 2), Qc, Qc, (Qv, 2), Qv, Qv, (Qs, 2), Qs,
                                     (Qi, 2), Qi))
    answer, status, nc, nv, ns, ni, jc = (rng.integers(0, 9, size=s)
                                          for s in (k, k, Qc, Qv, Qs, Qi, Qc))
    qb, qi = rng.normal(size=17), rng.integers(-1, 9, size=4 * k)   # (group_step's layout)
    fb, ib = packed.pack((hmin_a, Gc.ravel(), bc, sc, Gv.ravel(), bv, wv, Gs.ravel(),
                          hs, Gi.ravel(), hi, qb), (answer, status, nc, nv, ns, ni, jc, qi))
    got = [packed.unpack(fb, ib, k, Qc, Qv, Qs, Qi, b) for b in range(5)]
    assert np.array_equal(packed.unpack(fb, ib, k, Qc, Qv, Qs, Qi, 5), jc)
    for x, y in zip(packed.problems_of(fb, ib, k, Qc, Qv, Qs, Qi), (qb, qi)):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    for x, y in zip(got[0], (hmin_a, answer, status)):
        assert np.array_equal(x, y)
    for block, want in zip(got[1:], ((Gc, bc, nc, sc), (Gv, bv, nv, wv), (Gs, hs, ns),
                                     (Gi, hi, ni))):
        for x, y in zip(block, want):
            assert x.dtype == y.dtype and np.array_equal(x, y)
        assert block[0].flags.c_contiguous
    assert got[3][3].shape == got[4][3].shape == (0,)


def test_packed_problems_and_audit_are_the_controllers(monkeypatch):
    """circle12 with PIQP: each problem the compiled step packs is the one
    the controller's _solve builds from the unpacked blocks (the same bytes),
    and packed.audit counts what RowBlock.violators counts, for the applied
    inputs and for random ones, with and without exempt agents."""
    from mjcbf.controllers.cbfvo import rest
    from mjcbf.qp import problem

    seen = []
    original = rest.finish

    def finish(ctrl, gi, veh, X_all, U_ref, plan, res, write=None):
        seen.append((ctrl.k_u[plan.idx].copy(), U_ref.copy(), res))
        return original(ctrl, gi, veh, X_all, U_ref, plan, res, write)

    monkeypatch.setattr(rest, "finish", finish)
    scene = load_scene("scenes/circle12.toml")
    world = World(scene)
    ctrl = make_controller(scene.method, world)
    for _ in range(120):
        ctrl(world.model, world.data)
        mujoco.mj_step(world.model, world.data)
    rng = np.random.default_rng(4)
    checked = 0
    for k_u, U_ref, res in seen:
        U, fb, ib = res[:3]
        k = len(U_ref)
        sizes = res[9:13]
        assert len(res) == 13
        qb, qi = packed.problems_of(fb, ib, k, *sizes)
        hard, soft, speed, inputs = packed_blocks(k, fb, ib, sizes)
        offs = [b._offsets() for b in (soft, hard, speed, inputs)]
        for n in range(k):
            got = packed.packed_problem(qb, qi, n)
            if got is None:
                continue
            (v0, v1), (c0, c1), (s0, s1), (i0, i1) = ((o[n], o[n + 1]) for o in offs)
            E2, E1 = np.zeros((0, 2)), np.zeros(0)
            want = problem.agent_arrays(U_ref[n], float(k_u[n]), False, soft.G, soft.h, soft.w,
                                        v0, v1, E2, E1, E1, hard.G, hard.h, c0, c1, E2, E1,
                                        speed.G, speed.h, s0, s1, inputs.G, inputs.h, i0, i1)
            for x, y in zip(got[:4], want):
                assert x.shape == y.shape and x.tobytes(order="F") == y.tobytes(order="F")
            assert got[0].flags.f_contiguous and got[2].flags.f_contiguous
            assert got[4] == v1 - v0
            checked += 1
        for V in (U, rng.normal(size=U.shape) * 2.0):
            for exempt in (None, rng.random(k) < 0.5):
                ex = np.zeros(0, dtype=bool) if exempt is None else exempt
                assert packed.audit(fb, ib, k, sizes[0], V, 1e-6, ex) == \
                    hard.violators(V, 1e-6, exempt)
    assert checked > 100


def test_lazy_row_block_loads_once_on_first_read():
    G = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    h, owner, w = np.array([1.0, 2.0, 0.5]), np.array([0, 0, 1]), np.array([2.0, 1.0, 1.0])
    calls = []

    def load(*args):
        calls.append(args)
        return G, h, owner, w

    lazy = LazyRowBlock(2, load, "a", 1)
    plain = RowBlock(G, h, owner, 2, w)
    assert calls == [] and isinstance(lazy, RowBlock) and lazy.k == 2
    assert len(lazy) == 3 and calls == [("a", 1)]
    U = np.array([[2.0, 0.0], [0.0, 0.0]])
    assert np.array_equal(lazy.violated(U), plain.violated(U))
    assert lazy.range(1) == plain.range(1) == (2, 3)
    for x, y in zip(lazy.rows_of(0), plain.rows_of(0)):
        assert np.array_equal(x, y)
    assert len(calls) == 1 and lazy.G is G and lazy.w is w
    with pytest.raises(AttributeError):
        lazy.other  # noqa: B018


def test_pair_slice_and_index_span():
    assert pair_slice(np.array([4, 6, 8]), np.array([5, 7, 9])) == slice(4, 10)
    assert pair_slice(np.array([0, 3]), np.array([1, 4])) is None     # a gap
    assert pair_slice(np.array([0, 2]), np.array([2, 3])) is None     # not interleaved
    assert pair_slice(np.array([-1, 1]), np.array([0, 2])) is None    # no address
    assert pair_slice(np.zeros(0, dtype=int), np.zeros(0, dtype=int)) is None
    assert index_span(np.array([3, 4, 5])) == slice(3, 6)
    for idx in (np.array([0, 2, 3]), np.array([1, 0]), np.zeros(0, dtype=int)):
        assert index_span(idx) is idx


def _world(name="circle4"):
    return World(load_scene(f"scenes/{name}.toml"))


def test_double_integrator_reads_and_writes_as_the_fancy_indexing_does():
    world = _world()
    veh, data = world.groups[0].vehicle, world.data
    rng = np.random.default_rng(2)
    data.qpos[:] = rng.normal(size=data.qpos.shape)
    data.qvel[:] = rng.normal(size=data.qvel.shape)
    assert veh._qpos_xy is not None and veh._ctrl_xy is not None
    want = np.stack([data.qpos[veh.qx], data.qpos[veh.qy], data.qvel[veh.dx],
                     data.qvel[veh.dy]], axis=1)
    assert np.array_equal(veh.read_state(data), want)
    U = rng.normal(size=(veh.k, 2))
    for rows in (np.arange(veh.k), np.arange(veh.k)[::-1].copy(),
                 np.arange(veh.k, dtype=np.int32), np.array([2, 0])):
        data.ctrl[:] = 0.0
        veh.write_ctrl(data, U[:len(rows)], rows)
        ref = np.zeros_like(data.ctrl)
        ref[veh.ax[rows]] = U[:len(rows), 0]
        ref[veh.ay[rows]] = U[:len(rows), 1]
        assert np.array_equal(data.ctrl, ref), rows
    # Addresses that do not interleave take the fancy indexing.
    veh._qpos_xy = veh._qvel_xy = veh._ctrl_xy = None
    assert np.array_equal(veh.read_state(data), want)
    veh.write_ctrl(data, U, np.arange(veh.k))
    assert np.array_equal(data.ctrl[veh.ax], U[:, 0])


def _commands(scene, steps, fused, patch=None, monkeypatch=None):
    """Per step: ctrl, and each group's answers and rows; the statistics."""
    monkeypatch.setattr(CbfVoController, "use_fused", fused)
    monkeypatch.setattr(CbfVoController, "use_whole", False)   # (tests/test_whole_step.py)
    world = World(scene)
    ctrl = make_controller(scene.method, world)
    if patch is not None:
        patch(world)
    out = []
    for _ in range(steps):
        ctrl(world.model, world.data)
        out.append((world.data.ctrl.tolist(), [
            (g.answer.tolist(), g.hard.G.tolist(), g.hard.h.tolist(), g.hard.w.tolist(),
             g.soft.h.tolist(), g.soft.w.tolist(), g.speed.h.tolist(), g.inputs.h.tolist())
            for g in ctrl.last]))
        mujoco.mj_step(world.model, world.data)
    return out, (ctrl.stats.exact_solves, ctrl.stats.qp_solves, ctrl.closed_form_solves,
                 ctrl.pairs_considered, ctrl.static.queries), ctrl


@pytest.mark.parametrize("name, steps", [("pillars", 120), ("corridor", 60)])
def test_closest_points_in_the_compiled_step_equal_the_unfused_path(name, steps, monkeypatch):
    """Boxes and capsules (and discs in pillars): the fused step finds the
    closest points itself; rows, answers, inputs and query counts as unfused."""
    scene = load_scene(f"scenes/{name}.toml", overrides=['params.qp_solver="exact"'])
    a, sa, _ = _commands(scene, steps, False, monkeypatch=monkeypatch)
    b, sb, ctrl = _commands(scene, steps, True, monkeypatch=monkeypatch)
    assert all(p is not None and p.query is not None for p in ctrl._plans)
    assert sa == sb and sa[-1] > 0
    for t, (x, y) in enumerate(zip(a, b)):
        assert x == y, f"step {t} differs"


def test_vehicle_arrays_that_are_not_frozen_are_converted_every_step(monkeypatch):
    """A vehicle returning fresh input rows every step: nothing is cached,
    and the step is the same as with the double integrator's frozen rows."""
    scene = load_scene("scenes/circle4.toml", overrides=['params.qp_solver="exact"'])

    def fresh_rows(world):
        veh = world.groups[0].vehicle
        rows_of = veh.input_rows
        veh.input_rows = lambda X, dt: InputRows(*(np.array(x) for x in rows_of(X, dt)))

    a, sa, plain = _commands(scene, 40, True, monkeypatch=monkeypatch)
    b, sb, ctrl = _commands(scene, 40, True, fresh_rows, monkeypatch)
    assert len(plain._args._consts) == 1 and len(ctrl._args._consts) == 0
    assert sa == sb and a == b


def _reference3_numpy(X, goals, prev, p_gain, d_gain, v_pref, u_max, dt):
    """DoubleIntegrator3D.reference as numpy wrote it before the compiled law."""
    err = goals - X[:, 0:3]
    prev = err if prev is None else prev
    dist = np.linalg.norm(err, axis=1, keepdims=True)
    unit = np.divide(err, dist, out=np.zeros_like(err), where=dist > 1e-12)
    u = (p_gain[:, None] * (v_pref[:, None] * unit - X[:, 3:6])
         + d_gain[:, None] * (err - prev) / dt)
    return np.clip(u, -u_max[:, None], u_max[:, None]), err


def test_compiled_pd_law_in_3d_is_the_numpy_form():
    from mjcbf.vehicles.double_integrator import pd_law

    rng = np.random.default_rng(7)
    for scale in (1e-6, 1.0, 30.0):
        k = 9
        X = rng.normal(size=(k, 6)) * scale
        goals = rng.normal(size=(k, 3)) * scale
        goals[0] = X[0, :3]                       # at the goal: no direction
        prev = rng.normal(size=(k, 3)) * scale
        gains = [rng.uniform(0.1, 2.0, k) for _ in range(4)]
        for first in (True, False):
            want = _reference3_numpy(X, goals, None if first else prev, *gains, 0.05)
            got = pd_law(X, goals, goals - X[:, :3] if first else prev, *gains, 0.05)
            assert got[0].tobytes() == want[0].tobytes()
            assert got[1].tobytes() == want[1].tobytes()
