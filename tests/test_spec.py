"""Spec loading: includes, overrides, and a specific error (file, key, expectation; exit 2) for bad input."""
from __future__ import annotations

import textwrap

import numpy as np
import pytest

import elgen
from elgen.cli import main
from elgen.errors import SpecError

from conftest import AGENTS, PAPER, run_cli

TWO_LINK = f'"{AGENTS / "two_link.toml"}"'

BASE = textwrap.dedent(f"""
    name = "t"
    [agent]
    file = {TWO_LINK}
    parameters = {{ g0 = 0.0 }}

    [network]
    laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]

    [controller]
    kind = "constant_gain"
    mu = 4.0

    [trigger]
    kind = "mixed"
    beta1 = 0.6
    beta2 = 0.6
    omega = {{ scale = 1.8, rate = 0.2 }}

    [initial]
    leader = [0.5, 1.0]
    q  = [[0.6, 0.5], [0.4, 0.7]]
    dq = [[0.8, 0.2], [-0.2, 0.3]]
    """)


def write(tmp_path, text, name="spec.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def load_error(tmp_path, text) -> SpecError:
    path = write(tmp_path, text)
    with pytest.raises(SpecError) as info:
        spec = elgen.load_spec(path)
        spec.agent  # the model is built lazily; its errors are spec errors too
    return info.value


def check_exit(tmp_path, text, capsys) -> str:
    path = write(tmp_path, text)
    code = main(["check", str(path)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    return err


def test_valid_spec_loads(tmp_path):
    spec = elgen.load_spec(write(tmp_path, BASE))
    assert spec.n == 2 and spec.dof == 2
    assert spec.controller.mu == 4.0
    np.testing.assert_allclose(spec.trigger.beta1, [0.6, 0.6])
    assert spec.agent.param_values[spec.agent.param_names.index("g0")] == 0.0   # include + override merge
    assert spec.agent.param_values[spec.agent.param_names.index("m2")] == 2.0


def test_constant_expressions_in_numbers():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    np.testing.assert_allclose(spec.initial.leader, [np.pi / 6, np.pi / 3])
    np.testing.assert_allclose(spec.initial.q[0], [np.pi / 5, np.pi / 6])


def test_overrides(tmp_path):
    path = write(tmp_path, BASE)
    spec = elgen.load_spec(path, ["trigger.beta1=0.3", "controller.mu=10", "trigger.kind=state",
                                  "agent.parameters.m2=[2.0, 3.0]"])
    assert spec.controller.mu == 10.0 and spec.trigger.kind == "state"
    np.testing.assert_allclose(spec.trigger.beta1, [0.3, 0.3])
    np.testing.assert_allclose(spec.agent.param_table[:, spec.agent.param_names.index("m2")], [2.0, 3.0])
    again = spec.with_overrides({"controller.mu": 7.0})
    assert again.controller.mu == 7.0 and spec.controller.mu == 10.0


def test_override_errors_name_the_command_line(tmp_path):
    path = write(tmp_path, BASE)
    with pytest.raises(SpecError) as info:
        elgen.load_spec(path, ["controller.mu=-1"])
    assert info.value.key == "controller.mu" and "command line" in info.value.file
    with pytest.raises(SpecError, match="KEY=VALUE"):
        elgen.load_spec(path, ["controller.mu"])
    with pytest.raises(SpecError, match="not a table"):
        elgen.load_spec(path, ["controller.mu.x=1"])


def test_per_follower_values(tmp_path):
    spec = elgen.load_spec(write(tmp_path, BASE.replace("beta1 = 0.6", "beta1 = [0.1, 0.2]")))
    np.testing.assert_allclose(spec.trigger.beta1, [0.1, 0.2])


BAD = [
    # (description, old, new, expected key, message fragment)
    ("unknown key", "mu = 4.0", "mu = 4.0\nmuu = 3", "controller.muu", "did you mean 'mu'"),
    ("unknown top-level table", "[initial]", "[inital]\nx=1\n[initial]", "inital", "unknown key"),
    ("unknown trigger kind", 'kind = "mixed"', 'kind = "mixd"', "trigger.kind", "did you mean 'mixed'"),
    ("negative gain", "mu = 4.0", "mu = -4.0", "controller.mu", "positive"),
    ("NaN", "mu = 4.0", "mu = nan", "controller.mu", "finite"),
    ("infinite", "beta2 = 0.6", "beta2 = inf", "trigger.beta2", "finite"),
    ("bool for number", "mu = 4.0", "mu = true", "controller.mu", "boolean"),
    ("per-follower length", "beta1 = 0.6", "beta1 = [0.1, 0.2, 0.3]", "trigger.beta1", "list of 2"),
    ("initial shape", "q  = [[0.6, 0.5], [0.4, 0.7]]", "q  = [[0.6, 0.5]]", "initial.q", "expected 2 rows"),
    ("ragged rows", "q  = [[0.6, 0.5], [0.4, 0.7]]", "q  = [[0.6, 0.5], [0.4]]", "initial.q[1]", "2 entries"),
    ("leader length", "leader = [0.5, 1.0]", "leader = [0.5]", "initial.leader", "list of 2"),
    ("string expression in number", "mu = 4.0", 'mu = "2*pi + x"', "controller.mu", "unknown name 'x'"),
    ("laplacian not square", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "laplacian = [[0, 0, 0], [-1, 2, -1]]", "network.laplacian", "square"),
    ("negative weight", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "laplacian = [[0, 0, 0], [-1, 0, 1], [0, -1, 1]]", "network.laplacian", "negative"),
    ("row sum", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "laplacian = [[0, 0, 0], [-1, 2.5, -1], [0, -1, 1]]", "network.laplacian", "sums to"),
    ("edge into leader", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "laplacian = [[1, -1, 0], [-1, 2, -1], [0, -1, 1]]", "network.laplacian", "leader"),
    ("no spanning tree", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "laplacian = [[0, 0, 0], [-1, 1, 0], [0, 0, 0]]", "network.laplacian", "spanning tree"),
    ("NaN in laplacian", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "laplacian = [[0, 0, 0], [-1, 2, -1], [0, nan, 1]]", "network.laplacian[2][1]", "finite"),
    ("edges into leader", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "edges = [[1, 0, 1], [0, 2, 1], [2, 1, 1]]", "network.edges", "incoming to the leader"),
    ("edges negative", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "edges = [[1, 0, 1], [2, 1, -1]]", "network.edges", "negative weight"),
    ("edges no tree", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "edges = [[1, 0, 1], [3, 2, 1], [2, 3, 1]]", "network.edges", "spanning tree"),
    ("both graph forms", "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]",
     "laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]\nedges = [[1, 0, 1]]", "network", "exactly one"),
    ("asymmetric followers for variable_gain",
     'kind = "constant_gain"\nmu = 4.0', 'kind = "variable_gain"\nalpha = 1.0', "network", "a_12 = 0 but a_21 = 1"),
    ("missing included file", TWO_LINK, '"no_such_agent.toml"', "agent.file", "does not exist"),
    ("missing section", "[network]\nlaplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]", "", "network",
     "required"),
    ("adaptive trigger needs gamma", 'kind = "constant_gain"\nmu = 4.0',
     'kind = "adaptive"\nalpha = 1.0\nK = 1.0', "trigger.gamma", "required"),
    ("K not positive definite", 'kind = "constant_gain"\nmu = 4.0',
     'kind = "adaptive"\nalpha = 1.0\nK = [[1.0, 2.0], [2.0, 1.0]]', "controller.K", "positive definite"),
]


@pytest.mark.parametrize("desc, old, new, key, fragment", BAD, ids=[b[0] for b in BAD])
def test_bad_input_names_the_key(tmp_path, desc, old, new, key, fragment):
    assert old in BASE
    text = BASE.replace(old, new, 1)
    if desc == "asymmetric followers for variable_gain":
        text = text.replace("beta1 = 0.6\nbeta2 = 0.6", "beta = 1.0").replace(
            "[[0, 0, 0], [-1, 2, -1], [0, -1, 1]]", "[[0, 0, 0], [-1, 1, 0], [0, -1, 1]]")
    err = load_error(tmp_path, text)
    assert err.key is not None and err.key.startswith(key), (err.key, str(err))
    assert fragment in str(err), str(err)
    assert err.file


AGENT_BAD = [
    ("non-square M", 'inertia = [["1", "0"], ["0"]]', "agent.inertia", "2 x 2"),
    ("wrong M size", 'inertia = [["1"]]', "agent.inertia", "2 x 2"),
    ("asymmetric M", 'inertia = [["2", "cos(q1)"], ["0", "1"]]', "agent.inertia", "symmetric"),
    ("call in expression", 'inertia = [["__import__(\'os\').system(\'true\')", "0"], ["0", "1"]]',
     "agent.inertia[0][0]", "not an allowed function"),
    ("attribute access", 'inertia = [["m.real", "0"], ["0", "1"]]', "agent.inertia[0][0]", "unexpected character"),
    ("lambda", 'inertia = [["lambda: 1", "0"], ["0", "1"]]', "agent.inertia[0][0]", "unexpected character ':'"),
    ("velocity in M", 'inertia = [["dq1", "0"], ["0", "1"]]', "agent.inertia[0][0]", "unknown name 'dq1'"),
    ("both M forms", 'inertia = [["1", "0"], ["0", "1"]]\nkinetic = "dq1^2"', "agent", "exactly one"),
    ("kinetic not quadratic", 'kinetic = "dq1^2/2 + dq2^2/2 + dq1"', "agent.kinetic", "quadratic"),
    ("bad coordinate name", 'coordinates = ["q1", "sin"]\ninertia = [["1", "0"], ["0", "1"]]',
     "agent.coordinates[1]", "reserved"),
    ("gravity length", 'inertia = [["1", "0"], ["0", "1"]]\ngravity = ["0"]', "agent.gravity", "2 expressions"),
    ("theta not reconstructable", 'inertia = [["m*cos(q2) + 3", "0"], ["0", "m"]]\ntheta = { t1 = "m" }',
     "agent.theta", "not captured"),
    ("not linear in parameters", 'inertia = [["cos(q2 + m) + 3", "0"], ["0", "1"]]', "agent.inertia",
     "not linear in the parameters"),
    ("range inverted", 'inertia = [["1", "0"], ["0", "1"]]\n[agent.range]\nq = [[1, 0], [0, 1]]', "agent.range.q",
     "lower bound"),
]


@pytest.mark.parametrize("desc, body, key, fragment", AGENT_BAD, ids=[a[0] for a in AGENT_BAD])
def test_bad_agent_names_the_key(tmp_path, desc, body, key, fragment):
    coords = "" if "coordinates" in body else 'coordinates = ["q1", "q2"]\n'
    text = (f'[agent]\n{coords}parameters = {{ m = 1.0 }}\n{body}\n'
            '[network]\nedges = [[1, 0, 1]]\n')
    err = load_error(tmp_path, text)
    assert err.key is not None and err.key.startswith(key), (err.key, str(err))
    assert fragment in str(err), str(err)


def test_errors_in_included_file_name_that_file(tmp_path):
    (tmp_path / "agent.toml").write_text('coordinates = ["q"]\ninertia = [["1 +"]]\n')
    err = load_error(tmp_path, 'agent = "agent.toml"\n[network]\nedges = [[1, 0, 1]]\n')
    assert err.file.endswith("agent.toml") and err.key == "agent.inertia[0][0]"


def test_toml_syntax_error(tmp_path):
    err = load_error(tmp_path, "[network\n")
    assert "invalid TOML" in str(err) and err.file.endswith("spec.toml")


def test_cli_bad_input_exit_2_no_traceback(tmp_path, capsys):
    err = check_exit(tmp_path, BASE.replace("mu = 4.0", "mu = nan"), capsys)
    assert "controller.mu" in err and "spec.toml" in err
    err = check_exit(tmp_path, BASE.replace(TWO_LINK, '"missing.toml"'), capsys)
    assert "does not exist" in err
    assert main(["check", str(tmp_path / "nope.toml")]) == 2


def test_cli_subprocess_exit_code(tmp_path):
    path = write(tmp_path, BASE.replace("[[0, 0, 0], [-1, 2, -1], [0, -1, 1]]", "[[0, 0, 0], [-1, 1, 0], [0, 0, 0]]"))
    res = run_cli("check", path)
    assert res.code == 2, res
    assert "network.laplacian" in res.err and "spanning tree" in res.err and "Traceback" not in res.err
