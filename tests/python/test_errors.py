"""Bad input raises amca.ScenarioError naming each invalid TOML path, as the CLI does."""

import subprocess

import pytest

import amca


def test_every_invalid_path_is_named(cli, tmp_path):
    bad = {"gains": {"k_p": [-1.0, 2.0], "gamma": -3.0}, "rates": {"control_period": 0.0}}
    with pytest.raises(amca.ScenarioError) as info:
        amca.run(bad)
    e = info.value
    assert isinstance(e, ValueError)
    msg = str(e)
    for path in ("gains.k_p[0]", "gains.gamma", "rates.control_period"):
        assert path in msg
    assert {p for p, _ in e.issues} >= {"gains.k_p[0]", "gains.gamma", "rates.control_period"}
    # The CLI says the same.
    path = tmp_path / "bad.toml"
    path.write_text("[gains]\nk_p = [-1.0, 2.0]\ngamma = -3.0\n[rates]\ncontrol_period = 0.0\n")
    proc = subprocess.run([str(cli), "check", str(path)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    with pytest.raises(amca.ScenarioError) as from_file:
        amca.run(path)
    assert str(from_file.value) in proc.stderr


def test_unknown_keys_and_bad_overrides_are_named():
    with pytest.raises(amca.ScenarioError, match="unknown field `foo`"):
        amca.run("[gains]\nfoo = 1\n")
    with pytest.raises(amca.ScenarioError, match=r"gains\.k_p\[5\]"):
        amca.run(None, {"gains.k_p[5]": 3})
    with pytest.raises(amca.ScenarioError, match="nothere.toml"):
        amca.run("nothere.toml")
    with pytest.raises(amca.ScenarioError, match=r"task\.q0\[0\]"):
        amca.check({"task": {"q0": [object(), 1.0]}})
    with pytest.raises(TypeError):
        amca.run(3.5)


def test_check_resolves_every_default():
    resolved = amca.check(None, {"gains.k_p[0]": 8})
    assert resolved["gains"]["k_p"] == [8.0, 7.0]
    assert resolved["rates"]["control_period"] == 0.001
    assert amca.check(resolved) == resolved


def test_messages_speak_of_python_inputs_and_the_version_is_there(tmp_path):
    """Issue #24: no `--set` in a Python error, a directory named as one, a version."""
    with pytest.raises(amca.ScenarioError) as info:
        amca.run(None, {"gains.k_p[5]": 3})
    assert "--set" not in str(info.value)
    assert "override" in str(info.value)
    with pytest.raises(amca.ScenarioError) as info:
        amca.run(tmp_path)
    assert "directory" in str(info.value), str(info.value)
    assert "TOML parse error" not in str(info.value)
    assert isinstance(amca.__version__, str) and amca.__version__.count(".") == 2
    # Run.summary names each θ̂ entry, as summary.json does.
    params = amca.run(None, {"task.duration": 0.01}).summary["parameters"]
    assert [p["column"] for p in params][:2] == ["theta1", "theta2"]
    assert params[4]["name"] == "θ5" and params[4]["unit"] == "N·m"


def test_a_bad_dict_scenario_is_named_by_path_not_by_a_line_of_generated_text():
    """Issue #24: a dict is no text; each problem is named by its path, all at once."""
    with pytest.raises(amca.ScenarioError) as info:
        amca.check({"gains": {"kp": [1.0, 1.0]}, "task": {"q0": "x", "qzero": 1}})
    m = str(info.value)
    assert "3 problems" in m, m
    assert "gains.kp: unknown field `kp`, did you mean `k_p`?" in m, m
    assert "task.qzero: unknown field" in m and "task.q0: invalid type" in m, m
    assert "line 1" not in m and "TOML parse error" not in m, m
