"""The examples in examples/python run and write what they say."""

import os
import subprocess
import sys

import pytest


@pytest.mark.parametrize("name", ["quickstart.py", "drive_plant.py"])
def test_example_runs(root, tmp_path, name):
    script = root / "examples" / "python" / name
    if not script.exists():
        pytest.fail(f"{script} is missing")
    env = dict(os.environ, MPLBACKEND="Agg")
    out = tmp_path / (script.stem + ".png")
    proc = subprocess.run(
        [sys.executable, str(script), str(out)],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert out.exists() and out.stat().st_size > 10_000
