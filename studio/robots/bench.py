"""The IK benchmark (TRAC-IK protocol), shared by ``bench/ik.py`` and ``hstudio bench ik``.

For each arm: ``n`` random configurations drawn uniformly within the joint limits, their FK poses
as targets, IK seeded midway between the limits, tolerance 1e-5 (m and rad), a 5 ms budget; times
include the failures. Prints nothing: returns the figures.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .build import load_robot


@dataclass(frozen=True)
class IKBench:
    robot: str
    arm: str
    dof: int
    n: int
    success: float  # share solved
    mean_ms: float
    median_ms: float
    p99_ms: float
    setup_s: float  # building the arm's IK model and seed table
    source_dof: int  # moving joints from the arm's base to its tip in the URDF (DH: its rows): a
    # joint the studio dropped or locked (a shared torso) shows as source_dof > dof


def source_dof(robot, arm: str) -> int:
    """The moving (revolute, continuous, prismatic) joints between the arm's base and tip links as
    the URDF itself lists them (DH robots: their table's rows), read apart from pinocchio's model."""
    from .draft import chain_dof

    spec = robot.spec.arms[arm]
    if robot.spec.kind == "dh" or not robot.meta.get("urdf"):
        return len(spec.dh)
    return chain_dof(robot.meta["urdf"], spec.base, spec.tip)


def ik_benchmark(robot_name: str, arm: str, n: int = 10_000, seed: int = 0, timeout: float = 0.005,
                 tol: float = 1e-5, advance=None) -> IKBench:
    robot = load_robot(robot_name)
    lo, hi = robot.joint_limits(arm)
    rng = np.random.default_rng(seed)
    qs = lo + rng.random((n, len(lo))) * (hi - lo)
    targets = [robot.fk(arm, q) for q in qs]
    mid = (lo + hi) / 2
    t = time.perf_counter()
    robot.ik(arm, targets[0], q_seed=mid, timeout=timeout, tol=tol)  # builds the seed table
    setup = time.perf_counter() - t
    times = np.empty(n)
    ok = 0
    for k, T in enumerate(targets):
        t = time.perf_counter()
        r = robot.ik(arm, T, q_seed=mid, timeout=timeout, tol=tol)
        times[k] = time.perf_counter() - t
        ok += r.success
        if advance is not None:
            advance()
    return IKBench(robot_name, arm, len(lo), n, ok / n, float(times.mean() * 1e3), float(np.median(times) * 1e3),
                   float(np.percentile(times, 99) * 1e3), setup, source_dof(robot, arm))


DEFAULT_ARMS = (("humanoid", "left"), ("humanoid", "right"), ("panda", "arm"), ("baxter", "left"))


def machine_speed() -> float:
    """Seconds for 3 million Python integer additions: this VM's speed varies by 2x over a day, so
    figures are only comparable next to this number."""
    t = time.perf_counter()
    s = 0
    for i in range(3_000_000):
        s += i
    return time.perf_counter() - t
