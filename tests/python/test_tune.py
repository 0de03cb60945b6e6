"""amca.check's margins and amca.tune: the CLI's `amca check` / `amca tune` (issue #24)."""

import json
import subprocess

import pytest

import amca


def test_check_carries_the_margins_amca_check_prints(cli, tmp_path):
    resolved = amca.check(None)
    assert isinstance(resolved, amca.Checked) and isinstance(resolved, dict)
    assert resolved == dict(resolved), "still the plain resolved dict"
    m = resolved.margins
    for name in ("rho_h", "rho_y", "rho_a", "rho_sigma", "rho_v"):
        assert set(m[name]) == {"value", "at_tau", "at_q0", "safe", "limit", "is_safe"}
    # The reference task's own gains leave ρ_h above its safe 1.5 (docs/tuning.md).
    assert m["feasibility"]["is_feasible"] and resolved.warnings == m["warnings"]
    assert not m["rho_h"]["is_safe"] and m["rho_v"]["is_safe"]
    # A 20 Hz camera: the frame kick saturates (ρ_v); the same warnings as the CLI's, and
    # the worst ρ_v it prints.
    slow = amca.check(None, {"camera.frame_rate": 20})
    assert any("ρ_v" in w for w in slow.warnings), slow.warnings
    assert not slow.margins["rho_v"]["is_safe"] and resolved.margins["rho_v"]["is_safe"]
    proc = subprocess.run(
        [str(cli), "check", "--set", "camera.frame_rate=20", "/dev/null"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    for w in slow.warnings:
        assert f"warning: {w}" in proc.stderr, (w, proc.stderr)
    row = next(line for line in proc.stdout.splitlines() if "ρ_v  voltage + frame kick" in line)
    worst = float(row.split("kick")[1].split()[0])
    assert worst == pytest.approx(slow.margins["rho_v"]["value"], abs=1e-4)
    # Another law has none, and says why.
    other = amca.check({"controller": {"kind": "pd-gravity"}})
    assert other.margins is None and "AMCA" in other.warnings[0]


def test_tune_meets_every_margin_or_raises_naming_the_unmet_ones():
    t = amca.tune(None, {"camera.frame_rate": 20})
    assert isinstance(t, amca.Tuned)
    assert t.after["warnings"] == [] and t.before["warnings"]
    assert all(t.after[n]["is_safe"] for n in ("rho_h", "rho_y", "rho_a", "rho_sigma", "rho_v"))
    assert t.gains != amca.check(None, {"camera.frame_rate": 20})["gains"]
    # The tuned scenario runs as it is and its margins are check's.
    assert amca.check(t).margins == t.after
    assert amca.run(t, {"task.duration": 0.05}).ok
    with pytest.raises(amca.ScenarioError, match="no gains meet every safe margin"):
        amca.tune(None, {"amplifier.v_max": 0.5})


def test_identify_gives_the_arm_of_a_run_back_as_the_cli_does(cli, root, tmp_path):
    """Issue #22: amca.identify is `amca identify --json`."""
    out = tmp_path / "paper"
    paper = str(root / "scenarios" / "paper.toml")
    proc = subprocess.run(
        [str(cli), "run", paper, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    got = amca.identify(out / "run.csv")
    cli_json = subprocess.run(
        [str(cli), "identify", str(out / "run.csv"), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert got == json.loads(cli_json.stdout)
    truth = amca.model(q=[0.5, 1.3], qd=[0.0, 0.0], scenario=paper)["theta"]
    for g, t in zip(got["theta"], truth):
        assert abs(g - t) < 0.01 * abs(t)
    assert got["parameters"][0]["name"] == "θ1"
    with pytest.raises(ValueError, match="no column `time`"):
        amca.identify(out / "run.csv", columns={"t": "time"})
    # The refinement: instrumental variables by default, the LS estimate beside it.
    assert got["refine"] == "iv" and got["refinement"]["method"] == "iv"
    ls = amca.identify(out / "run.csv", refine="none")
    assert ls["refinement"] is None
    assert ls["theta"] == got["refinement"]["theta_ls"]
    oe = amca.identify(out / "run.csv", refine="oe", horizon=0.25, max_iterations=30)
    assert oe["refinement"]["method"] == "oe"
    assert abs(oe["refinement"]["horizon_s"] - 0.25) < 1e-9
    with pytest.raises(ValueError, match="refine: `ls` is not one of none, iv, oe"):
        amca.identify(out / "run.csv", refine="ls")
    with pytest.raises(ValueError, match="horizon 0"):
        amca.identify(out / "run.csv", horizon=0.0)
    # Coulomb friction: θ of 10 (Fc1, Fc2 last), as `amca identify --friction coulomb`.
    assert got["friction"] == "viscous"
    coulomb = amca.identify(out / "run.csv", refine="none", friction="coulomb")
    cli_coulomb = subprocess.run(
        [
            str(cli),
            "identify",
            str(out / "run.csv"),
            "--refine",
            "none",
            "--friction",
            "coulomb",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert coulomb == json.loads(cli_coulomb.stdout)
    assert coulomb["friction"] == "coulomb" and len(coulomb["theta"]) == 10
    assert [p["name"] for p in coulomb["parameters"][8:]] == ["Fc1", "Fc2"]
    with pytest.raises(ValueError, match='friction="coulomb" needs form="torque"'):
        amca.identify(out / "run.csv", form="voltage", friction="coulomb")
    with pytest.raises(ValueError, match="friction: `dry` is not one of viscous, coulomb"):
        amca.identify(out / "run.csv", friction="dry")


def test_calibrate_is_the_clis(cli, root, tmp_path):
    """Issue #22: amca.calibrate is `amca calibrate --json`."""
    out = tmp_path / "noisy"
    paper = str(root / "scenarios" / "paper.toml")
    proc = subprocess.run(
        [str(cli), "run", paper, "--set", "noise.pixel_sigma=0.1", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    scen = str(out / "scenario.toml")
    got = amca.calibrate(out / "run.csv", scen)
    cli_json = subprocess.run(
        [str(cli), "calibrate", str(out / "run.csv"), "--scenario", scen, "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert got == json.loads(cli_json.stdout)
    assert abs(got["alpha_lambda"] - 67567.0 * 0.0085 / 1.0085) < 0.0005 * 569.5
    # One radial-distortion coefficient when asked: near 0 for the simulator's camera.
    assert got["k1"] is None
    dist = amca.calibrate(out / "run.csv", scen, distortion=True)
    assert abs(dist["k1"]) < 5 * dist["std"]["k1"]
    assert abs(dist["alpha_lambda"] - got["alpha_lambda"]) < 2e-4 * got["alpha_lambda"]


def test_excite_is_the_clis(cli, root, tmp_path):
    """Issue #22: amca.excite is `amca excite --json`, and its scenario runs."""
    paper = str(root / "scenarios" / "paper.toml")
    out = tmp_path / "excited.toml"
    got = amca.excite(paper, duration=20.0, candidates=8, out=out)
    cli_json = subprocess.run(
        [str(cli), "excite", paper, "--duration", "20", "--candidates", "8", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert cli_json.returncode == 0, cli_json.stderr
    text = got.pop("scenario")
    assert got == json.loads(cli_json.stdout)
    assert got["condition_number"] < got["scenario_condition_number"]
    assert out.read_text() == text and 'path = "fourier"' in text
    run = amca.run(str(out))
    assert run.ok and run.summary["final_position_error"][0] < 2.0
    with pytest.raises(ValueError, match="duration"):
        amca.excite(paper, duration=-1.0)
