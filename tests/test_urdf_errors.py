"""Malformed URDFs: exit 2 from `elgen check`, a message naming the spec key and the URDF element, no traceback."""
from __future__ import annotations

import pytest

from conftest import write_spec
from urdf_cases import joint, link, robot, three_link, urdf_spec

from elgen import SpecError

NETWORK = "[network]\nlaplacian = [[0, 0], [-1, 1]]\n"


def _spec(tmp_path, urdf_text: str | None, agent_extra: str = "") -> str:
    if urdf_text is not None:
        (tmp_path / "robot.urdf").write_text(urdf_text)
    return write_spec(tmp_path, f'[agent]\nurdf = "robot.urdf"\n{agent_extra}\n' + NETWORK)


CLI_CASES = {
    "missing_inertia": (three_link(l2=link("l2", inertia=False)), "", "agent.urdf",
                        ["link 'l2'", "missing inertia"]),
    "loop_two_parents": (three_link(j4=joint("j4", "l3", "l1")), "", "agent.urdf",
                         ["link 'l1'", "child of two joints, 'j1' and 'j4'", "loops are not supported"]),
    "loop_cycle": (robot(link("a"), link("b"), joint("ja", "a", "b"), joint("jb", "b", "a")),
                   'base = "a"\ntip = "b"', "agent.urdf", ["joint 'jb'", "closes a loop", "link 'a'"]),
    "unknown_joint_type": (three_link(j2=joint("j2", "l1", "l2", jtype="spherical")), "", "agent.urdf",
                           ["joint 'j2'", "unknown joint type 'spherical'"]),
    "tip_not_below_base": (three_link(), 'base = "l2"\ntip = "l1"', "agent.tip",
                           ["tip link 'l1' is not below the base link 'l2'", "l1 -> base"]),
    "missing_file": (None, "", "agent.urdf", ["robot.urdf': the file does not exist"]),
    "bad_xml": (three_link().replace("</robot>", "</robt>"), "", "agent.urdf",
                ["not well-formed XML", "mismatched tag", "line"]),
}


@pytest.mark.parametrize("case", list(CLI_CASES))
def test_malformed_urdf_exit_2(tmp_path, cli, case):
    text, extra, key, needles = CLI_CASES[case]
    res = cli("check", _spec(tmp_path, text, extra))
    assert res.code == 2, res
    assert "Traceback" not in res.err and "internal error" not in res.err
    assert "spec.toml" in res.err and f"key '{key}'" in res.err, res.err
    for s in needles:
        assert s in res.err, (s, res.err)


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>
<robot name="&b;"><link name="x"/></robot>
"""


@pytest.mark.parametrize("text, agent, needles", [
    (BILLION_LAUGHS, {}, ["forbidden XML construct", "EntitiesForbidden"]),
    ('<?xml version="1.0"?><robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">'
     '<xacro:property name="l" value="1"/><link name="a"/></robot>', {}, ["xacro file", "expand it first"]),
    ('<?xml version="1.0"?><model name="r"/>', {}, ["root element is <model>, expected <robot>"]),
    (three_link(l2=link("l2") + link("l2")), {}, ["link 'l2': is defined twice"]),
    (three_link(j2=joint("j2", "l1", "nowhere")), {}, ["joint 'j2'", "<child link=\"nowhere\"/> names a link that is not defined"]),
    (three_link(j2=joint("j2", "l1", "l2", xyz="0 0")), {}, ["joint 'j2'", "expected 3 numbers, got 2"]),
    (three_link(j2=joint("j2", "l1", "l2", xyz="0 0 abc")), {}, ["joint 'j2'", "expected 3 numbers separated"]),
    (three_link(j2=joint("j2", "l1", "l2", xyz="0 0 nan")), {}, ["joint 'j2'", "finite"]),
    (three_link(j2=joint("j2", "l1", "l2", axis="0 0 0")), {}, ["joint 'j2'", "not a direction"]),
    (three_link(j2=joint("j2", "l1", "l1")), {}, ["joint 'j2'", "parent and child are the same link"]),
    (three_link(l2=link("l2", mass=-1)), {}, ["link 'l2'", "negative mass"]),
    (three_link(l2=link("l2").replace('iyy="0.01"', 'iyy="-0.5"')), {}, ["link 'l2'", "not positive semidefinite"]),
    (three_link(l2=link("l2").replace('<mass value="1.0"/>', "")), {}, ["link 'l2'", "no <mass"]),
    (three_link(l2=link("l2").replace(' izz="0.01"', "")), {}, ["link 'l2'", "izz"]),
    (three_link(j2=joint("j2", "l1", "l2", jtype="floating")), {}, ["joint 'j2'", "type 'floating'", "not supported"]),
    (three_link(j2=joint("j2", "l1", "l2").replace("</joint>", '<mimic joint="j1"/></joint>')), {},
     ["joint 'j2'", "mimics joint 'j1'"]),
    (three_link(j1=joint("j1", "base", "l1", jtype="fixed"), j2=joint("j2", "l1", "l2", jtype="fixed"),
                j3=joint("j3", "l2", "l3", jtype="fixed")), {"tip": "l3"}, ["only fixed joints"]),
    (three_link(), {"base": "l1", "tip": "l1"}, ["same link 'l1'"]),
    (robot(link("a"), link("b")), {}, ["several roots"]),
    (robot(link("a")), {}, ["no revolute, continuous or prismatic joint below the base link 'a'"]),
])
def test_malformed_urdf_messages(tmp_path, text, agent, needles):
    (tmp_path / "r.urdf").write_text(text)
    with pytest.raises(SpecError) as err:
        urdf_spec(tmp_path / "r.urdf", **agent)
    for s in needles:
        assert s in str(err.value), (s, str(err.value))


def test_directory_instead_of_file(tmp_path):
    (tmp_path / "r.urdf").mkdir()
    with pytest.raises(SpecError, match="is not a file"):
        urdf_spec(tmp_path / "r.urdf")
