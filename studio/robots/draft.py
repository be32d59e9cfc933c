"""``hstudio robot init``: a draft robot.yaml from a URDF (and its SRDF), with what it could not decide.

The arms come from the SRDF's chain groups, else from the URDF's tree (a run of five or more revolute
joints that ends at a leaf and starts where the tree branches or at a prismatic joint); ``home`` from
the SRDF's group states (else mid-limits); the SRDF's disabled collision pairs by reference; a
gripper from the fingers below each tip (one joint that opens them, the others mimicking it), else
the 85 mm parallel gripper at the tip's frame; every other joint locked; the base raised so that the
lowest collision geometry stands on the floor. The URDF stays in its installed package when it lies
in one; otherwise it is copied into the robot's folder with the meshes it names.
"""

from __future__ import annotations

import re
import shutil
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np

from ..errors import ConfigError, PathEscapeError
from ..workspace import inside
from .urdf_check import parse_xml, read_urdf

_NOT_ARM = re.compile(r"leg|hip|knee|ankle|foot|head|neck|wheel|caster|gripper|finger|thumb|hand", re.I)
_FINGER = re.compile(r"finger|gripper|thumb|hand|jaw|claw", re.I)
_HOME = re.compile(r"home|ready|default|rest|sit|start|init", re.I)
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    lower: float | None
    upper: float | None
    mimic: str | None

    @property
    def range(self) -> tuple[float, float]:
        """Its limits, ±π where the URDF gives none (a continuous joint)."""
        return (self.lower if self.lower is not None else -np.pi, self.upper if self.upper is not None else np.pi)


@dataclass
class Draft:
    """A drafted robot: its robot.yaml as a mapping, the notes on what could not be decided, and the
    files to copy into the robot's folder ({destination relative to it: source})."""

    name: str
    yaml: dict
    notes: list[str] = field(default_factory=list)
    copies: dict[str, Path] = field(default_factory=dict)
    arms: dict[str, dict] = field(default_factory=dict)  # arm -> {dof, joints, tip, gripper, home, from}
    urdf_text: str | None = None  # the copied URDF with its mesh references rewritten
    needs_home: list[str] = field(default_factory=list)  # arms whose home is to be sampled (rest_pose)
    needs_tcp: list[str] = field(default_factory=list)  # arms whose TCP is to be guessed from the hand (hand_tcp)


def _tree(urdf: ET.Element):
    joints = {}
    for j in urdf.findall("joint"):
        lim, m = j.find("limit"), j.find("mimic")
        lo = float(lim.get("lower")) if lim is not None and lim.get("lower") is not None else None
        hi = float(lim.get("upper")) if lim is not None and lim.get("upper") is not None else None
        joints[j.get("name")] = _Joint(j.get("name"), j.get("type"), j.find("parent").get("link"),
                                       j.find("child").get("link"), lo, hi, m.get("joint") if m is not None else None)
    by_child = {j.child: j for j in joints.values()}
    children: dict[str, list[_Joint]] = {}
    for j in joints.values():
        children.setdefault(j.parent, []).append(j)
    links = [lk.get("name") for lk in urdf.findall("link")]
    return joints, by_child, children, links


def _moving(j: _Joint) -> bool:
    return j.type in ("revolute", "continuous", "prismatic")


def _path_joints(link: str, stop: str | None, by_child) -> list[_Joint]:
    """The joints from ``stop`` (exclusive; None: the root) down to ``link``, top first."""
    out = []
    while link in by_child and link != stop:
        j = by_child[link]
        out.append(j)
        link = j.parent
    return list(reversed(out))


def chain_dof(urdf_path, base: str, tip: str) -> int:
    """The moving joints between ``base`` and ``tip`` as the URDF file lists them (read apart from
    pinocchio's model, so that a joint the studio locked or dropped shows: ``bench ik``)."""
    _, by_child, _, _ = _tree(read_urdf(Path(urdf_path))[1])
    return sum(_moving(j) for j in _path_joints(tip, base, by_child))


def _subtree(link: str, children) -> list[str]:
    out, todo = [], [link]
    while todo:
        lk = todo.pop()
        out.append(lk)
        todo += [j.child for j in children.get(lk, [])]
    return out


def _arms_from_tree(joints, by_child, children, links) -> list[tuple[str, str, str]]:
    """(group name, base link, tip link) of each run of ≥ 5 revolute joints that ends in a leaf."""
    def moving_below(link):
        return any(_moving(joints[j.name]) for lk in _subtree(link, children) for j in children.get(lk, []))

    found = {}
    for leaf in (lk for lk in links if not children.get(lk)):
        path = _path_joints(leaf, None, by_child)
        k = len(path)
        while k and (not _moving(path[k - 1]) or path[k - 1].mimic or _FINGER.search(path[k - 1].name)):
            k -= 1  # the fingers and fixed frames below the arm
        run = []
        while k and path[k - 1].type in ("revolute", "continuous", "fixed") and not path[k - 1].mimic:
            j = path[k - 1]
            if j.type != "fixed":
                run.append(j)
            k -= 1
            branches = sum(1 for c in children.get(j.parent, []) if moving_below(c.child) or _moving(c))
            if branches > 1:
                break
        run.reverse()
        if len(run) >= 5 and not any(_NOT_ARM.search(j.name) for j in run):
            found[run[-1].child] = ("+".join(j.name for j in run), run[0].parent, run[-1].child)
    return list(found.values())


def _arm_names(groups: list[str]) -> list[str]:
    def side(g):
        if re.search(r"(^|[_\W])(l|left)([_\W]|$)|^l[A-Z_]|left", g, re.I) and not re.search(r"right", g, re.I):
            return "left"
        if re.search(r"(^|[_\W])(r|right)([_\W]|$)|^r[A-Z_]|right", g, re.I):
            return "right"
        return None

    sides = [side(g) for g in groups]
    if len(groups) == 2 and sorted(s or "" for s in sides) == ["left", "right"]:
        return sides
    return ["arm"] if len(groups) == 1 else [f"arm{k + 1}" for k in range(len(groups))]


def _installed_package(path: Path) -> tuple[str, Path] | None:
    from .urdf import PACKAGE_DISTRIBUTIONS, package_folder

    for name in PACKAGE_DISTRIBUTIONS:
        try:
            root = package_folder(name)
        except ConfigError:
            continue
        if inside(path, root):
            return name, root
    return None


def _mesh_source(uri: str, urdf_path: Path, package_dirs: dict[str, Path]) -> Path:
    u = urlparse(uri)
    if u.scheme == "package":
        if u.netloc in package_dirs:
            return package_dirs[u.netloc] / unquote(u.path).lstrip("/")
        for parent in urdf_path.resolve().parents:  # a ROS layout: .../NAME/urdf/robot.urdf
            if parent.name == u.netloc:
                return parent / unquote(u.path).lstrip("/")
        raise ConfigError(f"{urdf_path.name}: mesh {uri!r} names package {u.netloc!r}, which is not an ancestor "
                          f"folder of the URDF; give its folder with --package {u.netloc}=DIR")
    if u.scheme == "file":
        return Path(unquote(u.path))
    if u.scheme == "":
        return urdf_path.parent / uri
    raise ConfigError(f"{urdf_path.name}: mesh {uri!r}: only package://, file:// and relative paths can be read")


def draft_robot(urdf_path: Path, srdf_path: Path | None = None, name: str | None = None,
                package_dirs: dict[str, Path] | None = None) -> Draft:
    """Draft a robot.yaml for ``urdf_path`` (see the module's docstring). Nothing is written."""
    urdf_path = Path(urdf_path).resolve()
    if not urdf_path.is_file():
        raise ConfigError(f"URDF not found: {urdf_path}")
    def parse(path):
        try:
            return parse_xml(Path(path).read_bytes(), str(path))  # (entities refused, UTF-8, one root)
        except OSError as e:
            raise ConfigError(f"cannot read {path}: {e}") from None

    urdf = parse(urdf_path)
    srdf = parse(srdf_path) if srdf_path else None
    if urdf.tag != "robot":
        raise ConfigError(f"{urdf_path.name}: not a URDF (its root element is <{urdf.tag}>, not <robot>)")
    name = name or re.sub(r"[^A-Za-z0-9_.-]", "_", urdf.get("name") or urdf_path.stem)
    if not NAME.fullmatch(name):
        raise ConfigError(f"robot name {name!r}: use letters, digits, '_', '.', '-' (up to 64, starting with a letter or digit)")
    joints, by_child, children, links = _tree(urdf)
    d = Draft(name, {})
    has_geo = {lk.get("name") for lk in urdf.findall("link") if lk.find("collision") is not None}

    # ---- arms ---------------------------------------------------------------------------------
    groups = []
    if srdf is not None:
        for g in srdf.findall("group"):
            ch = g.find("chain")
            gname = g.get("name", "")
            if ch is None or (_NOT_ARM.search(gname) and "arm" not in gname):
                continue
            base, tip = ch.get("base_link"), ch.get("tip_link")
            if base not in links or tip not in links:
                d.notes.append(f"SRDF group {g.get('name')!r}: links {base!r}/{tip!r} are not in the URDF; skipped")
                continue
            n = sum(1 for j in _path_joints(tip, base, by_child) if _moving(j))
            if n >= 4:
                groups.append((g.get("name"), base, tip))
        if not groups:
            d.notes.append("the SRDF has no arm chain group (a <group> with a <chain> of ≥ 4 joints): arms found "
                           "from the URDF's tree instead")
    if not groups:
        groups = _arms_from_tree(joints, by_child, children, links)
    if not groups:
        raise ConfigError(f"{urdf_path.name}: found no arm (a chain of ≥ 5 revolute joints ending at a leaf link); "
                          "write the robot.yaml by hand (docs/robots.md) or give an SRDF with arm groups")
    states = {}
    if srdf is not None:
        for st in srdf.findall("group_state"):
            states[st.get("name")] = {j.get("name"): float(j.get("value").split()[0]) for j in st.findall("joint")}
    arm_joint_names: set[str] = set()
    arms, tops = {}, []
    for arm, (gname, base, tip) in zip(_arm_names([g[0] for g in groups]), groups):
        chain = [j for j in _path_joints(tip, base, by_child) if _moving(j)]
        names = [j.name for j in chain]
        arm_joint_names |= set(names)
        entry: dict = {"base": base, "tip": tip}
        # gripper: one joint below the tip that opens two fingertip links (the others mimic it)
        below = _subtree(chain[-1].child, children)  # the hand: what hangs below the last arm joint
        masters = [j for lk in below for j in children.get(lk, []) if _moving(j) and not j.mimic]
        grip = None
        if len(masters) == 1:
            m = masters[0]
            followers = {m.name} | {j.name for j in joints.values() if j.mimic == m.name}
            leaves = [lk for lk in _subtree(m.parent, children) if not any(_moving(c) or c.child in has_geo
                      for c in children.get(lk, [])) and lk in has_geo
                      and any(j.name in followers for j in _path_joints(lk, m.parent, by_child))]
            depth = {lk: len(_path_joints(lk, m.parent, by_child)) for lk in leaves}
            leaves = [lk for lk in leaves if depth[lk] == max(depth.values(), default=0)]  # fingertips, not links
            if len(leaves) == 2:
                grip = {"joint": m.name, "fingers": leaves, "palm": m.parent if m.parent in has_geo else None}
        if grip:
            entry["gripper"] = {k: v for k, v in grip.items() if v}
            gdesc = f"fingers {grip['fingers'][0]}, {grip['fingers'][1]} (joint {grip['joint']})"
        else:
            entry["gripper"] = "parallel_85"
            entry["tcp"] = {"xyz": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]}
            if not any(e.get("parent_link") == tip for e in (srdf.findall("end_effector") if srdf is not None else [])):
                d.needs_tcp.append(arm)  # no end-effector frame named: guessed from the hand (hand_tcp)
            gdesc = "parallel_85 (no finger joint found)"
            d.notes.append(f"arm {arm!r}: no finger joint below {tip!r}; it carries the built-in 85 mm parallel gripper "
                           f"with its TCP at {tip!r}'s frame (the SRDF's end effector) or guessed from the hand's "
                           "geometry: check that tcp: has z from the palm to the fingertips and y along the closing axis")
        home_src = None
        for sname in sorted(states, key=lambda s: (not _HOME.search(s), s)):
            if all(n in states[sname] for n in names):
                entry["home"] = [round(states[sname][n], 6) for n in names]
                home_src = f"SRDF state {sname!r}"
                break
        if home_src is None:
            entry["home"] = [round(float(np.clip(0.0, *j.range)), 6) for j in chain]
            home_src = "sampled (no SRDF state)"
            d.needs_home.append(arm)
            d.notes.append(f"arm {arm!r}: no SRDF state holds all its joints: home is a self-collision-free pose "
                           "drawn at random with the hand hanging below the shoulder; check it clears "
                           "your table")
        top = chain[0].child
        tops.append(top)
        # without a grip, the built-in gripper stands in for the finger links
        own = set(grip["fingers"]) | {grip.get("palm")} if grip else \
            {lk for lk in below if lk != tip and _FINGER.search(lk) and lk not in [j.child for j in chain]}
        entry["collision_links"] = [lk for lk in _subtree(top, children) if lk in has_geo and lk not in own]
        if not grip and own & has_geo:
            d.notes.append(f"arm {arm!r}: the links {', '.join(sorted(own & has_geo))} (fingers that do not move) "
                           "are left out of collision: the 85 mm gripper's boxes stand in for them")
        arms[arm] = entry
        d.arms[arm] = {"dof": len(names), "joints": names, "tip": tip, "gripper": gdesc, "home": home_src,
                       "from": f"SRDF group {gname!r}" if srdf is not None and "+" not in gname else "the URDF's tree"}
    moved = {lk for t in tops for lk in _subtree(t, children)}  # everything an arm carries, its hand included
    body = [lk for lk in links if lk in has_geo and lk not in moved]
    # ---- locks: every other moving joint, SRDF state values where there are, else 0 / mid-range ------
    counts = Counter(j.name for e in arms.values() for j in _path_joints(e["tip"], e["base"], by_child))
    state_vals = {k: v for s in states.values() for k, v in s.items()}
    above = {j.name for e in arms.values() for j in _path_joints(e["base"], None, by_child)}  # a lift, a trunk
    lock = {}
    for j in joints.values():
        if not _moving(j) or j.mimic or (j.name in arm_joint_names and counts.get(j.name, 0) < 2):
            continue
        lo, hi = j.range
        carries = counts.get(j.name, 0) > 1 or j.name in above
        v = state_vals.get(j.name, (lo + hi) / 2 if carries else float(np.clip(0.0, lo, hi)))
        lock[j.name] = round(float(v), 6)
        if carries:
            what = "on both arms' chains" if counts.get(j.name, 0) > 1 else "above the arms"
            d.notes.append(f"joint {j.name!r} is {what} (a torso or lift): it is held at {v:g} (lock:, range "
                           f"[{lo:g}, {hi:g}]{', from the SRDF' if j.name in state_vals else ', mid-range'}); set the value you want")
    # ---- where the URDF is read from ---------------------------------------------------------------
    pkg = _installed_package(urdf_path)
    urdf_spec: dict = {}
    if pkg:
        pname, proot = pkg
        rel = urdf_path.relative_to(proot.resolve())
        parts = rel.parts
        sub = Path(*parts[:2]) if len(parts) > 2 and parts[0] == "robots" else Path(parts[0])
        urdf_spec = {"package": pname, "path": rel.as_posix(), "package_root": sub.as_posix()}
        if srdf_path:
            srel = Path(srdf_path).resolve()
            if not inside(srel, proot / sub):
                raise PathEscapeError(f"the SRDF {srdf_path} lies outside {proot / sub}, the URDF's package folder")
            urdf_spec["srdf"] = srel.relative_to(proot.resolve()).as_posix()
    else:
        urdf_spec = {"package": None, "path": urdf_path.name}
        seen: dict[Path, str] = {}
        for mesh in urdf.iter("mesh"):
            src = _mesh_source(mesh.get("filename"), urdf_path, package_dirs or {}).resolve()
            if not src.is_file():
                raise ConfigError(f"{urdf_path.name}: mesh {mesh.get('filename')!r} not found ({src})")
            if src not in seen:
                seen[src] = f"meshes/{len(seen):03d}_{src.name}"
                d.copies[seen[src]] = src
            mesh.set("filename", seen[src])
        d.copies[urdf_path.name] = urdf_path
        d.notes.append(f"the URDF is not in an installed package: it is copied into the robot's folder with its "
                       f"{len(seen)} mesh files (their references rewritten to meshes/...)")
        d.urdf_text = ET.tostring(urdf, encoding="unicode")
        if srdf_path:
            d.copies[Path(srdf_path).name] = Path(srdf_path).resolve()
            urdf_spec["srdf"] = Path(srdf_path).name
    d.yaml = {"name": name, "description": f"drafted by hstudio robot init from {urdf_path.name}"
                                           + (f" and {Path(srdf_path).name}" if srdf_path else ""),
              "kind": "urdf", "urdf": urdf_spec, "base": {"xyz": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]},
              "lock": lock, "arms": arms, "body_links": body}
    if srdf is None:
        d.notes.append("no SRDF: no collision pairs are disabled (pairs touching at home are dropped when the "
                       "robot loads); give --srdf to take its <disable_collisions>")
    return d


def write_draft(d: Draft, folder: Path, overwrite: bool = False) -> Path:
    """Write the draft's robot.yaml (and its copies) into ``folder``; refuse to replace a robot.yaml
    unless ``overwrite``."""
    import yaml

    folder = Path(folder)
    target = folder / "robot.yaml"
    if target.exists() and not overwrite:
        raise ConfigError(f"{target} exists; pass --force to replace it")
    from ..config import validate_model
    from .spec import RobotSpec

    validate_model(RobotSpec, d.yaml, target)  # every number within what a robot.yaml may hold, before anything is written
    folder.mkdir(parents=True, exist_ok=True)
    for rel, src in d.copies.items():
        dst = folder / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if rel == d.yaml["urdf"]["path"] and d.urdf_text is not None:
            dst.write_text(d.urdf_text)
        else:
            shutil.copyfile(src, dst)
    header = ["# Drafted by `hstudio robot init`: check every value (docs/robots.md). What it could not decide:"]
    header += [f"#  - {n}" for n in d.notes] or ["#  - nothing"]
    target.write_text("\n".join(header) + "\n" + yaml.safe_dump(d.yaml, sort_keys=False, width=110, default_flow_style=None))
    return target
