"""`amca.model` against `amca model --json`, exactly."""

import json
import subprocess

import numpy as np
import pytest

import amca

STATES = [
    ([0.5, 1.3], [0.0, 0.0], None, None),
    ([0.3, -0.2], [0.1, -2.5], [1.0, 2.0], [-0.5, 3.0]),
    ([-2.9, 3.1], [7.0, 0.25], None, [1e-3, 0.0]),
]


def cli_model(cli, q, qd, v, a, scenario=None):
    fmt = lambda x: f"{x[0]!r},{x[1]!r}"
    args = [str(cli), "model", "--json", "--q", fmt(q), "--qd", fmt(qd)]
    if v is not None:
        args += ["--v", fmt(v)]
    if a is not None:
        args += ["--a", fmt(a)]
    if scenario is not None:
        args += ["--scenario", str(scenario)]
    out = subprocess.run(args, capture_output=True, text=True, check=True, timeout=60)
    return json.loads(out.stdout)


@pytest.mark.parametrize("q,qd,v,a", STATES)
def test_model_equals_the_cli_json(cli, q, qd, v, a):
    expected = cli_model(cli, q, qd, v, a)
    got = amca.model(q, qd, v, a)
    assert sorted(got) == sorted(expected)
    for key, value in expected.items():
        want = np.array(value, dtype=np.float64)
        assert got[key].shape == want.shape, key
        assert np.array_equal(got[key], want), key  # exact: JSON floats round-trip


def test_model_of_a_scenario_with_a_payload(cli, tmp_path):
    path = tmp_path / "payload.toml"
    path.write_text("[robot]\npayload = 0.7\n")
    expected = cli_model(cli, [0.4, 0.9], [0.2, -0.1], None, None, scenario=path)
    got = amca.model(np.array([0.4, 0.9]), (0.2, -0.1), scenario=path)
    for key, value in expected.items():
        assert np.array_equal(got[key], np.array(value)), key
    assert not np.array_equal(got["theta"], amca.model([0.4, 0.9], [0.2, -0.1])["theta"])


def test_the_regressor_identity_holds():
    m = amca.model([0.3, -0.2], [0.1, -2.5], v=[1.0, 2.0], a=[-0.5, 3.0])
    rhs = m["H"] @ m["a"] + m["C"] @ m["v"] + m["D"] @ m["v"] + m["g"]
    np.testing.assert_allclose(m["Y"] @ m["theta"], rhs, rtol=0, atol=1e-12)
    # numpy may sum in another order: equal to a few ulp.
    np.testing.assert_allclose(m["Y_theta"], m["Y"] @ m["theta"], rtol=1e-14, atol=0)
    assert m["H"].shape == (2, 2) and m["Y"].shape == (2, 8) and m["theta"].shape == (8,)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(q=[1.0], qd=[0, 0]), "q"),
        (dict(q=[1.0, 2.0], qd=[0, float("nan")]), "qd"),
        (dict(q=[1.0, 2.0], qd=[0, 0], v="ab"), "v"),
        (dict(q=[1.0, 2.0], qd=[0, 0], a=[1, 2, 3]), "a"),
    ],
)
def test_bad_states_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=f"^{name}: "):
        amca.model(**kwargs)
