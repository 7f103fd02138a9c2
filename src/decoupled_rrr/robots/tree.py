"""The spanning tree's planar kinematics and generalised forces, batch over samples.

A :class:`Tree` compiles a :class:`~.description.RobotDescription` once: its moving bodies in
topological order, each with the joint that places it on its parent. For generalised
coordinates q (n,) (every tree joint with a coordinate, in file order) it gives, per sample:

* body poses: theta_b (absolute angle) and the origin o_b of each body's frame,
  theta_b = theta_parent + q_j (revolute) or + angle (prismatic, fixed);
  o_b = x_j - R(theta_b) r_c, x_j = o_parent + R(theta_parent) r_p (+ q_j u_j, u_j =
  R(theta_parent) axis_j, prismatic): the child's point r_c on the parent's point r_p;
* point Jacobians: d p / d q_k = e_z x (p - x_k) for a revolute joint k on the body's path to the
  base, u_k for a prismatic one, 0 otherwise; angular rows d theta_b / d q_k = 1 for a revolute k
  on the path (constant);
* velocity products gamma_p = (d/dt J_p) qd, the acceleration of a point at qdd = 0, by the
  forward recursion (omega_b = omega_parent + qd_j; gamma_xj = gamma_parent - omega_parent^2
  R r_p; gamma_b = gamma_xj + omega_b^2 R(theta_b) r_c, with 2 qd_j omega_parent e_z x u_j -
  q_j omega_parent^2 u_j for a prismatic joint);
* the tree's mass matrix and generalised forces: M = sum_b m_b J_cb^T J_cb + I_b J_thb^T J_thb,
  h = sum_b m_b J_cb^T gamma_cb, g = sum_b m_b J_cb^T g_vec, Q = M qdd + h - g (c_b the centre of
  mass, I_b the axial inertia about it, g_vec the gravity vector in the plane).

:func:`frames` and :func:`point_jacobian` are written with plain arithmetic and ``xp.sin``,
``xp.cos``, so they run on numpy arrays and on truncated Taylor series in time
(``kernels.jets``: ``xp=jets``), which the finite limit at a singular instant needs
(:mod:`.limits`). The rest is numpy, samples on the leading axis.

Examples
--------
>>> import numpy as np
>>> from decoupled_rrr.robots.paper import robot_from_design
>>> tree = Tree(robot_from_design())
>>> tree.n, tree.m, tree.d
(7, 4, 3)
>>> q = np.zeros((2, 7))                       # every link along x0: B3 of the platform at x = 0.76 m
>>> f = frames(tree, q.T)
>>> float(point(f, tree.index["platform"], (0.1, 0.0))[0][0])
0.76
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .description import BASE, JointType, RobotDescription

__all__ = [
    "Tree",
    "Link",
    "Frames",
    "frames",
    "point",
    "point_jacobian",
    "stack_jacobian",
    "velocity_products",
    "generalized_forces",
    "dynamics_terms",
]


@dataclass(frozen=True)
class Link:
    """A moving body and the tree joint that places it on its parent (compiled from the file).

    ``coordinate`` is the joint's index in q (-1 for a fixed joint); points are in m, angles in rad.
    """

    body: int
    parent: int
    joint: str
    kind: JointType
    coordinate: int
    r_parent: tuple
    r_child: tuple
    angle: float
    axis: tuple
    mass: float
    com: tuple
    inertia: float


@dataclass(frozen=True)
class Frames:
    """Body poses at q (per body index; the base is index 0). Each entry is an array (N,) or a jet.

    ``c``, ``s``: cos and sin of theta; ``ox``, ``oy``: the frame's origin (m); ``jx``, ``jy``: the
    world position of each coordinate's joint (m, indexed by coordinate); ``ux``, ``uy``: the
    world sliding direction of each prismatic coordinate (0 for a revolute one).
    """

    theta: list
    c: list
    s: list
    ox: list
    oy: list
    jx: list
    jy: list
    ux: list
    uy: list


class Tree:
    """The spanning tree of a description, compiled (see the module docstring).

    Attributes
    ----------
    description : RobotDescription
    names : tuple of str
        Body names; index 0 is the base.
    index : dict
        Body name -> index.
    links : tuple of Link
        Moving bodies in topological order (parents first).
    coordinates : tuple of str
        Joint names of q (n,), in file order.
    n, m, d : int
        Coordinates, closure equations, task coordinates (= actuators).
    actuated, passive : ndarray of int
        Indices in q of q_a (d,) and q_p (m,).
    path : list of ndarray of int
        Per body, the indices in q of the coordinates on its path to the base.
    revolute : ndarray of bool, shape (n,)
    cuts : tuple of (str, int, tuple, int, tuple)
        Per loop: (joint name, parent body, parent point, child body, child point).
    """

    def __init__(self, description: RobotDescription):
        d = self.description = description
        self.names = tuple(b.name for b in d.bodies)
        self.index = {name: i for i, name in enumerate(self.names)}
        coords = [j.name for j in d.coordinates]
        self.coordinates = tuple(coords)
        self.n, self.m, self.d = len(coords), 2 * len(d.loops), d.dof
        cindex = {name: k for k, name in enumerate(coords)}
        order, placed = [], {BASE}
        while len(placed) < len(self.names):  # topological order (the description checked it is a tree)
            for j in d.joints:
                if not j.closes_loop and j.parent in placed and j.child not in placed:
                    order.append(j)
                    placed.add(j.child)
        links = []
        for j in order:
            b = d.body(j.child)
            links.append(
                Link(
                    body=self.index[j.child],
                    parent=self.index[j.parent],
                    joint=j.name,
                    kind=j.type,
                    coordinate=cindex.get(j.name, -1),
                    r_parent=d.body(j.parent).point(j.parent_point),
                    r_child=b.point(j.child_point),
                    angle=j.angle,
                    axis=j.axis,
                    mass=b.mass,
                    com=b.com,
                    inertia=b.inertia,
                )
            )
        self.links = tuple(links)
        self.actuated = np.array([cindex[j.name] for j in d.actuated], dtype=int)
        self.passive = np.array([cindex[j.name] for j in d.passive], dtype=int)
        self.revolute = np.array([d.joint(c).type is JointType.REVOLUTE for c in coords])
        path = [np.zeros(0, dtype=int) for _ in self.names]
        for link in self.links:
            own = [link.coordinate] if link.coordinate >= 0 else []
            path[link.body] = np.concatenate([path[link.parent], np.array(own, dtype=int)])
        self.path = path
        self.angular = np.zeros((len(self.names), self.n))  # d theta_b / d q (constant)
        for i, p in enumerate(path):
            self.angular[i, p] = self.revolute[p].astype(float)
        self.cuts = tuple(
            (
                j.name,
                self.index[j.parent],
                d.body(j.parent).point(j.parent_point),
                self.index[j.child],
                d.body(j.child).point(j.child_point),
            )
            for j in d.loops
        )
        t = d.task
        self.task_body, self.task_point = self.index[t.body], d.body(t.body).point(t.point)
        self.angle_body = None if t.angle_body is None else self.index[t.angle_body]
        self.gravity = np.asarray(d.gravity, dtype=float)
        moving = [link for link in self.links if link.mass > 0.0 or link.inertia > 0.0]
        self.massive = tuple(moving)

    def relative_angle(self, f: Frames, joint: str):
        """theta_child - theta_parent at a revolute joint (tree or cut): (N,) or a jet."""
        j = self.description.joint(joint)
        return f.theta[self.index[j.child]] - f.theta[self.index[j.parent]]


def frames(tree: Tree, q, xp=np) -> Frames:
    """Body poses at q: ``q`` is indexable by coordinate (``q[k]`` an array (N,) or a jet: pass
    ``q.T`` for q of shape (N, n)); ``xp`` gives sin and cos (numpy or ``kernels.jets``)."""
    nb = len(tree.names)
    zero = 0.0 * q[0] if tree.n else 0.0
    theta, c, s = [zero] * nb, [zero + 1.0] * nb, [zero] * nb
    ox, oy = [zero] * nb, [zero] * nb
    jx, jy, ux, uy = [zero] * tree.n, [zero] * tree.n, [zero] * tree.n, [zero] * tree.n
    for link in tree.links:
        p, b, k = link.parent, link.body, link.coordinate
        (rpx, rpy), (rcx, rcy) = link.r_parent, link.r_child
        xj = ox[p] + c[p] * rpx - s[p] * rpy
        yj = oy[p] + s[p] * rpx + c[p] * rpy
        if link.kind is JointType.REVOLUTE:
            theta[b] = theta[p] + q[k]
        else:
            theta[b] = theta[p] + link.angle
        c[b], s[b] = xp.cos(theta[b]), xp.sin(theta[b])
        if link.kind is JointType.PRISMATIC:
            ax, ay = link.axis
            ux[k] = c[p] * ax - s[p] * ay
            uy[k] = s[p] * ax + c[p] * ay
            xj = xj + q[k] * ux[k]
            yj = yj + q[k] * uy[k]
        if k >= 0:
            jx[k], jy[k] = xj, yj
        ox[b] = xj - (c[b] * rcx - s[b] * rcy)
        oy[b] = yj - (s[b] * rcx + c[b] * rcy)
    return Frames(theta, c, s, ox, oy, jx, jy, ux, uy)


def point(f: Frames, b: int, r) -> tuple:
    """World position (x, y) of the point r (body frame, m) of body b."""
    rx, ry = r
    return f.ox[b] + f.c[b] * rx - f.s[b] * ry, f.oy[b] + f.s[b] * rx + f.c[b] * ry


def point_jacobian(tree: Tree, f: Frames, b: int, r) -> tuple[list, list]:
    """d p / d q of the point r of body b: (rows x, y), each a list of n entries (0.0 off its path)."""
    px, py = point(f, b, r)
    jx, jy = [0.0] * tree.n, [0.0] * tree.n
    for k in tree.path[b]:
        if tree.revolute[k]:
            jx[k], jy[k] = -(py - f.jy[k]), px - f.jx[k]
        else:
            jx[k], jy[k] = f.ux[k], f.uy[k]
    return jx, jy


def stack_jacobian(rows, N: int) -> np.ndarray:
    """A Jacobian given as rows of per-coordinate entries (arrays (N,) or 0.0) as an array (N, rows, n)."""
    out = np.zeros((N, len(rows), len(rows[0])))
    for i, row in enumerate(rows):
        for k, v in enumerate(row):
            if not (isinstance(v, float) and v == 0.0):
                out[:, i, k] = v
    return out


def velocity_products(tree: Tree, f: Frames, q, qd) -> tuple[list, list, list]:
    """omega_b and the velocity-product accelerations (gamma_x, gamma_y) of each body's origin.

    ``q``, ``qd`` indexable by coordinate (arrays (N,)). At qdd = 0 a point r of body b accelerates by
    gamma_o - omega_b^2 R(theta_b) r (planar: no angular velocity product).
    """
    nb = len(tree.names)
    zero = np.zeros_like(np.asarray(f.theta[tree.links[0].body], dtype=float)) if tree.links else 0.0
    w, gx, gy = [zero] * nb, [zero] * nb, [zero] * nb
    for link in tree.links:
        p, b, k = link.parent, link.body, link.coordinate
        (rpx, rpy), (rcx, rcy) = link.r_parent, link.r_child
        wp2 = w[p] * w[p]
        ax = gx[p] - wp2 * (f.c[p] * rpx - f.s[p] * rpy)
        ay = gy[p] - wp2 * (f.s[p] * rpx + f.c[p] * rpy)
        w[b] = w[p] + qd[k] if link.kind is JointType.REVOLUTE else w[p]
        if link.kind is JointType.PRISMATIC:
            # the slide q u seen from the turning parent: 2 qd omega_p (e_z x u) - q omega_p^2 u
            ax = ax - 2.0 * qd[k] * w[p] * f.uy[k] - q[k] * wp2 * f.ux[k]
            ay = ay + 2.0 * qd[k] * w[p] * f.ux[k] - q[k] * wp2 * f.uy[k]
        wb2 = w[b] * w[b]
        gx[b] = ax + wb2 * (f.c[b] * rcx - f.s[b] * rcy)
        gy[b] = ay + wb2 * (f.s[b] * rcx + f.c[b] * rcy)
    return w, gx, gy


def _com_terms(tree: Tree, f: Frames, q, qd, N: int):
    """Per massive body: (link, J_c (N, 2, n), velocity products of the centre of mass minus g (N, 2))."""
    w, gxo, gyo = velocity_products(tree, f, q, qd)
    g = tree.gravity
    for link in tree.massive:
        b = link.body
        J = stack_jacobian(point_jacobian(tree, f, b, link.com), N)
        cx, cy = link.com
        rx, ry = f.c[b] * cx - f.s[b] * cy, f.s[b] * cx + f.c[b] * cy
        w2 = w[b] * w[b]
        yield link, J, np.stack([gxo[b] - w2 * rx - g[0], gyo[b] - w2 * ry - g[1]], axis=-1)


def generalized_forces(tree: Tree, f: Frames, q, qd, qdd) -> np.ndarray:
    """Q = M qdd + h - g (N, n) of the tree (N m; N for a prismatic coordinate): sum over bodies of
    m J_c^T (J_c qdd + gamma_c - g_vec) + I a_b (a_b . qdd), a_b = d theta_b / d q.

    ``q``, ``qd``, ``qdd`` of shape (N, n). Written over the coordinates' columns (arrays (N,)), not
    stacked matrices: for a handful of bodies that is several times faster than ``einsum``."""
    N = len(q)
    qT, qdT, qddT = (np.ascontiguousarray(a.T) for a in (q, qd, qdd))
    w, gxo, gyo = velocity_products(tree, f, qT, qdT)
    g = tree.gravity
    Q = np.zeros((tree.n, N))
    for link in tree.massive:
        b = link.body
        jx, jy = point_jacobian(tree, f, b, link.com)
        cx, cy = link.com
        rx, ry = f.c[b] * cx - f.s[b] * cy, f.s[b] * cx + f.c[b] * cy
        w2 = w[b] * w[b]
        ax, ay = gxo[b] - w2 * rx - g[0], gyo[b] - w2 * ry - g[1]
        alpha = 0.0
        path = tree.path[b]
        for k in path:
            ax = ax + jx[k] * qddT[k]
            ay = ay + jy[k] * qddT[k]
            if tree.revolute[k]:
                alpha = alpha + qddT[k]
        m, inertia = link.mass, link.inertia
        for k in path:
            Q[k] += m * (jx[k] * ax + jy[k] * ay)
            if inertia and tree.revolute[k]:
                Q[k] += inertia * alpha
    return Q.T


def dynamics_terms(tree: Tree, f: Frames, q, qd):
    """(M, h - g) of the tree at (q, qd) (N, n): M (N, n, n), kg m^2 (kg for prismatic rows);
    h - g (N, n), N m (N): Q = M qdd + (h - g) (module docstring)."""
    N = len(q)
    n = tree.n
    M = np.zeros((N, n, n))
    hg = np.zeros((N, n))
    for link, J, gam in _com_terms(tree, f, q.T, qd.T, N):
        M += link.mass * np.einsum("nik,nil->nkl", J, J)
        hg += link.mass * np.einsum("nik,ni->nk", J, gam)
        if link.inertia:
            a = tree.angular[link.body]
            M += link.inertia * np.outer(a, a)[None]
    return M, hg
