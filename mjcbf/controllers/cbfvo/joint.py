"""Conflicts resolved jointly: one QP over an agent whose own QP has no
solution and its controlled neighbours, with their pair rows un-split
(``params.joint_conflicts``; sampled braking rows only).

Two controlled agents ``i``, ``j`` split the sampled braking row of their pair
(:func:`mjcbf.barriers.sampled_brake_row`, share 2): ``i`` keeps
``G_i u_i <= b_i``, ``j`` keeps ``G_j u_j <= b_j``, and the pair's barrier
condition is their **sum**, ``G_i u_i + G_j u_j <= b_i + b_j`` (the pair's
true next-step radial velocity is the mean of the halves, and ``phi`` of
``docs/safety.md`` is concave, so the mean of the two ``s*`` suffices; the
uneven split's shifts cancel in the sum). The split asks each agent for its
half alone. An agent between a wall and a neighbour, or between two
neighbours, can be asked for more than its input set gives although the
neighbour could brake more: the certified conflicts of ``docs/safety.md``.

For each cluster (the agents whose QP failed this step and their controlled
neighbours of the same group with a row against them, merged where they
share one) this module solves

    min  sum_m k_u,m |u_m - u0_m|^2
    s.t. each member's hard rows against objects outside the cluster,
         its speed and input-set rows,
         the un-split row of every pair inside the cluster with a row,

where ``u0`` are the inputs the step had computed (the fallback's for the
failed agents). This is the smallest change of those inputs under which every
pair keeps its barrier condition: pairs inside the cluster through their
sum, pairs with outsiders through each side's own half (the outsider's own QP
keeps its half), obstacles and passive agents through the full row. Where it
has a solution (PIQP, audited against every row; with ``params.qp_solver =
"exact"`` first :func:`mjcbf.qp.projection.project`, whose certified
optima only are taken, the rest going to PIQP) the members take it and the
fallback's answers are withdrawn. Where not, with ``params.conflict_fallback
= "cluster"`` (the default), the cluster grows by every controlled agent
joined to it through pair rows, transitively (:func:`component`; not the
agents another cluster's joint QP set this step), since the halves of its
pairs with them may be what binds, and the grown cluster is solved the same
way. Where that has no solution either, :func:`mjcbf.qp.farkas.certificate`
tells whether the cluster's rows admit no input of the members' polygons at
all (``joint_infeasible``: no inputs of these agents keep every barrier
condition of that step, the other agents' halves as they are) or the solver
failed, and one relaxed QP over the cluster's rows (:func:`relaxed`) replaces
the members' own fallbacks. ``"agent"`` (the previous behaviour) does
neither: the failed agents keep their own fallbacks.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ... import qp
from ...barriers import _EPS, sampled_brake_row
from ...qp import farkas
from ...qp.projection import project
from ...qp.rows import RowBlock
from .fallback import FIRM

ANSWER = 6
"""``GroupStep.answer`` of the agents a joint QP set."""
RELAXED = 7
"""``GroupStep.answer`` of the agents a cluster's relaxed QP set."""


def clusters(failed: list[int], hard: RowBlock, idx: np.ndarray) -> list[list[int]]:
    """Clusters (sorted local indices, >= 2 each) of the failed agents
    ``failed`` (local indices) and their controlled neighbours in the group
    (``idx``: scene index of each local agent, (k,)): the rows of share 2 in
    ``hard`` name them."""
    local = {int(g): n for n, g in enumerate(idx.tolist())}
    parent = {}

    def root(a):
        while parent.setdefault(a, a) != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for n in failed:
        root(n)
        t0, t1 = hard.range(n)
        mine = hard.obj[t0:t1][hard.w[t0:t1] == 2.0]
        for j in mine.tolist():
            m = local.get(int(j))
            if m is not None and m != n:
                parent[root(m)] = root(n)
    comps: dict[int, list[int]] = {}
    for a in parent:
        comps.setdefault(root(a), []).append(a)
    return [sorted(c) for c in sorted(comps.values(), key=min) if len(c) > 1]


def _rows_outside(block: RowBlock, n: int, inside: set[int]
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Agent ``n``'s rows of ``block`` against objects not in ``inside``:
    ``(G, h, w)``, ``w`` the rows' shares."""
    t0, t1 = block.range(n)
    G, h, w = block.G[t0:t1], block.h[t0:t1], block.w[t0:t1]
    if not inside or block.obj.shape[0] == 0:
        return G, h, w
    keep = np.array([int(j) not in inside for j in block.obj[t0:t1].tolist()], dtype=bool)
    return G[keep], h[keep], w[keep]


class JointQP(NamedTuple):
    """A cluster's joint QP (:func:`_joint_qp`) and what its relaxed QP needs."""

    x: np.ndarray | None    # its answer (nu m,), or None: no solution meets every row
    G: np.ndarray           # its rows G x <= h (r, nu m), (r,)
    h: np.ndarray
    slack_w: np.ndarray     # (r,) each row's slack weight in the relaxed QP (inf: stays hard)
    joint_h: list[float]    # the right sides of the un-split pair rows (the last rows)
    u0: np.ndarray          # the members' inputs before (nu m,)


def pair_row(ctrl, a: int, b: int, P: np.ndarray, V: np.ndarray, p: np.ndarray,
             v: np.ndarray, acc: np.ndarray, B: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, float]:
    """The un-split sampled row of the pair of scene agents ``a``, ``b``:
    ``(G_a (nu,), G_b (nu,), b_a + b_b)`` such that
    ``G_a u_a + G_b u_b <= b_a + b_b``. ``P``, ``V`` (M, d): the objects'
    positions [m] and velocities [m/s]; ``p``, ``v``, ``acc``, ``B``: the two
    agents' reference points (2, d), velocities, drifts (2, d) and input maps
    (2, d, nu), ``a``'s first."""
    delta = float(ctrl.R[a] + ctrl.R[b])
    cap = float(min(ctrl.cap[a], ctrl.cap[b]))
    row = _half_row if P.shape[1] == 2 else _half_row_nd
    Ga, ba = row(P[b] - p[0], V[b] - v[0], acc[0], B[0], delta, cap, float(ctrl.alpha_c[a]),
                 ctrl.dt)
    Gb, bb = row(P[a] - p[1], V[a] - v[1], acc[1], B[1], delta, cap, float(ctrl.alpha_c[b]),
                 ctrl.dt)
    return Ga, Gb, float(ba + bb)


def _half_row_nd(p, v, acc, B, delta, cap, alpha, dt) -> tuple[np.ndarray, float]:
    """One agent's half ``(G (nu,), b)`` of a pair's sampled row (share 2), by
    :func:`mjcbf.barriers.sampled_brake_row`."""
    _, G, b = sampled_brake_row(p, v, acc, B, delta, cap, alpha, dt, share=2.0)
    return G, b


def _half_row(p, v, acc, B, delta, cap, alpha, dt) -> tuple[np.ndarray, float]:
    """:func:`_half_row_nd` in the plane on Python floats: the same
    operations in the same order as :func:`mjcbf.barriers.sampled_brake_row`
    (to the bit: tests/test_joint_conflicts.py), without numpy's cost per call on
    2-vectors (~40 us against ~4, once per agent of each pair in a joint QP)."""
    p0, p1 = p.tolist()
    v0, v1 = v.tolist()
    a0, a1 = acc.tolist()
    (b00, *r0), (b10, *r1) = B.tolist()
    # (0.0 + ...: einsum's sums start from zero, which turns a leading -0.0 into 0.0)
    d = math.sqrt(0.0 + p0 * p0 + p1 * p1)
    n = max(d, _EPS)
    h0, h1 = p0 / n, p1 / n
    proj = 0.0 + v0 * h0 + v1 * h1
    nv = min(proj, 0.0)
    h = d - delta - nv * nv / (2.0 * cap)
    ad = alpha * dt
    gamma = min(1.0, ad) if ad == ad else ad   # (np.minimum's NaN, which min() drops)
    rest = d - delta - (1.0 - gamma) * h
    s_star = -cap * (math.sqrt(dt * dt + 2.0 * rest / cap) - dt) if rest >= 0.0 else -rest / dt
    c = 2.0 * dt
    G = np.array([c * (0.0 + h0 * b00 + h1 * b10)]
                 + [c * (0.0 + h0 * x + h1 * y) for x, y in zip(r0, r1)])
    return G, proj - c * (0.0 + h0 * a0 + h1 * a1) - s_star


def resolve_group(ctrl, gi: int, veh, X_all, rows: np.ndarray, idx: np.ndarray, U: np.ndarray,
                  answer: np.ndarray, hard: RowBlock, speed: RowBlock, inputs: RowBlock
                  ) -> np.ndarray | None:
    """The controller's step for group ``gi`` after its QPs: the failed ones
    (``ctrl._failed``) solved jointly with :func:`resolve` when
    ``params.joint_conflicts`` is set and the group has sampled pair rows;
    the agents (k,) a joint QP set, or ``None``."""
    if not (ctrl._failed and ctrl.joint and ctrl.modes[gi] == "sampled" and len(hard.obj)):
        return None
    return resolve(ctrl, veh, X_all, rows, idx, U, answer, hard, speed, inputs, ctrl._failed,
                   *ctrl._PV)


def resolve(ctrl, veh, X_all, rows: np.ndarray, idx: np.ndarray, U: np.ndarray,
            answer: np.ndarray, hard: RowBlock, speed: RowBlock, inputs: RowBlock,
            failed: list[int], P: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Solve the clusters of ``failed`` jointly (module doc); ``U`` (k, nu) and
    ``answer`` (k,) are updated in place for the clusters that have a
    solution, and the controller's stats count them.

    Returns:
        (k,) bool: the agents a joint QP set (their split rows against the
        other members no longer apply; their inputs were audited here).
    """
    st = ctrl.stats
    k, nu = U.shape
    done = np.zeros(k, dtype=bool)
    comps = clusters(failed, hard, idx)
    verts = veh.input_vertices(X_all)
    fails = set(failed)
    # A failed agent with no controlled neighbour of the group is its own
    # "joint" QP: it failed, and its rows get the same certificate test.
    for n in sorted(fails.difference(*comps)):
        st.joint_failed += 1
        if verts is not None and farkas.certificate(
                *_own_rows(n, hard, speed, inputs), [verts[rows[n]]]) is not None:
            st.joint_infeasible += 1
    if not comps:
        return done
    pts = veh.point_dynamics(X_all)
    tries = {}
    for comp in comps:
        tries[tuple(comp)] = _joint_qp(ctrl, comp, idx, rows, U, hard, speed, inputs, P, V, pts)
        if tries[tuple(comp)].x is not None:
            _accept(ctrl, comp, tries[tuple(comp)].x, U, answer, done, fails)
    # With conflict_fallback = "cluster", a cluster whose joint QP failed grows
    # by every controlled agent joined to it through pair rows (but those a
    # joint QP set above): its pairs with them were split, and their halves
    # may be what binds.
    grown = _merged([component(c, hard, idx, done) if _cluster(ctrl, idx, c) else c
                     for c in comps if tries[tuple(c)].x is None])
    for comp in grown:
        key = tuple(comp)
        if key not in tries:
            tries[key] = _joint_qp(ctrl, comp, idx, rows, U, hard, speed, inputs, P, V, pts)
        jq = tries[key]
        if jq.x is not None:
            _accept(ctrl, comp, jq.x, U, answer, done, fails)
            continue
        n_fail = len(fails.intersection(comp))
        st.joint_failed += n_fail
        if verts is not None and farkas.certificate(
                jq.G, jq.h, [verts[rows[n]] for n in comp]) is not None:
            st.joint_infeasible += n_fail
        if _cluster(ctrl, idx, comp):
            x = relaxed(jq, float(ctrl.k_u[idx[comp]].max()), ctrl.pool)
            if x is not None:
                for n in fails.intersection(comp):
                    if answer[n] == 4:   # (a relaxed QP answers it after all)
                        st.fallback_brake -= 1
                        st.fallback_relaxed += 1
                st.joint_relaxed += n_fail
                U[comp] = x.reshape(len(comp), nu)
                answer[comp] = RELAXED
    return done


def _cluster(ctrl, idx: np.ndarray, comp: list[int]) -> bool:
    """Does the cluster ``comp`` take ``params.conflict_fallback = "cluster"``
    (growth, then its own relaxed QP), by its first member's parameters?"""
    return ctrl.world.params[int(idx[comp[0]])].conflict_fallback == "cluster"


def _accept(ctrl, comp: list[int], x: np.ndarray, U: np.ndarray, answer: np.ndarray,
            done: np.ndarray, fails: set[int]) -> None:
    """Members ``comp`` take the joint QP's answer ``x`` (nu m,); the failed
    ones' fallback answers are withdrawn."""
    st = ctrl.stats
    for n in comp:
        if n in fails and answer[n] != ANSWER:
            if answer[n] == 3:
                st.fallback_relaxed -= 1
            elif answer[n] == 4:
                st.fallback_brake -= 1
            st.joint_resolved += 1
    U[comp] = x.reshape(len(comp), U.shape[1])
    answer[comp] = ANSWER
    done[comp] = True


def component(comp: list[int], hard: RowBlock, idx: np.ndarray,
              exclude: np.ndarray) -> list[int]:
    """The cluster ``comp`` (local indices) and every controlled agent of the
    group joined to it through pair rows (share 2), transitively, but the
    agents ``exclude`` (k,) marks (sorted local indices)."""
    local = {int(g): n for n, g in enumerate(idx.tolist())}
    out, todo = set(comp), list(comp)
    while todo:
        n = todo.pop()
        t0, t1 = hard.range(n)
        for j in hard.obj[t0:t1][hard.w[t0:t1] == 2.0].tolist():
            m = local.get(int(j))
            if m is not None and m not in out and not exclude[m]:
                out.add(m)
                todo.append(m)
    return sorted(out)


def _merged(comps: list[list[int]]) -> list[list[int]]:
    """``comps`` with every two that share an agent merged (sorted, by first agent)."""
    out: list[set[int]] = []
    for c in comps:
        c = set(c)
        for other in [o for o in out if o & c]:
            c |= other
            out.remove(other)
        out.append(c)
    return sorted((sorted(c) for c in out), key=min)


def _joint_qp(ctrl, comp, idx, rows, U, hard, speed, inputs, P, V, pts):
    """The joint QP of the cluster ``comp`` (module doc), solved: a
    :class:`JointQP`. The slack weights of its relaxed QP are those of the
    agent's own (:func:`.fallback.relaxed_of_agent`): ``hard_slack_weight``
    on rows against controlled agents and on speed rows, ``FIRM`` times that
    on rows against objects that do not brake (obstacles, passive agents);
    the input-set rows stay hard."""
    p_all, v_all, acc_all, B_all = pts
    nu = U.shape[1]
    members = {int(idx[n]): q for q, n in enumerate(comp)}
    inside = set(members)
    blocks: list[tuple[int, np.ndarray, np.ndarray]] = []
    weights: list[np.ndarray] = []
    for q, n in enumerate(comp):
        W = float(ctrl.slack_w[idx[n]])
        for blk in (hard, speed, inputs):
            G, h, share = _rows_outside(blk, n, inside if blk is hard else set())
            blocks.append((q, G, h))
            weights.append(np.where(share == 2.0, W, FIRM * W) if blk is hard
                           else np.full(len(h), W if blk is speed else np.inf))
    joint_G, joint_h = [], []
    seen = set()
    for n in comp:
        t0, t1 = hard.range(n)
        for j, w in zip(hard.obj[t0:t1].tolist(), hard.w[t0:t1].tolist()):
            a, b = int(idx[n]), int(j)
            if w != 2.0 or b not in inside or (min(a, b), max(a, b)) in seen:
                continue
            seen.add((min(a, b), max(a, b)))
            ra, rb = rows[n], rows[comp[members[b]]]
            Ga, Gb, hab = pair_row(ctrl, a, b, P, V, p_all[[ra, rb]], v_all[[ra, rb]],
                                   acc_all[[ra, rb]], B_all[[ra, rb]])
            g = np.zeros(nu * len(comp))
            g[members[a] * nu:(members[a] + 1) * nu] = Ga
            g[members[b] * nu:(members[b] + 1) * nu] += Gb
            joint_G.append(g)
            joint_h.append(hab)
    nv = nu * len(comp)
    G = np.zeros((sum(len(h) for _, _, h in blocks) + len(joint_h), nv))
    h = np.empty(G.shape[0])
    t = 0
    for q, Gq, hq in blocks:
        G[t:t + len(hq), q * nu:(q + 1) * nu] = Gq
        h[t:t + len(hq)] = hq
        t += len(hq)
    if joint_h:
        G[t:] = np.array(joint_G)
        h[t:] = joint_h
    weights.append(np.full(len(joint_h), float(ctrl.slack_w[idx[comp]].min())))
    w = np.repeat(np.asarray(ctrl.k_u[idx[comp]], dtype=float), nu)
    u0 = U[comp].reshape(-1)
    x = _solve_joint(ctrl, w, u0, G, h)
    ok = x is not None and bool(np.all(G @ x - h
                                       <= ctrl.ROW_TOL * (1.0 + np.abs(h).max(initial=0.0))))
    return JointQP(x if ok else None, G, h, np.concatenate(weights), joint_h, u0)


def _solve_joint(ctrl, w: np.ndarray, u0: np.ndarray, G: np.ndarray, h: np.ndarray
                 ) -> np.ndarray | None:
    """``min sum w (x - u0)^2`` s.t. ``G x <= h``: its answer (n,), or ``None``
    where PIQP has none. With the exact solver, a certified optimum of
    :func:`mjcbf.qp.projection.project` first."""
    nv = u0.shape[0]
    if ctrl.exact:
        status, x = project(w, u0, G, h)[:2]
        if status == 0:
            return x
    prob = qp.Problem(np.diag(2.0 * w), -2.0 * w * u0, G, h, *qp.variable_bounds(nv, 0), nv)
    sol = ctrl.pool.solve(prob)
    return sol.x[:nv].copy() if sol.ok else None


def relaxed(jq: JointQP, k_u: float, pool) -> np.ndarray | None:
    """The relaxed QP of a cluster whose joint QP ``jq`` has no solution
    (``params.conflict_fallback = "cluster"``): the joint QP's rows, every
    one with a finite :attr:`JointQP.slack_w` slack-relaxed with that
    weight, the members' input sets hard, and ``k_u`` (the members' largest
    tracking weight) on the change of their inputs from ``jq.u0``. It is
    always feasible (every member at rest meets its input set); its answer
    spreads the violation no input can avoid over the members and rows where
    it costs least, where each member's own relaxed QP takes the others'
    inputs as given.

    Returns:
        The members' inputs (nu m,), or ``None`` if PIQP fails on it too.
    """
    soft = np.isfinite(jq.slack_w)
    prob = qp.build(jq.u0, k_u, [(jq.G[soft], jq.h[soft], jq.slack_w[soft])],
                    [(jq.G[~soft], jq.h[~soft])])
    sol = pool.solve(prob)
    return sol.x[:jq.u0.shape[0]].copy() if sol.ok else None


def _own_rows(n: int, *blocks: RowBlock) -> tuple[np.ndarray, np.ndarray]:
    """Agent ``n``'s rows of ``blocks``, stacked: ``(G, h)``."""
    rows = [blk.rows_of(n)[:2] for blk in blocks]
    return np.concatenate([g for g, _ in rows]), np.concatenate([h for _, h in rows])
