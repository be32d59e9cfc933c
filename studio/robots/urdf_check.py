"""URDF and SRDF files read safely and checked before any library sees them.

``parse_xml`` reads an XML file's bytes with entity declarations refused (no billion laughs, no
external entities: what ``defusedxml`` refuses, with the standard library's expat), one root
element, UTF-8 text and a size cap. ``read_urdf`` then checks the robot it describes the way
pinocchio's parser (urdfdom) needs it, but says what is wrong: every link and joint named, names
unique among links and among joints (a link and a joint may share one: pinocchio types its frames,
and real robots do it), joint types known, parent and child
links that exist, one tree (one root link, no link with two parents, no cycle), every number
finite and of the right count (origins, axes, limits, mimic, inertia, shapes), shapes of positive
size, meshes with a file name. Every failure is a ``URDFError`` (a ``ConfigError``, so a 422).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.parsers import expat

from ..errors import URDFError

MAX_XML_BYTES = 20_000_000  # [bytes] of a URDF or SRDF (example-robot-data's largest: ~0.4 MB)
MAX_ELEMENTS = 100_000  # [count] links and joints of one URDF
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
LIMITED = ("revolute", "prismatic")  # joint types whose <limit> is required


def parse_xml(data: bytes, source: str) -> ET.Element:
    """The root element of an XML document, or URDFError: over MAX_XML_BYTES, not UTF-8, with a
    DTD that declares entities, not well-formed (two root elements, say)."""
    if len(data) > MAX_XML_BYTES:
        raise URDFError(f"{source}: {len(data)} bytes is over the limit of {MAX_XML_BYTES} for a URDF/SRDF file")
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise URDFError(f"{source}: not UTF-8 text (byte {e.start}); URDF and SRDF files must be UTF-8") from None
    p = expat.ParserCreate()

    def refuse(*_args):
        raise URDFError(f"{source}: declares XML entities (<!ENTITY …>); entities are not accepted in a URDF or "
                        "SRDF: write the values out")

    p.EntityDeclHandler = refuse
    p.UnparsedEntityDeclHandler = refuse
    p.ExternalEntityRefHandler = refuse
    try:
        p.Parse(data, True)
    except expat.ExpatError as e:
        hint = " (a file holds one root element, <robot>)" if "junk after document element" in str(e) else ""
        raise URDFError(f"{source}: not well-formed XML: {e}{hint}") from None
    return ET.fromstring(data)  # (well-formed and entity-free: the same document again, as a tree)


def read_urdf(path: Path, source: str | None = None) -> tuple[str, ET.Element]:
    """The URDF at ``path`` as (text, root element), checked (see the module docstring)."""
    path = Path(path)
    source = source or path.name
    try:
        data = path.read_bytes()[: MAX_XML_BYTES + 1]
    except OSError as e:
        raise URDFError(f"{source}: cannot read the URDF: {e.strerror or e}") from None
    root = parse_xml(data, source)
    check_urdf(root, source)
    return data.decode("utf-8"), root


def _numbers(el: ET.Element | None, attr: str, n: int, where: str, default: str | None = None,
             positive: bool = False) -> list[float]:
    """``n`` finite numbers from attribute ``attr`` of ``el`` (``default`` when it is absent)."""
    text = el.get(attr, default) if el is not None else default
    if text is None:
        raise URDFError(f"{where}: the attribute {attr!r} is missing; give {n} number{'s' if n > 1 else ''}")
    parts = text.split()
    try:
        vals = [float(v) for v in parts]
    except ValueError:
        vals = []
    if len(parts) != n or len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise URDFError(f"{where}: {attr}={text[:60]!r} is not {n} finite number{'s' if n > 1 else ''}")
    if positive and not all(v > 0 for v in vals):
        raise URDFError(f"{where}: {attr}={text[:60]!r}: every value must be > 0")
    return vals


def _origin(el: ET.Element, where: str) -> None:
    o = el.find("origin")
    if o is not None:
        _numbers(o, "xyz", 3, f"{where} <origin>", "0 0 0")
        _numbers(o, "rpy", 3, f"{where} <origin>", "0 0 0")


def _geometry(el: ET.Element, where: str) -> None:
    geo = el.find("geometry")
    if geo is None or len(geo) == 0:
        raise URDFError(f"{where}: <geometry> holds no shape; give a box, cylinder, sphere or mesh")
    g = geo[0]
    w = f"{where} <{g.tag}>"
    if g.tag == "box":
        _numbers(g, "size", 3, w, positive=True)
    elif g.tag == "sphere":
        _numbers(g, "radius", 1, w, positive=True)
    elif g.tag in ("cylinder", "capsule"):
        _numbers(g, "radius", 1, w, positive=True)
        _numbers(g, "length", 1, w, positive=True)
    elif g.tag == "mesh":
        if not (g.get("filename") or "").strip():
            raise URDFError(f"{w}: the attribute 'filename' is missing (a path or package:// URI of the mesh)")
        if g.get("scale") is not None:
            scale = _numbers(g, "scale", 3, w)
            if not all(s != 0 for s in scale):
                raise URDFError(f"{w}: scale={g.get('scale')!r}: a scale of 0 flattens the mesh")
    else:
        raise URDFError(f"{w}: unknown shape; valid: box, cylinder, sphere, mesh")


def _link(link: ET.Element, where: str) -> None:
    inertial = link.find("inertial")
    if inertial is not None:
        _origin(inertial, f"{where} <inertial>")
        mass = inertial.find("mass")
        if mass is not None and _numbers(mass, "value", 1, f"{where} <mass>")[0] < 0:
            raise URDFError(f"{where} <mass>: value={mass.get('value')!r} must be >= 0")
        inertia = inertial.find("inertia")
        for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz") if inertia is not None else ():
            _numbers(inertia, k, 1, f"{where} <inertia>")
    for kind in ("visual", "collision"):
        for el in link.findall(kind):
            _origin(el, f"{where} <{kind}>")
            _geometry(el, f"{where} <{kind}>")


def _joint(j: ET.Element, where: str, links: set[str]) -> tuple[str, str]:
    kind = j.get("type")
    if kind is None:
        raise URDFError(f"{where}: the attribute 'type' is missing; valid: {', '.join(JOINT_TYPES)}")
    if kind not in JOINT_TYPES:
        raise URDFError(f"{where}: type={kind!r} is not a URDF joint type; valid: {', '.join(JOINT_TYPES)}")
    ends = []
    for end in ("parent", "child"):
        el = j.find(end)
        name = el.get("link") if el is not None else None
        if not name:
            raise URDFError(f"{where}: no <{end} link=…/>; a joint names its parent and child links")
        if name not in links:
            raise URDFError(f"{where}: {end} link {name!r} is not a link of the URDF")
        ends.append(name)
    _origin(j, where)
    if kind not in ("fixed", "floating"):
        axis = _numbers(j.find("axis"), "xyz", 3, f"{where} <axis>", "1 0 0")
        if math.hypot(*axis) < 1e-9:
            raise URDFError(f"{where} <axis>: xyz={' '.join(map(str, axis))!r} is not a direction (give a non-zero vector)")
    lim = j.find("limit")
    if kind in LIMITED and lim is None:
        raise URDFError(f"{where}: a {kind} joint needs <limit lower=… upper=… effort=… velocity=…/>")
    if lim is not None:
        lower = _numbers(lim, "lower", 1, f"{where} <limit>", "0")[0]
        upper = _numbers(lim, "upper", 1, f"{where} <limit>", "0")[0]
        for k in ("effort", "velocity"):
            if _numbers(lim, k, 1, f"{where} <limit>", None if kind in LIMITED else "0")[0] < 0:
                raise URDFError(f"{where} <limit>: {k}={lim.get(k)!r} must be >= 0")
        if kind in LIMITED and lower > upper:
            raise URDFError(f"{where} <limit>: lower={lower:g} is above upper={upper:g}")
    mimic = j.find("mimic")
    if mimic is not None:
        if not mimic.get("joint"):
            raise URDFError(f"{where} <mimic>: the attribute 'joint' is missing (the joint it follows)")
        _numbers(mimic, "multiplier", 1, f"{where} <mimic>", "1")
        _numbers(mimic, "offset", 1, f"{where} <mimic>", "0")
    return ends[0], ends[1]


def _names(els: list[ET.Element], what: str, source: str) -> list[str]:
    names = []
    for k, el in enumerate(els):
        name = el.get("name")
        if not name or not name.strip():
            raise URDFError(f"{source}: {what} number {k + 1} has no name; every <{what}> needs name=…")
        names.append(name)
    seen: set[str] = set()
    for n in names:
        if n in seen:
            raise URDFError(f"{source}: two {what}s are named {n!r}; every {what}'s name must be unique")
        seen.add(n)
    return names


def check_urdf(root: ET.Element, source: str) -> None:
    """Raise URDFError naming the first problem of the URDF ``root`` (see the module docstring)."""
    if root.tag != "robot":
        raise URDFError(f"{source}: not a URDF: its root element is <{root.tag[:40]}>, not <robot>")
    link_els, joint_els = root.findall("link"), root.findall("joint")
    if not link_els:
        raise URDFError(f"{source}: the URDF has no <link>; a robot needs at least one")
    if len(link_els) + len(joint_els) > MAX_ELEMENTS:
        raise URDFError(f"{source}: {len(link_els)} links and {len(joint_els)} joints; at most {MAX_ELEMENTS} in all")
    links = _names(link_els, "link", source)
    joints = _names(joint_els, "joint", source)
    for name, el in zip(links, link_els):
        _link(el, f"{source}: link {name!r}")
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for name, el in zip(joints, joint_els):
        parent, child = _joint(el, f"{source}: joint {name!r}", set(links))
        if child in parent_of:
            raise URDFError(f"{source}: link {child!r} is the child of two joints ({parent_of[child]!r} and {name!r}); "
                            "a link has one parent joint")
        parent_of[child] = name
        children.setdefault(parent, []).append(child)
    roots = [lk for lk in links if lk not in parent_of]
    if len(roots) != 1:
        listed = ", ".join(repr(r) for r in roots[:5]) or "none: the joints form a cycle"
        raise URDFError(f"{source}: the links must form one tree with one root link; roots found: {listed}")
    seen, todo = set(), [roots[0]]
    while todo:
        lk = todo.pop()
        seen.add(lk)
        todo.extend(c for c in children.get(lk, ()) if c not in seen)
    lost = [lk for lk in links if lk not in seen]
    if lost:
        raise URDFError(f"{source}: links {', '.join(repr(x) for x in lost[:5])} are not below the root link "
                        f"{roots[0]!r}: their joints form a cycle")
