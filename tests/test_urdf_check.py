"""Malformed URDFs and SRDFs in a robot zip: every one a 422 that names the problem, through the
real API (once seven kinds of them were 500s: parse errors, entities, two roots, non-UTF-8,
``scale="nan nan nan"``…). The check (``robots.urdf_check``) refuses nothing pinocchio builds
among the installed description packages' URDFs."""

from __future__ import annotations

import httpx
import pytest
import trimesh
import yaml

from studio.errors import URDFError
from studio.robots.urdf_check import parse_xml, read_urdf
from tests.loopback import API, api_server
from tests.test_bundles import zip_of

STL = trimesh.creation.box((0.1, 0.1, 0.1)).export(file_type="stl")


def toy(*, base='<link name="base"/>', root='robot name="toy3"', links="", joints="", j1="revolute",
        origin='xyz="0 0 0.2"', limit='lower="-2" upper="2" effort="1" velocity="1"', axis="0 1 0",
        tip="l3") -> str:
    """A 3-joint arm base -> l1 -> l2 -> l3 (``tip``), with one part of it replaced."""
    names = ["l1", "l2", tip]
    body = "".join(f'<link name="{n}"/>' for n in names)
    chain = "".join(f'<joint name="j{k + 1}" type="{j1 if k == 0 else "revolute"}"><parent link="{(["base"] + names)[k]}"/>'
                    f'<child link="{names[k]}"/><origin {origin}/><axis xyz="{axis}"/><limit {limit}/></joint>'
                    for k in range(3))
    return f'<{root}>{base}{body}{links}{chain}{joints}</{root.split()[0]}>'


def mesh_base(scale: str) -> str:
    return f'<link name="base"><collision><geometry><mesh filename="m.stl" scale="{scale}"/></geometry></collision></link>'


def shape_base(shape: str) -> str:
    return f'<link name="base"><collision><geometry>{shape}</geometry></collision></link>'


ENTITIES = ('<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">'
            '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;">]>')
CORPUS = {  # name -> (URDF text or bytes, words the 422 must say)
    "parse_error": (toy()[:-20], "not well-formed XML: unclosed token"),
    "entities": (ENTITIES + toy(root='robot name="&c;"'), "entities are not accepted"),
    "external_entity": ('<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>' + toy(root='robot name="&x;"'),
                        "entities are not accepted"),
    "two_roots": (toy() + '<robot name="b"><link name="x"/></robot>', "junk after document element"),
    "non_utf8": (toy(root='robot name="t\xe9st"').encode("latin-1"), "not UTF-8 text (byte 14)"),
    "nan_scale": (toy(base=mesh_base("nan nan nan")), "scale='nan nan nan' is not 3 finite numbers"),
    "short_scale": (toy(base=mesh_base("1 1")), "scale='1 1' is not 3 finite numbers"),
    "word_scale": (toy(base=mesh_base("a b c")), "scale='a b c' is not 3 finite numbers"),
    "zero_scale": (toy(base=mesh_base("1 0 1")), "a scale of 0 flattens the mesh"),
    "nan_origin": (toy(origin='xyz="nan 0 0"'), "joint 'j1' <origin>: xyz='nan 0 0' is not 3 finite numbers"),
    "short_origin": (toy(origin='xyz="0 0"'), "xyz='0 0' is not 3 finite numbers"),
    "no_joint_type": (toy().replace(' type="revolute"', "", 1), "joint 'j1': the attribute 'type' is missing"),
    "unknown_joint_type": (toy(j1="spherical"), "type='spherical' is not a URDF joint type; valid: revolute"),
    "no_velocity": (toy(limit='lower="-1" upper="1" effort="1"'), "the attribute 'velocity' is missing"),
    "no_limit": (toy(limit='lower="-1" upper="1" effort="1" velocity="1"').replace(
        '<limit lower="-1" upper="1" effort="1" velocity="1"/>', "", 1), "a revolute joint needs <limit"),
    "word_limit": (toy(limit='lower="x" upper="2" effort="1" velocity="1"'), "lower='x' is not 1 finite number"),
    "inf_limit": (toy(limit='lower="-inf" upper="inf" effort="1" velocity="1"'), "lower='-inf' is not 1 finite number"),
    "inverted_limit": (toy(limit='lower="2" upper="-2" effort="1" velocity="1"'), "lower=2 is above upper=-2"),
    "negative_velocity": (toy(limit='lower="-2" upper="2" effort="1" velocity="-1"'), "velocity='-1' must be >= 0"),
    "zero_axis": (toy(axis="0 0 0"), "is not a direction (give a non-zero vector)"),
    "cycle": (toy(joints='<joint name="jc" type="fixed"><parent link="l3"/><child link="base"/></joint>'),
              "none: the joints form a cycle"),
    "detached_cycle": (toy(links='<link name="a"/><link name="b"/>',
                           joints='<joint name="ja" type="fixed"><parent link="a"/><child link="b"/></joint>'
                                  '<joint name="jb" type="fixed"><parent link="b"/><child link="a"/></joint>'),
                       "links 'a', 'b' are not below the root link 'base'"),
    "two_roots_links": (toy(links='<link name="loose"/>'), "one root link; roots found: 'base', 'loose'"),
    "two_parents": (toy(joints='<joint name="jc" type="fixed"><parent link="l1"/><child link="l3"/></joint>'),
                    "link 'l3' is the child of two joints ('j3' and 'jc')"),
    "missing_child": (toy(joints='<joint name="jc" type="fixed"><parent link="l3"/><child link="ghost"/></joint>'),
                      "child link 'ghost' is not a link of the URDF"),
    "no_parent": (toy(links='<link name="x"/>', joints='<joint name="jc" type="fixed"><child link="x"/></joint>'),
                  "joint 'jc': no <parent link="),
    "duplicate_link": (toy(links='<link name="l1"/>'), "two links are named 'l1'"),
    "duplicate_joint": (toy(links='<link name="l9"/>',
                            joints='<joint name="j1" type="fixed"><parent link="l3"/><child link="l9"/></joint>'),
                        "two joints are named 'j1'"),
    "unnamed_link": (toy(links="<link/>"), "link number 5 has no name"),
    "wrong_root": (toy(root='robt name="toy3"'), "its root element is <robt>, not <robot>"),
    "no_links": ('<robot name="empty"/>', "the URDF has no <link>"),
    "nan_box": (toy(base=shape_base('<box size="1 nan"/>')), "<box>: size='1 nan' is not 3 finite numbers"),
    "negative_box": (toy(base=shape_base('<box size="1 -1 1"/>')), "every value must be > 0"),
    "no_radius": (toy(base=shape_base("<sphere/>")), "<sphere>: the attribute 'radius' is missing"),
    "cylinder_no_length": (toy(base=shape_base('<cylinder radius="0.1"/>')), "the attribute 'length' is missing"),
    "unknown_shape": (toy(base=shape_base('<cone radius="1"/>')), "<cone>: unknown shape; valid: box"),
    "empty_geometry": (toy(base=shape_base("")), "<geometry> holds no shape"),
    "mesh_without_file": (toy(base=shape_base("<mesh/>")), "the attribute 'filename' is missing"),
    "bad_mimic": (toy(joints='<link name="l8"/><joint name="jm" type="revolute"><parent link="l3"/><child link="l8"/>'
                             '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
                             '<mimic joint="j2" multiplier="abc"/></joint>'), "<mimic>: multiplier='abc' is not 1 finite"),
    "nan_mass": (toy(base='<link name="base"><inertial><mass value="nan"/></inertial></link>'),
                 "link 'base' <mass>: value='nan' is not 1 finite number"),
    "negative_mass": (toy(base='<link name="base"><inertial><mass value="-1"/></inertial></link>'), "must be >= 0"),
    "nan_inertia": (toy(base='<link name="base"><inertial><mass value="1"/><inertia ixx="nan" ixy="0" ixz="0" '
                             'iyy="1" iyz="0" izz="1"/></inertial></link>'), "ixx='nan' is not 1 finite number"),
    "empty_file": ("", "not well-formed XML: no element found"),
    "not_xml": ("hello", "not well-formed XML: syntax error"),
}
ROBOT = {"name": "toy3", "kind": "urdf", "urdf": {"path": "arm.urdf"}, "arms": {"arm": {"base": "base", "tip": "l3"}},
         "body_links": ["base"]}


def robot_zip(urdf, **extra) -> bytes:
    return zip_of({"robot.yaml": yaml.safe_dump(ROBOT), "arm.urdf": urdf, "m.stl": STL, **extra})


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    data = tmp_path_factory.mktemp("urdf-srv")
    with api_server(data) as base:
        yield base, data


def test_the_toy_robot_uploads(server):
    base, _ = server
    r = httpx.post(f"{base}{API}/robots", files={"archive": ("ok.zip", robot_zip(toy()))}, data={"name": "toy-ok"},
                   timeout=60)
    assert r.status_code == 201, r.text
    assert r.json()["robot"]["arms"]["arm"]["dof"] == 3
    assert httpx.delete(f"{base}{API}/robots/toy-ok", timeout=30).status_code == 204


def test_every_malformed_urdf_is_a_422_that_names_the_problem(server):
    """The whole corpus through the real server: zero 500s, each answer names what is wrong, the
    server's folders are not shown, and nothing is kept."""
    base, data = server
    wrong = {}
    with httpx.Client(timeout=60) as c:
        for name, (urdf, words) in CORPUS.items():
            r = c.post(f"{base}{API}/robots", files={"archive": (f"{name}.zip", robot_zip(urdf))},
                       data={"name": name.replace("_", "-")})
            detail = r.json().get("detail", "") if r.headers.get("content-type", "").startswith("application/") else r.text
            if r.status_code != 422 or words not in detail or "arm.urdf" not in detail or str(data) in detail:
                wrong[name] = (r.status_code, detail[:300])
    assert wrong == {}
    assert not (data / "robots").exists() or [p.name for p in (data / "robots").iterdir()] == []


@pytest.mark.parametrize("srdf, words", [
    (ENTITIES + '<robot name="&c;"/>', "entities are not accepted"),
    ('<robot name="toy3"><disable_collisions link1="l1" link2="l2"/>', "not well-formed XML"),
    (b'<robot name="t\xe9"/>', "not UTF-8"),
])
def test_a_malformed_srdf_is_a_422_too(server, srdf, words):
    base, _ = server
    body = zip_of({"robot.yaml": yaml.safe_dump({**ROBOT, "urdf": {"path": "arm.urdf", "srdf": "arm.srdf"}}),
                   "arm.urdf": toy(), "arm.srdf": srdf})
    r = httpx.post(f"{base}{API}/robots", files={"archive": ("s.zip", body)}, data={"name": "toy-srdf"}, timeout=60)
    assert r.status_code == 422, r.text
    assert words in r.json()["detail"] and "arm.srdf" in r.json()["detail"]


def test_a_link_and_a_joint_of_one_name_load(server):
    """Real robots (ANYmal, SO-100, Z1) name a link like a joint; pinocchio types its frames, so
    that is no error: the arm's tip is the link."""
    base, _ = server
    robot = {**ROBOT, "arms": {"arm": {"base": "base", "tip": "j3"}}}
    body = zip_of({"robot.yaml": yaml.safe_dump(robot), "arm.urdf": toy(tip="j3")})
    r = httpx.post(f"{base}{API}/robots", files={"archive": ("same.zip", body)}, data={"name": "toy-same"}, timeout=60)
    assert r.status_code == 201, r.text
    arm = r.json()["robot"]["arms"]["arm"]
    assert arm["dof"] == 3 and arm["joints"] == ["j1", "j2", "j3"]
    assert httpx.delete(f"{base}{API}/robots/toy-same", timeout=30).status_code == 204


def test_the_check_refuses_no_urdf_that_pinocchio_builds():
    """Every URDF of the installed description packages that pinocchio builds passes the check
    (and the ones the check refuses, pinocchio cannot build either)."""
    import pinocchio as pin

    from studio.robots.urdf import package_folder

    paths = sorted(package_folder("example-robot-data").rglob("*.urdf"))
    assert len(paths) > 50
    refused = []
    for p in paths:
        try:
            read_urdf(p)
        except URDFError as e:
            refused.append(str(e))
            with pytest.raises(Exception):  # noqa: B017 - pinocchio raises a plain error
                pin.buildModelFromXML(p.read_text())
    assert len(refused) <= 2, refused
    for p in sorted(package_folder("example-robot-data").rglob("*.srdf")):
        assert parse_xml(p.read_bytes(), p.name).tag == "robot"


def test_a_billion_laughs_urdf_is_refused_before_any_expansion():
    levels = "".join(f'<!ENTITY e{k} "{f"&e{k - 1};" * 10}">' for k in range(1, 10))
    text = f'<!DOCTYPE robot [<!ENTITY e0 "lol">{levels}]><robot name="&e9;"><link name="a"/></robot>'
    with pytest.raises(URDFError, match="entities are not accepted"):
        parse_xml(text.encode(), "laughs.urdf")
