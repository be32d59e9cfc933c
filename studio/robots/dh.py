"""Denavit–Hartenberg arms: the matrices, and the same chain as pinocchio joints.

Standard DH (row i): ``T_i = Rz(q_i + theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.
Modified DH (Craig, row i holds a_{i-1}, alpha_{i-1}, d_i, theta_i):
``T_i = Rx(alpha) Tx(a) Rz(q_i + theta_i) Tz(d_i)``.
Pinocchio has no DH loader: each row becomes a revolute-z joint whose placement is the fixed part
of the chain since the previous joint.
"""

from __future__ import annotations

import numpy as np

from .spec import ArmSpec, DHRow


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _tz(d):
    T = np.eye(4)
    T[2, 3] = d
    return T


def _tx(a):
    T = np.eye(4)
    T[0, 3] = a
    return T


def dh_matrix(row: DHRow, q: float, convention: str) -> np.ndarray:
    """The 4×4 transform of one DH row at joint value q."""
    if convention == "standard":
        return _rz(q + row.theta) @ _tz(row.d) @ _tx(row.a) @ _rx(row.alpha)
    return _rx(row.alpha) @ _tx(row.a) @ _rz(q + row.theta) @ _tz(row.d)


def dh_chain(arm: ArmSpec, q) -> np.ndarray:
    """mount · Π T_i(q_i) · flange · tcp: the TCP in the torso frame, by direct matrix products."""
    T = arm.mount.matrix()
    for row, qi in zip(arm.dh, q):
        T = T @ dh_matrix(row, float(qi), arm.convention)
    return T @ arm.flange.matrix() @ arm.tcp.matrix()


def joint_placements(arm: ArmSpec) -> tuple[list[np.ndarray], np.ndarray]:
    """Placements of each revolute-z joint relative to the previous joint's frame (the first relative
    to the torso), and the flange (after the last joint, before the tcp offset).

    Standard: P_1 = mount, P_{i+1} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
    Modified: P_i = [Rz(theta_{i-1}) Tz(d_{i-1})] Rx(alpha_i) Tx(a_i), first bracket = mount.
    """
    rows = arm.dh
    P, tail = [], arm.mount.matrix()
    for row in rows:
        if arm.convention == "standard":
            P.append(tail)
            tail = _rz(row.theta) @ _tz(row.d) @ _tx(row.a) @ _rx(row.alpha)
        else:
            P.append(tail @ _rx(row.alpha) @ _tx(row.a))
            tail = _rz(row.theta) @ _tz(row.d)
    return P, tail @ arm.flange.matrix()


def link_segments(arm: ArmSpec) -> list[np.ndarray]:
    """For each joint, the next joint's origin (3,) in this joint's frame: the link it carries."""
    P, flange = joint_placements(arm)
    nxt = P[1:] + [flange]
    return [T[:3, 3].copy() for T in nxt]
