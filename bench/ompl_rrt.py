#!/usr/bin/env python
"""OMPL's RRT-Connect against the planner's own (``motion.rrt_path``) on the planner's real
joint-space searches.

Every library object is planned (``plan_handover(name, robot, "default", mode=mode, seed=0)``,
humanoid and Baxter, direct and H2G2) with ``moves.rrt_path`` wrapped: each search the planner
starts (start q, goal q, the arm's joint limits, its check: collisions plus the held object's
upright / hazard constraint, the pass's iteration budget) is solved on the spot, because the
checkers are re-posed between searches, by

- ``own``: ``motion.rrt_path`` as the planner calls it (upright searches with their projection);
- ``own-rej``: the same without the projection (rejection), only on searches that have one: the
  like-for-like comparison with OMPL, which only rejects;
- ``ompl``: OMPL's ``og.RRTConnect``, range ``motion.rrt_step``, the same predicate
  (``check.fast``) as its ``StateValidityChecker`` and OMPL's discrete motion validator with
  ``setStateValidityCheckingResolution`` set so that checked states are at most 2 ×
  ``motion.joint_step`` apart (OMPL measures in L2, the own code in L∞: OMPL checks at least as
  densely), then ``og.PathSimplifier.simplifyMax``;
- ``ompl-batch``: the same, but edges checked by a ``MotionValidator`` that samples them exactly
  as the own code does (L∞ step 2 × ``joint_step``) and checks them in one batch call
  (``check.first``, ``pin.computeCollisionsInParallel``), as an integration would.

Both get the same iteration budget (OMPL: a termination condition counting its loop's
iterations, each one sample, one extension and the greedy connect, as the own loop). Every final
path is re-checked densely (L∞ step ``joint_step``, the planner's own final check); an OMPL path
that fails it is searched again with edges checked every ``joint_step`` (as the own code does).
Times are per search and include the simplification and the dense re-checks.

Seeding: OMPL's ``ompl.util.RNG`` has per-instance local seeds (``RNG(localSeed)``,
``setLocalSeed``, ``getLocalSeed``), but RRT-Connect samples with its ``StateSampler``'s protected
``rng_``, which takes a chosen seed only through a sampler installed by
``StateSpace::setStateSamplerAllocator``, not bound in the ompl 2.0.1 wheel. What the wheel
offers: ``RNG.setSeed(s)`` re-seeds the generator of local seeds even after random numbers were
drawn (it logs "Changing seed now will not lead to deterministic sampling", and does re-seed), so
called right before a search builds its objects, every RNG instance built after it (the sampler's,
the nearest-neighbour structure's, the simplifier's) gets a local seed that depends on s alone.
The bench checks it: the same problem and seed solved again at the end of the process, and a
digest of every OMPL path to compare across processes (``--json``).

Install: ``.venv/bin/python -m pip install ompl`` (2.0.1 wheels, Python 3.11). Asserts nothing.

    .venv/bin/python bench/ompl_rrt.py [--seeds 5] [--robots humanoid,baxter] [--modes direct,h2g2]
        [--objects mug,book] [--json out.json]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402

import numpy as np  # noqa: E402
import ompl  # noqa: E402, F401
import ompl.base as ob  # noqa: E402
import ompl.geometric as og  # noqa: E402
import ompl.util as ou  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.markup import escape  # noqa: E402
from rich.table import Table  # noqa: E402

import studio  # noqa: E402
from studio.planner import motion, moves  # noqa: E402
from studio.planner.motion import densify  # noqa: E402

METHODS = ("own", "own-rej", "ompl", "ompl-batch")
TIME_CAP = 60.0  # [s] a wall-clock stop for OMPL besides its iteration budget (never reached here)


@dataclass
class Run:
    ok: bool  # a final path that passes the dense re-check
    time: float  # [s] search + simplification + dense re-checks
    raw: float | None = None  # [rad] L2 length of the tree path
    simple: float | None = None  # [rad] ... after the planner's simplification (own: its shortcuts)
    found: bool = False  # the search connected the trees (before any re-check)
    raw_dense_ok: bool | None = None  # the tree path passes the dense re-check
    retried: bool = False  # the first path failed the dense re-check: searched again, checking edges finely
    digest: str = ""  # sha1 of the raw and the simplified path (OMPL)
    t_solve: float = 0.0  # [s] OMPL: RRTConnect.solve (all attempts)
    t_simplify: float = 0.0  # [s] OMPL: PathSimplifier.reduceVertices + simplifyMax (all attempts)
    light: float | None = None  # [rad] OMPL: length after one reduceVertices (before simplifyMax)
    light_ok: bool | None = None  # ... that path passes the dense re-check
    t_light: float = 0.0  # [s] OMPL: that reduceVertices
    status: str = ""


@dataclass
class Problem:
    label: str  # object robot mode
    dof: int
    budget: int
    constraint: str  # '' (collisions only) or the held object's constraint(s)
    projected: bool  # the planner searches with a projection onto the constraint
    key: str  # sha1 of start, goal and budget
    runs: dict = field(default_factory=dict)  # method -> [Run per seed]
    repeat: dict = field(default_factory=dict)  # method -> seed 0 solved again gave the same path


def length(q: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum()) if len(q) > 1 else 0.0


def dense_ok(q: np.ndarray, check, step: float) -> bool:
    """The planner's final check: the path densified to ``step`` (L∞) and every sample checked."""
    return motion.first_colliding(densify(np.asarray(q, float), step)[1:], check) < 0


# ------------------------------------------------------------------------------------------ own


class _Shortcuts:
    """Records the path handed to ``motion._shortcut`` and what it returned (the last call wins:
    the fine re-search, when the coarse path failed its dense check)."""

    def __init__(self):
        self.real = motion._shortcut
        self.last = None
        self.calls = 0

    def __call__(self, path, check, rng, step, tries=60):
        out = self.real(path, check, rng, step, tries)
        self.last = (np.array(path), np.array(out))
        self.calls += 1
        return out


SHORTCUTS = _Shortcuts()


def run_own(qa, qb, lo, hi, check, seed, budget, mc, project) -> tuple[Run, object]:
    SHORTCUTS.last, SHORTCUTS.calls = None, 0
    t = time.perf_counter()
    r = motion.rrt_path(qa, qb, lo, hi, check, seed=seed, max_iter=budget, mc=mc, project=project)
    dt = time.perf_counter() - t
    run = Run(bool(r.ok), dt, found=SHORTCUTS.last is not None, retried=SHORTCUTS.calls > 1,
              status="ok" if r.ok else (r.kind or "no_path"))
    if SHORTCUTS.last is not None:
        raw, simple = SHORTCUTS.last
        run.raw, run.simple = length(raw), length(simple)
        run.raw_dense_ok = dense_ok(raw, check, mc.joint_step)
    if r.ok:
        run.ok = dense_ok(r.q, check, mc.joint_step)  # (rrt_path checked it already: checked again here)
    return run, r


# ----------------------------------------------------------------------------------------- OMPL


def reseed(seed: int) -> None:
    """The RNG instances built from now on get local seeds that depend on ``seed`` alone (OMPL
    logs an error for a re-seed after the first draw, and re-seeds all the same)."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(int(seed) + 1)  # (0 is refused)
    ou.setLogLevel(level)


def _q(state, n: int) -> np.ndarray:
    return np.fromiter((state[i] for i in range(n)), float, n)


class BatchMotionValidator(ob.MotionValidator):
    """An edge checked as ``motion._edge_free`` checks it: samples every ``step`` (L∞) after the
    first state, up to and with the last, in one ``first_colliding`` call."""

    def __init__(self, si, check, n: int, step: float):
        super().__init__(si)
        self.check, self.n, self.step = check, n, step

    def checkMotion(self, s1, s2) -> bool:
        return motion._edge_free(_q(s1, self.n), _q(s2, self.n), self.check, self.step)


def ompl_search(qa, qb, lo, hi, check, seed, budget, mc, edge: float, batch: bool):
    """(solved, raw path (K, n), simplified path (K', n), status, solve time, simplify time, path
    after the first simplification step alone (reduceVertices), its time)."""
    n = len(qa)
    reseed(seed)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    fast = getattr(check, "fast", check)
    si.setStateValidityChecker(lambda s: not fast(_q(s, n)))
    # checked states at most ``edge`` apart (L2): the resolution is a fraction of the space's extent
    si.setStateValidityCheckingResolution(edge / space.getMaximumExtent())
    mv = None
    if batch:
        mv = BatchMotionValidator(si, check, n, edge)
        si.setMotionValidator(mv)
    si.setup()
    start, goal = space.allocState(), space.allocState()
    for i in range(n):  # (space.copyFromReals crashes the 2.0.1 wheel)
        start[i], goal[i] = float(qa[i]), float(qb[i])
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(si)
    planner.setRange(mc.rrt_step)
    planner.setProblemDefinition(pdef)
    planner.setup()
    count = [0]
    t_end = time.perf_counter() + TIME_CAP

    def stop() -> bool:  # evaluated once per iteration of RRTConnect's loop
        count[0] += 1
        return count[0] > budget or time.perf_counter() > t_end

    t = time.perf_counter()
    status = planner.solve(ob.PlannerTerminationCondition(stop))
    t_solve = time.perf_counter() - t
    solved = str(status) == "Exact solution"
    if not solved:
        return False, None, None, str(status), t_solve, 0.0, None, 0.0
    path = pdef.getSolutionPath()
    raw = np.array([_q(path.getState(k), n) for k in range(path.getStateCount())])
    t = time.perf_counter()
    simplifier = og.PathSimplifier(si)
    simplifier.reduceVertices(path)  # a light simplification: one pass of random shortcuts between vertices
    t_light = time.perf_counter() - t
    light = np.array([_q(path.getState(k), n) for k in range(path.getStateCount())])
    simplifier.simplifyMax(path)  # OMPL's full one (until nothing improves), as simplifySolution
    simple = np.array([_q(path.getState(k), n) for k in range(path.getStateCount())])
    del mv
    return True, raw, simple, str(status), t_solve, time.perf_counter() - t, light, t_light


def run_ompl(qa, qb, lo, hi, check, seed, budget, mc, batch: bool) -> Run:
    t = time.perf_counter()
    js = mc.joint_step
    solved, raw, simple, status, ts, tp, light, tl = ompl_search(qa, qb, lo, hi, check, seed, budget, mc, 2 * js, batch)
    run = Run(False, 0.0, found=solved, status=status, t_solve=ts, t_simplify=tp, t_light=tl)
    if solved:
        run.light, run.light_ok = length(light), dense_ok(light, check, js)
        run.raw, run.simple = length(raw), length(simple)
        run.raw_dense_ok = dense_ok(raw, check, js)
        run.digest = hashlib.sha1(raw.tobytes() + simple.tobytes()).hexdigest()
        run.ok = dense_ok(simple, check, js)
        if not run.ok:  # as the own code: search again, edges checked every joint_step
            run.retried = True
            solved, raw, simple, status, ts, tp, _, _ = ompl_search(qa, qb, lo, hi, check, seed, budget, mc, js, batch)
            run.t_solve, run.t_simplify = run.t_solve + ts, run.t_simplify + tp
            run.ok = solved and dense_ok(simple, check, js)
            if solved:
                run.raw, run.simple = length(raw), length(simple)
                run.digest += hashlib.sha1(raw.tobytes() + simple.tobytes()).hexdigest()
    run.time = time.perf_counter() - t
    return run


# ------------------------------------------------------------------------------------ recording


class Recorder:
    """Wraps ``moves.rrt_path``: each new search is solved by every method and seed on the spot;
    the planner gets the own result for its own seed (the same as unwrapped)."""

    def __init__(self, seeds: int, console: Console):
        self.seeds, self.console = seeds, console
        self.problems: list[Problem] = []
        self.label = ""
        self.seen: set = set()

    def __call__(self, qa, qb, lo, hi, check, seed=0, max_iter=1500, mc=None, coarse=True, project=None):
        mc = mc or motion._DEFAULT
        qa, qb = np.asarray(qa, float), np.asarray(qb, float)
        key = hashlib.sha1(qa.tobytes() + qb.tobytes() + str(max_iter).encode()).hexdigest()[:12]
        if (self.label, key) in self.seen or not coarse:  # the same search again within this plan
            return motion.rrt_path(qa, qb, lo, hi, check, seed=seed, max_iter=max_iter, mc=mc, coarse=coarse,
                                   project=project)
        self.seen.add((self.label, key))
        proj = getattr(check, "project", None)
        p = Problem(self.label, len(qa), max_iter, getattr(check, "constraint", ""), project is not None, key)
        planner_result = None
        for method in METHODS:
            if method == "own-rej" and proj is None:
                continue
            runs = []
            for s in range(self.seeds):
                if method in ("own", "own-rej"):
                    run, r = run_own(qa, qb, lo, hi, check, seed + s, max_iter, mc,
                                     project if method == "own" else None)
                    if method == "own" and s == 0:
                        planner_result = r
                else:
                    run = run_ompl(qa, qb, lo, hi, check, seed + s, max_iter, mc, batch=method == "ompl-batch")
                runs.append(run)
            p.runs[method] = runs
        # determinism within the process: seed 0 once more, after the other seeds' searches (and all
        # the searches before this one) built and drew from their own RNG instances
        for method in ("ompl", "ompl-batch"):
            again = run_ompl(qa, qb, lo, hi, check, seed, max_iter, mc, batch=method == "ompl-batch")
            first = p.runs[method][0]
            p.repeat[method] = again.digest == first.digest and again.ok == first.ok
        self.problems.append(p)
        self.console.log(f"{p.label}: search {len(self.problems)} ({p.dof} dof, {max_iter} it"
                         f"{', ' + p.constraint if p.constraint else ''}): "
                         + ", ".join(f"{m} {sum(r.ok for r in rs)}/{len(rs)}" for m, rs in p.runs.items()))
        return planner_result


def stats(runs: list[Run]) -> dict:
    ok = [r for r in runs if r.ok]
    t_ok = [r.time for r in ok]
    found = [r for r in runs if r.found]
    return {
        "n": len(runs), "ok": len(ok), "found": len(found),
        "raw_fail": sum(1 for r in found if r.raw_dense_ok is False),
        "retried": sum(r.retried for r in runs),
        "t_med": float(np.median(t_ok)) if t_ok else None,
        "t_p90": float(np.percentile(t_ok, 90)) if t_ok else None,
        "t_mean_all": float(np.mean([r.time for r in runs])) if runs else None,
        "raw_med": float(np.median([r.raw for r in ok])) if ok else None,
        "simple_med": float(np.median([r.simple for r in ok])) if ok else None,
        "solve_med": float(np.median([r.t_solve for r in ok])) if ok else None,
        "simplify_med": float(np.median([r.t_simplify for r in ok])) if ok else None,
        "light_med": float(np.median(light)) if (light := [r.light for r in ok if r.light is not None]) else None,
        "light_ok": sum(bool(r.light_ok) for r in found), "light_n": sum(r.light is not None for r in found),
        "t_light_med": float(np.median([r.t_solve + r.t_light for r in ok])) if ok else None,
    }


def fmt(v, d=3):
    return "" if v is None else f"{v:.{d}f}"


def machine() -> str:
    cpu = "?"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), "?")
    except OSError:
        pass
    return f"{platform.node()}, {os.cpu_count()} cores (nproc), CPU {cpu}, Python {platform.python_version()}, " \
           f"ompl {getattr(ompl, '__version__', '2.0.1')}"


def table(console: Console, problems: list[Problem], title: str, methods) -> dict:
    t = Table(title=title)
    cols = ("planner", "solved (valid)", "trees met", "tree path fails dense check", "re-searched",
            "median time [s] (solved)", "p90 time [s] (solved)", "mean time [s] (all)",
            "median length raw [rad]", "median length simplified [rad]")
    for c in cols:
        t.add_column(escape(c), justify="left" if c == "planner" else "right")
    out = {}
    for m in methods:
        runs = [r for p in problems for r in p.runs.get(m, [])]
        if not runs:
            continue
        s = stats(runs)
        out[m] = s
        t.add_row(m, f"{s['ok']}/{s['n']}", f"{s['found']}", f"{s['raw_fail']}", f"{s['retried']}",
                  fmt(s["t_med"]), fmt(s["t_p90"]), fmt(s["t_mean_all"]), fmt(s["raw_med"], 2),
                  fmt(s["simple_med"], 2))
    console.print(t)
    for m in methods:
        fails = {}
        for p in problems:
            for r in p.runs.get(m, []):
                if not r.ok:
                    why = "dense re-check" if r.found else {"no_path": "budget ran out", "Approximate solution":
                                                             "budget ran out", "Timeout": "budget ran out"}.get(r.status, r.status)
                    fails[why] = fails.get(why, 0) + 1
        if fails:
            out.setdefault(m, {})["failures"] = fails
            console.print(f"  {m} failures: " + ", ".join(f"{k} {v}" for k, v in sorted(fails.items())))
        s = out.get(m, {})
        if m.startswith("ompl") and s.get("light_med") is not None:
            console.print(f"  {m} (solved): median RRTConnect.solve {s['solve_med']:.3f} s, simplification "
                          f"{s['simplify_med']:.3f} s; after reduceVertices alone: median length "
                          f"{s['light_med']:.2f} rad, solve + reduceVertices {s['t_light_med']:.3f} s, dense re-check "
                          f"passed {s['light_ok']}/{s['light_n']}")
    return out


def paired(console: Console, problems: list[Problem], a: str, b: str) -> dict | None:
    """Where both solved the same search and seed: median of b / a (time, simplified length)."""
    pairs = [(ra, rb) for p in problems if a in p.runs and b in p.runs for ra, rb in zip(p.runs[a], p.runs[b])
             if ra.ok and rb.ok]
    if not pairs:
        return None
    out = {"pairs": len(pairs),
           "time_ratio": float(np.median([rb.time / max(ra.time, 1e-9) for ra, rb in pairs])),
           "len_ratio": float(np.median([rb.simple / max(ra.simple, 1e-9) for ra, rb in pairs])),
           f"{a}_len": float(np.median([ra.simple for ra, _ in pairs])),
           f"{b}_len": float(np.median([rb.simple for _, rb in pairs]))}
    console.print(f"  {b} vs {a}, both solved ({out['pairs']} search × seed pairs): median time ratio "
                  f"{out['time_ratio']:.2f}, median simplified length {out[f'{b}_len']:.2f} vs "
                  f"{out[f'{a}_len']:.2f} rad (median ratio {out['len_ratio']:.2f})")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5, help="seeds per search and method")
    ap.add_argument("--robots", default="humanoid,baxter")
    ap.add_argument("--modes", default="direct,h2g2")
    ap.add_argument("--objects", default=",".join(studio.list_objects()))
    ap.add_argument("--json", default="", help="write the figures and every OMPL path's digest here")
    args = ap.parse_args(argv)
    console = Console(width=190)
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    console.print(f"machine: {machine()}; {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC")

    rec = Recorder(args.seeds, console)
    real_search, real_shortcut = moves.rrt_path, motion._shortcut
    moves.rrt_path, motion._shortcut = rec, SHORTCUTS
    t0 = time.perf_counter()
    try:
        for robot in args.robots.split(","):
            for mode in args.modes.split(","):
                for name in args.objects.split(","):
                    rec.label = f"{name} {robot} {mode}"
                    studio.plan_handover(name, robot, "default", mode=mode, seed=0)
    finally:
        moves.rrt_path, motion._shortcut = real_search, real_shortcut
    wall = time.perf_counter() - t0
    probs = rec.problems
    repeats = {"same": sum(v for p in probs for v in p.repeat.values()),
               "differ": sum(not v for p in probs for v in p.repeat.values())}
    free = [p for p in probs if not p.constraint]
    held = [p for p in probs if p.constraint]
    upright = [p for p in held if p.projected]
    hazard = [p for p in held if not p.projected]
    console.print(f"{len(probs)} joint-space searches of the planner ({len(free)} collisions only, {len(held)} "
                  f"with an upright/hazard constraint; budgets: "
                  f"{sum(p.budget == 300 for p in probs)} × 300, {sum(p.budget != 300 for p in probs)} × 1500 "
                  f"iterations) × {args.seeds} seeds; {wall:.0f} s in all")
    figures = {"machine": machine(), "searches": len(probs), "seeds": args.seeds}
    figures["all"] = table(console, probs, f"all {len(probs)} searches", ("own", "ompl", "ompl-batch"))
    figures["free"] = table(console, free, f"{len(free)} searches, collisions only", ("own", "ompl", "ompl-batch"))
    figures["upright"] = table(console, upright, f"{len(upright)} searches under the upright constraint "
                                                 "(own: with its projection, own-rej: without)", METHODS)
    figures["hazard"] = table(console, hazard, f"{len(hazard)} searches under the hazard constraint only",
                              ("own", "ompl", "ompl-batch"))
    figures["paired"] = {f"{b}/{a}": paired(console, probs, a, b)
                         for a, b in (("own", "ompl"), ("own", "ompl-batch"), ("own-rej", "ompl-batch"))}
    console.print(f"determinism within the process (each search's OMPL seed 0 solved again after its other seeds): "
                  f"{repeats['same']} same path, {repeats['differ']} differ")
    digest = hashlib.sha1("".join(p.key + r.digest for p in probs for m in ("ompl", "ompl-batch")
                                  for r in p.runs[m]).encode()).hexdigest()
    console.print(f"digest of every OMPL path (compare across processes): {digest}")
    figures["repeats"], figures["digest"] = repeats, digest
    if args.json:
        figures["problems"] = [{"label": p.label, "key": p.key, "dof": p.dof, "budget": p.budget,
                                "constraint": p.constraint, "projected": p.projected,
                                "runs": {m: [r.__dict__ for r in rs] for m, rs in p.runs.items()},
                                "repeat": p.repeat} for p in probs]
        with open(args.json, "w") as f:
            json.dump(figures, f, indent=1)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)  # (the ompl 2.0.1 wheel's nanobind reports leaked instances at a normal exit)


if __name__ == "__main__":
    main()
