"""URDF agents in spec files: the three ways to write them, path resolution, keys, ranges, defaults."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import AGENTS, PAPER, ROOT, write_spec
from urdf_cases import joint, link, robot, three_link, urdf_spec

from elgen import SpecError, load_spec
from elgen.spec.schema import AgentSpec
from elgen.spec.urdf_agent import UrdfAgentSpec

NETWORK = "[network]\nlaplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]\n"
PLANAR = AGENTS / "two_link_planar.urdf"


def _copy_planar(folder: Path, name: str = "arm.urdf") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    return Path(shutil.copy(PLANAR, folder / name))


def test_inline_table_resolves_against_the_spec_folder(tmp_path):
    _copy_planar(tmp_path / "robots")
    path = write_spec(tmp_path, 'agent = { urdf = "robots/arm.urdf", base = "base", tip = "link2", gravity = 9.8 }\n'
                      + NETWORK)
    spec = load_spec(path)
    assert isinstance(spec.agent_spec, UrdfAgentSpec)
    assert spec.agent_spec.urdf.resolve() == (tmp_path / "robots" / "arm.urdf").resolve()
    assert spec.dof == 2 and spec.agent_spec.parameter_table.shape == (2, 20)
    assert spec.agent.M([0.0, 0.0])[0, 0] == pytest.approx(3 * 1.5**2 + 2 + 2 * 2 * 1.5)


def test_agent_table(tmp_path):
    _copy_planar(tmp_path)
    path = write_spec(tmp_path, '[agent]\nurdf = "arm.urdf"\ngravity = 0\nname = "planar"\n'
                      'description = "mine"\n' + NETWORK)
    spec = load_spec(path)
    assert spec.agent.name == "planar" and spec.agent.description == "mine"
    assert not spec.agent.has_gravity


def test_included_agent_file_resolves_against_its_own_folder(tmp_path):
    _copy_planar(tmp_path / "agents" / "urdf")
    (tmp_path / "agents" / "planar.toml").write_text('urdf = "urdf/arm.urdf"\ngravity = 9.8\n')
    spec = load_spec(write_spec(tmp_path, 'agent = "agents/planar.toml"\n' + NETWORK))
    assert spec.agent_spec.urdf.resolve() == (tmp_path / "agents" / "urdf" / "arm.urdf").resolve()
    assert spec.agent_spec.gravity == 9.8


def test_key_overridden_in_the_spec_resolves_against_the_spec_folder(tmp_path):
    """[agent] file = ... with urdf = ... next to it: that path was written in the spec, so it is relative
    to the spec's folder, not to the agent file's."""
    (tmp_path / "agents").mkdir()
    (tmp_path / "agents" / "arm.toml").write_text('urdf = "missing.urdf"\ngravity = 9.8\n')
    _copy_planar(tmp_path / "mine")
    text = '[agent]\nfile = "agents/arm.toml"\nurdf = "mine/arm.urdf"\ngravity = 0.0\n' + NETWORK
    spec = load_spec(write_spec(tmp_path, text))
    assert spec.agent_spec.urdf.resolve() == (tmp_path / "mine" / "arm.urdf").resolve()
    assert spec.agent_spec.gravity == 0.0


def test_command_line_override_resolves_against_the_working_directory(tmp_path, monkeypatch):
    _copy_planar(tmp_path / "cwd")
    path = write_spec(tmp_path, f'agent = {{ urdf = "{PLANAR}" }}\n' + NETWORK)
    monkeypatch.chdir(tmp_path / "cwd")
    spec = load_spec(path, ["agent.urdf=arm.urdf", "agent.gravity=0"])
    assert spec.agent_spec.urdf.resolve() == (tmp_path / "cwd" / "arm.urdf").resolve()
    assert not spec.agent.has_gravity


def test_range_and_bounds_as_for_expression_agents(tmp_path):
    text = (f'[agent]\nurdf = "{PLANAR}"\n[agent.range]\nq = [[-1, 1], [-2, 2]]\ndq = [[-3, 3], [-4, 4]]\n'
            "[agent.bounds]\nk_M = 30.0\n" + NETWORK)
    spec = load_spec(write_spec(tmp_path, text))
    m = spec.agent
    np.testing.assert_array_equal(m.range_q, [[-1, 1], [-2, 2]])
    np.testing.assert_array_equal(m.range_dq, [[-3, 3], [-4, 4]])
    assert m.bounds_declared == {"k_M": 30.0} and not m.range_default
    bad = text.replace("q = [[-1, 1]", "q = [[1, -1]")
    with pytest.raises(SpecError, match=r"agent\.range\.q.*lower bound"):
        load_spec(write_spec(tmp_path, bad))


def test_default_range_from_joint_limits(tmp_path):
    """Limits narrower than a turn are the range; a full turn or more, and continuous joints, are [-pi, pi]."""
    text = robot('<link name="b"/>', link("a1"), link("a2"), link("a3"),
                 joint("narrow", "b", "a1", axis="0 0 1").replace('lower="-3" upper="3"', 'lower="-0.5" upper="1.2"'),
                 joint("wide", "a1", "a2").replace('lower="-3" upper="3"', 'lower="-7" upper="7"'),
                 joint("slide", "a2", "a3", jtype="prismatic", axis="1 0 0"))
    (tmp_path / "r.urdf").write_text(text)
    m = urdf_spec(tmp_path / "r.urdf").agent
    np.testing.assert_allclose(m.range_q, [[-0.5, 1.2], [-np.pi, np.pi], [-3, 3]])
    np.testing.assert_allclose(m.range_dq, [[-2, 2]] * 3)
    assert not m.range_default and "joint limits" in m.description
    assert m.coordinates == ("narrow", "wide", "slide")


def test_ur5e_range_and_names():
    m = urdf_spec(AGENTS / "ur5e.urdf").agent
    assert m.coordinates == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                             "wrist_2_joint", "wrist_3_joint")
    np.testing.assert_allclose(m.range_q, [[-np.pi, np.pi]] * 6)
    np.testing.assert_allclose(m.range_dq, [[-np.pi, np.pi]] * 6)
    assert m.param_names[:10] == ("m1", "mx1", "my1", "mz1", "Ixx1", "Ixy1", "Iyy1", "Ixz1", "Iyz1", "Izz1")
    assert m.param_values[0] == pytest.approx(3.761) and m.param_values[50] == pytest.approx(0.365)


def test_default_base_and_tip(tmp_path):
    """base defaults to the root, tip to the end of the only chain of moving joints (fixed joints after it
    are merged, not followed)."""
    (tmp_path / "r.urdf").write_text(three_link(tool_link='<link name="tool"/>',
                                                tool_joint=joint("tool_joint", "l3", "tool", jtype="fixed")))
    chain = urdf_spec(tmp_path / "r.urdf").agent_spec.chain
    assert (chain.base, chain.tip, chain.joints) == ("base", "l3", ("j1", "j2", "j3"))
    (tmp_path / "b.urdf").write_text(three_link(l4=link("l4"), j4=joint("j4", "l1", "l4")))
    with pytest.raises(SpecError, match=r"branches into moving joints 'j2', 'j4': give 'tip'"):
        urdf_spec(tmp_path / "b.urdf")
    assert urdf_spec(tmp_path / "b.urdf", tip="l4").agent_spec.chain.joints == ("j1", "j4")


def test_sub_chain_between_inner_links(tmp_path):
    """base and tip need not be root and leaf: links above the base are ground, the rest beyond the tip
    is carried rigidly."""
    (tmp_path / "r.urdf").write_text(three_link())
    full = urdf_spec(tmp_path / "r.urdf").agent
    sub = urdf_spec(tmp_path / "r.urdf", base="l1", tip="l2").agent_spec
    assert sub.chain.joints == ("j2",) and sub.chain.bodies[0].links == ("l2", "l3")
    assert sub.chain.bodies[0].locked == ("j3",)
    assert "locked at 0: j3" in sub.description
    assert full.dof == 3


def test_armature_adds_to_the_diagonal_of_M():
    plain = urdf_spec(PLANAR).agent
    arm = urdf_spec(PLANAR, armature=[0.5, 0.25]).agent
    assert arm.param_names[-2:] == ("armature1", "armature2") and arm.n_params == plain.n_params + 2
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, dq = rng.uniform(-3, 3, 2), rng.standard_normal(2)
        np.testing.assert_allclose(arm.M(q) - plain.M(q), np.diag([0.5, 0.25]), atol=1e-13)
        np.testing.assert_allclose(arm.C(q, dq), plain.C(q, dq), atol=1e-13)
    assert urdf_spec(PLANAR, armature=0.3).agent_spec.armature.tolist() == [0.3, 0.3]


def test_non_identifier_joint_names_give_q1_qp(tmp_path):
    (tmp_path / "r.urdf").write_text(robot('<link name="b"/>', link("a"), link("c"),
                                           joint("joint-1", "b", "a"), joint("joint 2", "a", "c")))
    assert urdf_spec(tmp_path / "r.urdf").agent.coordinates == ("q1", "q2")


@pytest.mark.parametrize("agent, key, message", [
    ({"gravity": -9.81}, "agent.gravity", "non-negative"),
    ({"gravity": "down"}, "agent.gravity", "expected a number"),
    ({"tip": 3}, "agent.tip", "expected a string"),
    ({"coordinates": ["a", "b"]}, "agent.coordinates", "unknown key"),
    ({"urdf": ""}, "agent.urdf", "path of a URDF file"),
    ({"armature": -0.1}, "agent.armature", "non-negative"),
    ({"armature": [0.1]}, "agent.armature", "expected a list of 2 numbers"),
    ({"base": "nowhere"}, "agent.base", "base link 'nowhere' is not defined"),
    ({"tip": "nowhere"}, "agent.tip", "tip link 'nowhere' is not defined"),
])
def test_bad_agent_keys(tmp_path, agent, key, message):
    data = {"urdf": str(PLANAR), **agent}
    with pytest.raises(SpecError) as err:
        urdf_spec(data.pop("urdf"), **data)
    assert err.value.key == key and message in str(err.value)


def test_expression_agents_are_untouched():
    spec = load_spec(PAPER / "sim2_directed.toml")
    assert isinstance(spec.agent_spec, AgentSpec) and spec.agent.theta_source == "declared"
    assert spec.agent.n_theta == 5


def test_example_spec_is_complete():
    spec = load_spec(ROOT / "specs" / "examples" / "ur5e_constant_gain.toml")
    assert isinstance(spec.agent_spec, UrdfAgentSpec)
    spec.require("controller", "trigger", "initial", "simulation")
    assert spec.controller.kind == "constant_gain" and spec.trigger.kind == "mixed"
    assert spec.initial.q.shape == spec.initial.dq.shape == (5, 6) and spec.initial.leader.shape == (6,)
    assert spec.agent_spec.gravity == 0.0 and not spec.agent.has_gravity
    assert spec.agent_spec.armature.tolist() == [0.1] * 6
    np.testing.assert_array_equal(spec.network.L, load_spec(PAPER / "sim2_directed.toml").network.L)


def test_example_spec_passes_check(cli):
    res = cli("check", ROOT / "specs" / "examples" / "ur5e_constant_gain.toml", "--starts", "2", "--samples", "300")
    assert res.code == 0, res
    assert "all checks passed" in res.out and "(38 parameters, derived)" in res.out   # 34 + 4 armatures
