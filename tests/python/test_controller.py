"""amca.Controller driven from Python reproduces the Rust simulation."""

import importlib.util
import math

import numpy as np
import pytest

import amca


def python_loop(root, scenario, overrides=None):
    """The simulator's loop (spec 2.2) written in Python around amca.Controller and the
    Rust plant (amca.Plant); returns the recorded columns as arrays."""
    plant = amca.Plant(scenario, overrides)
    ctl = amca.Controller(scenario, overrides)
    h, n = plant.period, plant.steps
    q, qd = plant.q0, plant.qd0
    frames, y, frame_time = 0, None, 0.0
    rec = {k: np.empty(n) for k in ("q1", "q2", "qd1", "qd2", "y1", "y2", "yd1", "yd2", "u1", "u2")}
    for k in range(n):
        t = k * h
        if t >= frames / plant.frame_rate - 1e-9:  # frame n at the first t_k >= n / f
            y, frame_time = plant.camera(q), t
            frames += 1
        out = ctl.step(t, q, qd, y, frame_time)
        for name, v in (("q", q), ("qd", qd), ("y", y), ("yd", out.y_d), ("u", out.volts)):
            rec[name + "1"][k], rec[name + "2"][k] = v[0], v[1]
        q, qd = plant.integrate(q, qd, out.volts, t)
    return rec, ctl


def test_a_python_loop_around_the_controller_reproduces_the_rust_run_bit_for_bit(root):
    path = root / "scenarios/paper.toml"
    rec, ctl = python_loop(root, path)
    run = amca.run(path)
    for name, values in rec.items():
        assert np.array_equal(values, run[name]), name
    n = len([c for c in run.columns if c.startswith("theta")])
    # θ̂ after the last step's update: the record holds the one the last command used.
    assert ctl.theta_hat.shape == (n,)
    assert ctl.state["steps"] == len(run)


def test_voltage_mode_too(root):
    path = root / "scenarios/paper.toml"
    o = {"controller.mode": "voltage", "task.duration": 2.0}
    rec, _ = python_loop(root, path, o)
    run = amca.run(path, o)
    for name, values in rec.items():
        assert np.array_equal(values, run[name]), name


def test_a_numpy_plant_reproduces_the_rust_run(root):
    """examples/python/drive_plant.py: the plant and camera in numpy, not Rust.

    The numpy plant evaluates sin/cos with the platform's libm (not the Rust `libm` crate)
    and directly at every RK4 stage (not by the simulator's Trig::shifted series), so each
    evaluation may differ by a few ulp. On the paper scenario (torque mode) the measured
    deviation is 1.1e-13 px on y and 4.4e-16 rad on q over the 10 000 steps: the loop does
    not amplify rounding. Tolerances 1e-9 px and 1e-12 rad: four orders of magnitude above
    that, and far below what any modelling difference (a wrong term, a missed substep, a
    frame taken one step late) gives (> 1e-6). Not so in voltage mode, where the same
    ulp-level differences grow to ~0.2 px during the transient (measured; amca.Plant in
    Rust reproduces voltage mode bit for bit, see test_voltage_mode_too).
    """
    spec = importlib.util.spec_from_file_location(
        "drive_plant", root / "examples/python/drive_plant.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    path = root / "scenarios/paper.toml"
    py = mod.drive(path)
    run = amca.run(path)
    dy = max(np.max(np.abs(py["y"][:, i] - run[f"y{i + 1}"])) for i in range(2))
    dq = max(np.max(np.abs(py["q"][:, i] - run[f"q{i + 1}"])) for i in range(2))
    assert dy < 1e-9, dy
    assert dq < 1e-12, dq


def test_reset_replays_the_same_steps(root):
    ctl = amca.Controller(root / "scenarios/paper.toml")
    plant = amca.Plant(root / "scenarios/paper.toml")

    def loop():
        q, qd, out = plant.q0, plant.qd0, []
        y = plant.camera(q)
        for k in range(200):
            s = ctl.step(k * 1e-3, q, qd, y, 0.0)
            out.append(s.volts)
            q, qd = plant.integrate(q, qd, s.volts, k * 1e-3)
        return np.array(out), ctl.theta_hat

    first, th1 = loop()
    ctl.reset()
    assert ctl.state["steps"] == 0
    second, th2 = loop()
    assert np.array_equal(first, second) and np.array_equal(th1, th2)


def test_step_reports_every_signal(root):
    ctl = amca.Controller()
    plant = amca.Plant()
    q = plant.q0
    y = plant.camera(q)
    s = ctl.step(0.0, q, (0.0, 0.0), list(y), 0.0)
    keys = s.keys()
    assert len(keys) >= 5 and len(set(keys)) == len(keys)
    for k in keys:
        assert isinstance(s[k], np.ndarray) and k in s
        assert np.all(np.isfinite(s[k]))
    assert sorted(s.signals) == sorted(keys)
    assert s.volts.shape == (2,) and isinstance(s.saturated, tuple)
    np.testing.assert_array_equal(s.y_d, y)  # the path starts at the first frame
    with pytest.raises(KeyError, match="not a signal"):
        s["nope"]


def test_bad_measurements_are_named():
    ctl = amca.Controller()
    with pytest.raises(ValueError, match="^q: "):
        ctl.step(0.0, [1.0, 2.0, 3.0], [0, 0], [500, 500], 0.0)
    with pytest.raises(ValueError, match="^y: "):
        ctl.step(0.0, [0.5, 1.3], [0, 0], "ab", 0.0)
    with pytest.raises(ValueError):
        ctl.step(0.0, [0.5, 1.3], [0, math.nan], [500, 500], 0.0)
    with pytest.raises(ValueError, match="^t: "):
        ctl.step(math.nan, [0.5, 1.3], [0, 0], [500, 500], 0.0)
    with pytest.raises(ValueError, match="^frame_time: "):
        ctl.step(0.0, [0.5, 1.3], [0, 0], [500, 500], 0.5)
    with pytest.raises(ValueError, match="^y: .*outside"):
        ctl.step(0.0, [0.5, 1.3], [0, 0], [1e300, 500], 0.0)
    ctl.step(0.5, [0.5, 1.3], [0, 0], [500, 500], 0.5)
    with pytest.raises(ValueError, match="^t: .*before"):
        ctl.step(0.25, [0.5, 1.3], [0, 0], [500, 500], 0.25)
    assert np.all(np.isfinite(ctl.theta_hat))
    with pytest.raises(amca.ScenarioError):
        amca.Controller({"gains": {"gamma": -1.0}})
