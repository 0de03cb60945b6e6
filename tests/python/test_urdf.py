"""URDF import (`amca scenario --from-urdf`, `amca.from_urdf`; docs/urdf.md) against
Pinocchio (PyPI `pin`) loading the same URDF, for two real arms of PyPI
`example-robot-data`: the double pendulum and the SO-101's shoulder_lift-elbow_flex chain
(centres of mass off the link axes, the rest of the arm locked), and chains of the UR5 and
the Panda with the rest locked.

Pinocchio's H (crba), C (computeCoriolisMatrix), g (computeGeneralizedGravity) and joint
damping of the reduced model, at random q, equal ours through the mapping
q = q_sign * q_urdf + q_offset (H_urdf = S H S, C_urdf = S C S, g_urdf = S g, S =
diag(q_sign)) to 1e-9 relative, and the tip's position in the plane (Pinocchio's frame
placement) is f_R(q) = l1 (cos q1, sin q1) + l2 (cos(q1+q2), sin(q1+q2)) to 1e-12 m."""

import importlib.metadata
import json
import pathlib
import subprocess

import numpy as np
import pinocchio as pin
import pytest

import amca

# Joints that mimic a locked one sit at multiplier × its value + offset in the import;
# Pinocchio, loading without mimic, is given that value by hand.
MIMICS = {"panda_finger_joint2": ("panda_finger_joint1", 1.0, 0.0)}

ARMS = [
    # (file, J1, J2, tip, locks)
    ("double_pendulum_description/urdf/double_pendulum.urdf", "joint1", "joint2", None, {}),
    ("so_arm_description/urdf/so101.urdf", "shoulder_lift", "elbow_flex", "gripper_frame_link", {}),
    (
        "so_arm_description/urdf/so101.urdf",
        "shoulder_lift",
        "elbow_flex",
        "gripper_frame_link",
        {"wrist_flex": 0.4, "shoulder_pan": -0.7, "gripper": 0.2},
    ),
    # Two more real arms, the rest locked (a prismatic finger among the locks).
    ("ur_description/urdf/ur5_robot.urdf", "shoulder_lift_joint", "elbow_joint", "tool0", {}),
    (
        "panda_description/urdf/panda.urdf",
        "panda_joint2",
        "panda_joint4",
        "panda_hand_tcp",
        {"panda_joint1": 0.8, "panda_joint5": 0.4, "panda_joint6": 1.2, "panda_finger_joint1": 0.02},
    ),
]


def robots() -> pathlib.Path:
    """The robots folder that PyPI's example-robot-data installs."""
    dist = importlib.metadata.distribution("example-robot-data")
    path = pathlib.Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    assert path.is_dir(), path
    return path


def pinocchio_reduced(urdf: pathlib.Path, joints, locks):
    """The URDF in Pinocchio with every joint but `joints` locked at `locks` (else 0)."""
    full = pin.buildModelFromUrdf(str(urdf))
    q_ref = pin.neutral(full)
    values = dict(locks)
    for name, (driver, mult, off) in MIMICS.items():
        if full.existJointName(name):
            values[name] = mult * locks.get(driver, 0.0) + off
    for name, value in values.items():
        j = full.joints[full.getJointId(name)]
        q_ref[j.idx_q] = value
    locked = [full.getJointId(n) for n in full.names[1:] if n not in joints]
    reduced = pin.buildReducedModel(full, locked, q_ref)
    idx = [reduced.joints[reduced.getJointId(n)].idx_v for n in joints]
    return reduced, idx


def in_plane(model, data, joints, tip, gravity=(0.0, 0.0, -9.81)):
    """The tip's position from J1's axis in the model's frame (x horizontal, y against
    gravity, z along J1's axis), from Pinocchio's placements (forwardKinematics done)."""
    j1 = model.getJointId(joints[0])
    placement = data.oMi[j1]
    axis = placement.rotation @ np.asarray(data.joints[j1].S).reshape(6)[3:6]
    n = axis / np.linalg.norm(axis)
    g = np.asarray(gravity)
    up = -(g - n * (g @ n))
    y = up / np.linalg.norm(up)
    x = np.cross(y, n)
    frame = model.getFrameId(tip)
    pin.updateFramePlacements(model, data)
    r = data.oMf[frame].translation - placement.translation
    return np.array([r @ x, r @ y])


@pytest.mark.parametrize("file,j1,j2,tip,locks", ARMS)
def test_h_c_g_equal_pinocchio(file, j1, j2, tip, locks):
    urdf = robots() / file
    got = amca.from_urdf(urdf, (j1, j2), tip=tip, lock=locks)
    model, idx = pinocchio_reduced(urdf, (j1, j2), locks)
    assert model.nq == 2 and model.nv == 2
    data = model.createData()
    sign = np.array(got["q_sign"])
    offset = np.array(got["q_offset"])
    S = np.diag(sign)
    rng = np.random.default_rng(7)
    for _ in range(25):
        q_urdf = rng.uniform(-np.pi, np.pi, 2)
        qd_urdf = rng.uniform(-2.0, 2.0, 2)
        q_pin = np.zeros(model.nq)
        v_pin = np.zeros(model.nv)
        q_pin[idx] = q_urdf
        v_pin[idx] = qd_urdf
        H = pin.crba(model, data, q_pin)
        H = np.triu(H) + np.triu(H, 1).T
        C = pin.computeCoriolisMatrix(model, data, q_pin, v_pin)
        g = pin.computeGeneralizedGravity(model, data, q_pin)
        H, C, g = H[np.ix_(idx, idx)], C[np.ix_(idx, idx)], g[idx]
        q = sign * q_urdf + offset
        ours = amca.model(q, sign * qd_urdf, scenario=got["scenario"])
        # The kinematics too: where Pinocchio puts the tip (in the plane, from J1's axis) is
        # f_R(q) = l1 (cos q1, sin q1) + l2 (cos(q1+q2), sin(q1+q2)).
        if tip is not None:
            pin.forwardKinematics(model, data, q_pin)
            p = got["params"]
            f_r = p["l1"] * np.array([np.cos(q[0]), np.sin(q[0])]) + p["l2"] * np.array(
                [np.cos(q.sum()), np.sin(q.sum())]
            )
            tip_err = np.abs(in_plane(model, data, (j1, j2), tip) - f_r).max()
            assert tip_err < 1e-12, f"{file} tip: {tip_err:.3e} m at q_urdf = {q_urdf}"
        for name, mine, theirs in [
            ("H", S @ ours["H"] @ S, H),
            ("C", S @ ours["C"] @ S, C),
            ("g", S @ ours["g"], g),
        ]:
            scale = max(np.abs(theirs).max(), 1e-300)
            err = np.abs(mine - theirs).max() / scale
            assert err < 1e-9, f"{file} {name}: {err:.3e} relative at q_urdf = {q_urdf}"
    np.testing.assert_allclose(
        [got["params"]["d1"], got["params"]["d2"]], model.damping[idx], rtol=0, atol=1e-15
    )
    expected_model = "two-link-general"
    assert got["model"] == expected_model
    # The scenario passes amca check (here: loads, and tunes).
    amca.check(got["scenario"])


def test_the_cli_prints_what_python_returns(cli):
    urdf = robots() / "so_arm_description/urdf/so101.urdf"
    out = subprocess.run(
        [
            str(cli),
            "scenario",
            "--from-urdf",
            str(urdf),
            "--joints",
            "shoulder_lift,elbow_flex",
            "--tip",
            "gripper_frame_link",
            "--json",
        ],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    printed = json.loads(out.stdout)
    got = amca.from_urdf(urdf, ("shoulder_lift", "elbow_flex"), tip="gripper_frame_link")
    scenario_text = got.pop("scenario")
    assert printed == got
    assert {"q_sign", "q_offset", "params", "model"} <= set(printed)
    assert "so101_new_calib" in scenario_text.splitlines()[0]


def test_the_so101_arm_tunes_and_reaches_its_target():
    urdf = robots() / "so_arm_description/urdf/so101.urdf"
    got = amca.from_urdf(urdf, ("shoulder_lift", "elbow_flex"), tip="gripper_frame_link")
    run = amca.run(amca.tune(got["scenario"]))
    assert run.passed, run.verdict


def test_chains_that_are_no_planar_arm_are_refused():
    urdf = robots() / "so_arm_description/urdf/so101.urdf"
    with pytest.raises(ValueError, match="not parallel"):
        amca.from_urdf(urdf, ("shoulder_pan", "shoulder_lift"), tip="gripper_frame_link")
    with pytest.raises(ValueError, match="several links"):
        amca.from_urdf(urdf, ("shoulder_lift", "elbow_flex"))
    with pytest.raises(ValueError, match="no joint 'nope'"):
        amca.from_urdf(urdf, ("nope", "elbow_flex"))
    # The Panda's joints 2 and 4 are parallel only with joint 3 at 0.
    panda = robots() / "panda_description/urdf/panda.urdf"
    with pytest.raises(ValueError, match="not parallel"):
        amca.from_urdf(panda, ("panda_joint2", "panda_joint4"), tip="panda_hand_tcp", lock={"panda_joint3": 0.3})
