"""Geometry of any robot from its file: the inverse (x -> q) and direct (q_a -> q) geometric models.

Both assemble the spanning tree so that the loops close: Phi(q) = 0 with f(q) = x (IGM) or with
the actuated joints given (DGM). Closed form first, by propagation over the bodies (vectorised
over samples; the rules depend only on the structure, so every sample takes the same steps):

* a body is UNKNOWN, PINNED (one of its points is at a known place: its angle unknown),
  ORIENTED (its angle known, its place not) or KNOWN (its pose);
* a joint whose point is known on one body places that point of the other (PINNED, or KNOWN if it
  was ORIENTED or PINNED elsewhere); a fixed joint, or a revolute or prismatic joint whose
  coordinate is given (DGM), carries the pose (or the angle) across;
* an **RR dyad**: two PINNED bodies joined by a revolute joint meet at one of the two
  intersections of the circles about their pins (``kernels.source.circle_intersection``); the
  mode picks it: the sign of sin(theta_child - theta_parent) at that joint;
* a **PR dyad**: a body sliding on a line (a prismatic joint with its coordinate unknown) joined
  by a revolute to a PINNED body: the two roots of a quadratic in the slide, picked the same way.

Where the propagation stalls (a 3-RRR's direct geometry: no dyad), Newton's method on
[Phi(q); f(q) - x] = 0 (resp. [Phi(q); q_a - given] = 0) from a seed finishes the job: ``near``
(one seed, or one per sample) or the home configuration. With one seed for all, the samples are
taken as a motion: a sample the seed took to no assembly or out of the mode starts again from its
neighbour's solution (continuation, forward then backward), so that a motion far from the seed
keeps its mode, and a step between neighbours to another assembly of the same mode is refined or
refused (:mod:`.continuation`). The revolute coordinates are wrapped into (-pi, pi]; the mode's signs are then
checked, and Newton's residual must fall below 1e-12 of the robot's size (the closed form
is exact to rounding: the tests check Phi = 0 and f(q) = x on it).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError, UnreachableError
from ..kernels.source import circle_intersection
from .continuation import continued, follow
from .description import BASE, DET_PHI_P, JointType
from .modes import mode_signs, mode_values
from .tree import Tree, frames, point, point_jacobian, stack_jacobian

if TYPE_CHECKING:
    from typing import Any

__all__ = ["Assembler", "wrap", "mode_signs"]

_UNKNOWN, _PINNED, _ORIENTED, _KNOWN = range(4)
TANGENT = 1e-12
"""Relative depth by which two circles may miss and still count as touching (rounding at a Type 1 pose)."""
NEWTON_STEPS = 40
NEWTON_TOL = 1e-12
"""Newton stops when every residual is below this times the robot's size (m; rad for phi)."""


def wrap(a):
    """Angles into (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


class _State:
    """The propagation's knowledge, per body: state and arrays (theta, ox, oy) or the pin (r, X, Y)."""

    def __init__(self, tree: Tree, N: int):
        nb = len(tree.names)
        self.state = [_UNKNOWN] * nb
        # None until the body's state says the entry is set: the state, not the type, tells which
        self.theta: list[Any] = [None] * nb
        self.ox: list[Any] = [None] * nb
        self.oy: list[Any] = [None] * nb
        self.pin: list[Any] = [None] * nb  # (r, X, Y)
        self.line: list[Any] = [None] * nb  # sliding: (link, X0, Y0, ux, uy) of its child point, theta known
        self.cs: list[Any] = [None] * nb  # (cos, sin) of a KNOWN body's angle
        self.points: dict = {}  # (body, point) -> (X, Y), computed once
        self.N = N
        self.state[0] = _KNOWN
        self.theta[0], self.ox[0], self.oy[0] = np.zeros(N), np.zeros(N), np.zeros(N)
        self.cs[0] = (np.ones(N), np.zeros(N))

    def has_point(self, b: int, r) -> bool:
        """Whether point r of body b is at a known place (without computing it)."""
        return self.state[b] == _KNOWN or (self.state[b] == _PINNED and self.pin[b][0] == tuple(r))

    def known_point(self, b: int, r):
        """World (X, Y) of point r of body b if known, else None."""
        if self.state[b] == _KNOWN:
            key = (b, tuple(r))
            if key not in self.points:
                c, s = self.cs[b]
                self.points[key] = (self.ox[b] + c * r[0] - s * r[1], self.oy[b] + s * r[0] + c * r[1])
            return self.points[key]
        if self.state[b] == _PINNED and self.pin[b][0] == tuple(r):
            return self.pin[b][1], self.pin[b][2]
        return None

    def set_known(self, b, theta, X, Y, r):
        """Body b is KNOWN: its angle theta and its point r at (X, Y)."""
        c, s = np.cos(theta), np.sin(theta)
        self.state[b] = _KNOWN
        self.cs[b] = (c, s)
        self.points[(b, tuple(r))] = (X, Y)
        self.theta[b], self.ox[b], self.oy[b] = theta, X - (c * r[0] - s * r[1]), Y - (s * r[0] + c * r[1])

    def place(self, b: int, r, X, Y) -> bool:
        """Point r of body b is at (X, Y); True when that taught something."""
        st = self.state[b]
        if st == _KNOWN:
            return False
        if st == _ORIENTED:
            self.set_known(b, self.theta[b], X, Y, r)
            return True
        if st == _PINNED:
            r0, X0, Y0 = self.pin[b]
            dx, dy = r[0] - r0[0], r[1] - r0[1]
            if math.hypot(dx, dy) < 1e-15:
                return False
            theta = np.arctan2(Y - Y0, X - X0) - math.atan2(dy, dx)
            self.set_known(b, theta, X0, Y0, r0)
            return True
        self.state[b] = _PINNED
        self.pin[b] = (tuple(r), X, Y)
        return True

    def orient(self, b: int, theta) -> bool:
        st = self.state[b]
        if st in (_KNOWN, _ORIENTED):
            return False
        if st == _PINNED:
            r0, X0, Y0 = self.pin[b]
            self.set_known(b, theta, X0, Y0, r0)
            return True
        self.state[b], self.theta[b] = _ORIENTED, theta
        return True


class Assembler:
    """IGM and DGM of one robot (module docstring). ``signs`` of a mode: {joint name: +1 or -1}."""

    def __init__(self, tree: Tree):
        self.tree = tree
        d = tree.description
        self.size = max(
            [math.hypot(*xy) for b in d.bodies for _, xy in b.points]
            + [math.hypot(*b.com) for b in d.bodies]
            + [1e-3]
        )
        # every joint: (name, parent, parent point, child, child point, the joint)
        self.pairs = [
            (j.name, tree.index[j.parent], d.body(j.parent).point(j.parent_point), tree.index[j.child],
             d.body(j.child).point(j.child_point), j)
            for j in d.joints
        ]  # fmt: skip
        self.dyad_joints: set[str] = set()
        self.home_q: np.ndarray | None = None  # the numeric geometry's seed, set by the robot model

    # --- the closed form ---------------------------------------------------------------------
    def _propagate(self, st: _State, given: dict, signs: dict, where: str):
        """Propagate until nothing changes; raise UnreachableError where a dyad cannot close."""
        changed = True
        while changed:
            changed = False
            for name, pa, ra, ch, rc, j in self.pairs:
                if j.type is JointType.PRISMATIC:
                    changed |= self._prismatic(st, j, pa, ra, ch, rc, given)
                    continue
                fixed = j.type is JointType.FIXED or (not j.closes_loop and name in given)
                if fixed:
                    offset = j.angle if j.type is JointType.FIXED else given[name]
                    if st.state[pa] in (_KNOWN, _ORIENTED):
                        changed |= st.orient(ch, st.theta[pa] + offset)
                    if st.state[ch] in (_KNOWN, _ORIENTED) and j.type is JointType.FIXED:
                        changed |= st.orient(pa, st.theta[ch] - offset)
                for b1, r1, b2, r2 in ((pa, ra, ch, rc), (ch, rc, pa, ra)):
                    if st.has_point(b1, r1) and not st.has_point(b2, r2):
                        changed |= st.place(b2, r2, *st.known_point(b1, r1))
                if st.state[pa] == _PINNED and st.state[ch] == _PINNED and j.type is JointType.REVOLUTE:
                    changed |= self._dyad(st, j, pa, ra, ch, rc, signs, where)
            if not changed:
                changed = self._pr_dyads(st, signs, where)
        return all(s == _KNOWN for s in st.state)

    def _prismatic(self, st, j, pa, ra, ch, rc, given) -> bool:
        if st.state[pa] != _KNOWN or st.state[ch] == _KNOWN:
            return False
        th = st.theta[pa] + j.angle
        X0, Y0 = st.known_point(pa, ra)
        c, s = np.cos(st.theta[pa]), np.sin(st.theta[pa])
        ux, uy = c * j.axis[0] - s * j.axis[1], s * j.axis[0] + c * j.axis[1]
        if j.name in given:
            st.state[ch] = _ORIENTED
            st.theta[ch] = th
            return st.place(ch, rc, X0 + given[j.name] * ux, Y0 + given[j.name] * uy) or True
        if st.line[ch] is None:
            st.line[ch] = (rc, X0, Y0, ux, uy, th)
            return True
        return False

    def _dyad(self, st, j, pa, ra, ch, rc, signs, where) -> bool:
        (r1, X1, Y1), (r2, X2, Y2) = st.pin[pa], st.pin[ch]
        l1 = math.hypot(ra[0] - r1[0], ra[1] - r1[1])
        l2 = math.hypot(rc[0] - r2[0], rc[1] - r2[1])
        if l1 < 1e-15 or l2 < 1e-15:
            return False
        sign = signs.get(j.name)
        if sign is None:
            raise InputError(
                f"{self.tree.description.where()}: the {where} needs the sign at joint {j.name!r} "
                "(an RR dyad's "
                f"joint): name it in every {'working' if where.startswith('inverse') else 'assembly'} mode"
            )
        self.dyad_joints.add(j.name)
        dx, dy = X2 - X1, Y2 - Y1
        ax, ay, h2 = circle_intersection(X1, Y1, l1, X2, Y2, l2, 1.0)
        h = np.sqrt(np.maximum(h2, 0.0))
        bx, by = ax + 2.0 * h * dy, ay - 2.0 * h * dx  # the other intersection, mirrored across P1 P2
        a1, a2 = math.atan2(ra[1] - r1[1], ra[0] - r1[0]), math.atan2(rc[1] - r2[1], rc[0] - r2[0])
        t1p, t2p = np.arctan2(ay - Y1, ax - X1) - a1, np.arctan2(ay - Y2, ax - X2) - a2
        sp = np.sin(t2p - t1p)
        if (h2 < -TANGENT).any():  # a tangent contact (h2 ~ -1e-17 by rounding) closes: a Type 1 pose
            n = int(np.argmax(h2 < -TANGENT))
            raise UnreachableError(
                f"{self._at(n)}: the loop cannot close at joint {j.name!r}: bodies "
                f"{self.tree.names[pa]!r} and "
                f"{self.tree.names[ch]!r} ({l1:g} m and {l2:g} m from their known points) cannot meet",
                leg=self._leg(pa, ch),
                sample=n if st.N > 1 else None,
            )
        pick = np.sign(sp) == sign
        sm = np.sin(np.arctan2(by - Y2, bx - X2) - np.arctan2(by - Y1, bx - X1) - a2 + a1)
        self._separates(j.name, pick | (np.sign(sm) == sign) | (h2 <= TANGENT), where, st.N)
        Xs, Ys = np.where(pick, ax, bx), np.where(pick, ay, by)
        st.set_known(pa, np.arctan2(Ys - Y1, Xs - X1) - a1, X1, Y1, r1)
        st.set_known(ch, np.arctan2(Ys - Y2, Xs - X2) - a2, X2, Y2, r2)
        st.points[(pa, tuple(ra))] = st.points[(ch, tuple(rc))] = (Xs, Ys)
        return True

    def _pr_dyads(self, st, signs, where) -> bool:
        for name, pa, ra, ch, rc, j in self.pairs:
            if j.type is not JointType.REVOLUTE:
                continue
            for sb, rs, pb, rp in ((pa, ra, ch, rc), (ch, rc, pa, ra)):
                if st.line[sb] is None or st.state[sb] == _KNOWN or st.state[pb] != _PINNED:
                    continue
                r0, X0, Y0, ux, uy, th = st.line[sb]
                c, s = np.cos(th), np.sin(th)
                dx, dy = rs[0] - r0[0], rs[1] - r0[1]
                Px, Py = X0 + c * dx - s * dy, Y0 + s * dx + c * dy  # the joint's point at zero slide
                (r2, X2, Y2) = st.pin[pb]
                ell = math.hypot(rp[0] - r2[0], rp[1] - r2[1])
                ex, ey = X2 - Px, Y2 - Py
                along = ux * ex + uy * ey
                h2 = ell**2 - (ex * ex + ey * ey - along**2)
                if (h2 < -TANGENT * ell**2).any():
                    n = int(np.argmax(h2 < -TANGENT * ell**2))
                    raise UnreachableError(
                        f"{self._at(n)}: the loop cannot close at joint {name!r}: the slider "
                        f"{self.tree.names[sb]!r} "
                        f"does not come within {ell:g} m of its known point",
                        leg=self._leg(sb, pb),
                        sample=n if st.N > 1 else None,
                    )
                root = np.sqrt(np.maximum(h2, 0.0))
                sign = signs.get(name)
                if sign is None:
                    raise InputError(
                        f"{self.tree.description.where()}: the {where} needs the sign at joint {name!r} "
                        "(a PR "
                        "dyad's joint): name it in every mode"
                    )
                self.dyad_joints.add(name)
                cands = []
                for slide in (along + root, along - root):
                    Jx, Jy = Px + slide * ux, Py + slide * uy
                    tp = np.arctan2(Jy - Y2, Jx - X2) - math.atan2(rp[1] - r2[1], rp[0] - r2[0])
                    rel = tp - th if pb == ch else th - tp
                    cands.append((slide, tp, np.sign(np.sin(rel)) == sign))
                (s1, t1, ok1), (s2, t2, ok2) = cands
                self._separates(name, ok1 | ok2 | (h2 <= 0), where, st.N)
                slide, tp = np.where(ok1, s1, s2), np.where(ok1, t1, t2)
                st.state[sb], st.theta[sb] = _ORIENTED, th
                st.place(sb, r0, X0 + slide * ux, Y0 + slide * uy)
                st.set_known(pb, tp, X2, Y2, r2)
                return True
        return False

    def _separates(self, joint: str, ok, where: str, N: int) -> None:
        """Raise where neither branch of a dyad has the mode's sign at its joint (the sign does not
        tell them apart: the joint's relative angle is measured from frames that do not follow it)."""
        if not ok.all():
            n = int(np.argmax(~ok))
            raise InputError(
                f"{self._at(n) if N > 1 else self.tree.description.where()}: in the {where}, the sign at "
                f"joint {joint!r} does not tell the dyad's two branches apart (both have the same sign of "
                "sin of its relative angle): measure it between frames along the two links (angle_deg "
                "of a prismatic joint's child frame)"
            )

    def _leg(self, *bodies) -> int:
        tree = self.tree
        for b in bodies:
            for i, a in enumerate(tree.actuated):
                if a in tree.path[b]:
                    return i + 1
        return 0

    def _at(self, n: int) -> str:
        return f"{self.tree.description.where()}: sample {n}"

    # --- q from the bodies' poses --------------------------------------------------------------
    def _coordinates(self, st: _State) -> np.ndarray:
        tree = self.tree
        q = np.zeros((st.N, tree.n))
        for link in tree.links:
            k = link.coordinate
            if k < 0:
                continue
            if link.kind is JointType.REVOLUTE:
                q[:, k] = wrap(st.theta[link.body] - st.theta[link.parent])
            else:
                X0, Y0 = st.known_point(link.parent, link.r_parent)
                Xc, Yc = st.known_point(link.body, link.r_child)
                c, s = np.cos(st.theta[link.parent]), np.sin(st.theta[link.parent])
                ux, uy = c * link.axis[0] - s * link.axis[1], s * link.axis[0] + c * link.axis[1]
                q[:, k] = ux * (Xc - X0) + uy * (Yc - Y0)
        return q

    # --- residuals and Newton ------------------------------------------------------------------
    def residual(self, q, target, *, inverse: bool):
        """G(q) (N, n) and its Jacobian (N, n, n): [Phi; f - x] (inverse) or [Phi; q_a - given]."""
        tree = self.tree
        N = len(q)
        f = frames(tree, q.T)
        rows, jac = [], []
        for _, pb, pr, cb, cr in tree.cuts:
            (xc, yc), (xp, yp) = point(f, cb, cr), point(f, pb, pr)
            (jcx, jcy), (jpx, jpy) = point_jacobian(tree, f, cb, cr), point_jacobian(tree, f, pb, pr)
            rows += [xc - xp, yc - yp]
            jac += [
                [a - b for a, b in zip(jcx, jpx, strict=True)],
                [a - b for a, b in zip(jcy, jpy, strict=True)],
            ]
        if inverse:
            x, y = point(f, tree.task_body, tree.task_point)
            jx, jy = point_jacobian(tree, f, tree.task_body, tree.task_point)
            rows += [x - target[:, 0], y - target[:, 1]]
            jac += [jx, jy]
            if tree.angle_body is not None:
                rows.append(wrap(f.theta[tree.angle_body] - target[:, 2]))
                jac.append(list(tree.angular[tree.angle_body]))
        else:
            for i, k in enumerate(tree.actuated):
                rows.append(q[:, k] - target[:, i])
                e = [0.0] * tree.n
                e[k] = 1.0
                jac.append(e)
        G = np.stack([np.broadcast_to(r, (N,)) for r in rows], axis=-1)
        J = stack_jacobian(jac, N)
        for i, row in enumerate(jac):  # constant entries (1.0 of an angle row) that stack_jacobian skips
            for k, v in enumerate(row):
                if isinstance(v, float) and v != 0.0:
                    J[:, i, k] = v
        return G, J

    def newton(self, q, target, *, inverse: bool, steps: int = NEWTON_STEPS):
        """Newton on G(q) = 0 from q (N, n); returns (q, converged (N,) bool)."""
        q = q.copy()
        tol = NEWTON_TOL * self.size
        ok = np.zeros(len(q), dtype=bool)
        for _ in range(steps):
            G, J = self.residual(q, target, inverse=inverse)
            ok = np.abs(G).max(-1) <= tol
            if ok.all():
                break
            with np.errstate(all="ignore"):
                try:
                    step = np.linalg.solve(J, G[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    step = (np.linalg.pinv(J) @ G[..., None])[..., 0]
            step = np.where(ok[:, None] | ~np.isfinite(step), 0.0, step)
            q = q - step
        return q, ok

    # --- the two models ------------------------------------------------------------------------
    def inverse(self, x: np.ndarray, signs: dict, *, near=None) -> np.ndarray:
        """q (N, n) at task poses x (N, d) in the working mode ``signs`` (IGM)."""
        tree = self.tree
        N = len(x)
        st = _State(tree, N)
        tb = tree.task_body
        if tree.angle_body is not None:
            st.orient(tree.angle_body, x[:, 2])
        st.place(tb, tree.task_point, x[:, 0], x[:, 1])
        if self._propagate(st, {}, signs, "inverse geometry"):
            return self._coordinates(st)  # exact: each dyad solved in closed form (the tests check Phi = 0)
        q, ok = self._numeric(self._seeded(near, N), x, signs, inverse=True, per_sample=_per_sample(near))
        self._check(q, x, ok, signs, "inverse geometry", inverse=True)
        return q

    def direct(self, qa: np.ndarray, signs: dict, *, near=None) -> np.ndarray:
        """q (N, n) at actuated joints qa (N, d) in the assembly mode ``signs`` (DGM)."""
        tree = self.tree
        N = len(qa)
        st = _State(tree, N)
        given = {tree.coordinates[k]: qa[:, i] for i, k in enumerate(tree.actuated)}
        if self._propagate(st, given, signs, "direct geometry"):
            return self._coordinates(st)
        q = self._seeded(near, N)
        q[:, tree.actuated] = qa
        q, ok = self._numeric(q, qa, signs, inverse=False, per_sample=_per_sample(near))
        self._check(q, qa, ok, signs, "direct geometry", inverse=False)
        return q

    def _numeric(self, q, target, signs, *, inverse: bool, per_sample: bool):
        """Newton from the seeds q (N, n); then, the samples taken as a motion (in order, one seed
        for all), continuation: a sample that the common seed took to no assembly or out of the mode
        starts again from its neighbour's solution (forward, then backward), so that a motion far
        from the seed keeps its mode; then each jump between neighbours to another assembly of the
        mode is refined or refused (:func:`~decoupled_rrr.robots.continuation.follow`). Returns
        (q, converged (N,) bool)."""
        q, ok = self.newton(q, target, inverse=inverse)
        q = self._wrapped(q)
        good = ok & self._in_mode(q, signs)
        if per_sample or not good.any():
            return q, ok
        what = "inverse geometry" if inverse else "direct geometry"
        q, ok, good = continued(self, q, ok, good, target, signs, inverse=inverse)
        if good.all() and len(q) > 1:
            q = follow(self, q, target, signs, inverse=inverse, what=what)
        return q, ok

    def _wrapped(self, q):
        """q with its revolute coordinates in (-pi, pi], as the closed form gives them (Newton's steps
        may land whole turns away)."""
        q = q.copy()
        r = self.tree.revolute
        q[:, r] = wrap(q[:, r])
        return q

    def _in_mode(self, q, signs) -> np.ndarray:
        """(N,) bool: no named value (a joint's sine, det Phi_p) has the sign opposite to the mode's."""
        if not signs:
            return np.ones(len(q), dtype=bool)
        values = self.mode_values(q, list(signs))
        return (np.sign(values) != -np.array(list(signs.values()))).all(-1)

    def _seeded(self, near, N):
        if near is None:
            if self.home_q is None:
                raise InputError(f"{self.tree.description.where()}: no seed for the numeric geometry")
            return np.broadcast_to(self.home_q, (N, self.tree.n)).copy()
        return np.broadcast_to(np.asarray(near, dtype=float), (N, self.tree.n)).copy()

    def _check(self, q, target, ok, signs, what, *, inverse):
        if not ok.all():
            n = int(np.argmax(~ok))
            G, _ = self.residual(q[n : n + 1], target[n : n + 1], inverse=inverse)
            raise UnreachableError(
                f"{self._at(n)}: the {what} found no assembly (residual {np.abs(G).max():.3g}): out of reach "
                "or in another mode than the seed's",
                leg=0,
                sample=n if len(q) > 1 else None,
            )
        if signs:
            values = self.mode_values(q, list(signs))
            for (name, sign), s in zip(signs.items(), values.T, strict=True):
                bad = np.sign(s) == -sign
                if bad.any():
                    n = int(np.argmax(bad))
                    what_sign = (
                        "det Phi_p (its Hadamard ratio)"
                        if name == DET_PHI_P
                        else f"sin of the angle at joint {name!r}"
                    )
                    raise InputError(
                        f"{self._at(n)}: the {what} converged to another mode: {what_sign} "
                        f"is {s[n]:+.3g}, the mode asks for {sign:+d} (give a seed in that mode: near=...)"
                    )

    def mode_values(self, q, names) -> np.ndarray:
        """(N, len(names)): the values whose signs are a mode
        (:func:`~decoupled_rrr.robots.modes.mode_values`)."""
        return mode_values(
            self.tree, q, names, lambda q: self.residual(q, q[:, self.tree.actuated], inverse=False)[1]
        )


def _per_sample(near) -> bool:
    """Seeds given per sample (N, n), the caller's, are kept; otherwise one seed serves all."""
    return near is not None and np.ndim(near) == 2 and len(near) > 1


_ = BASE
