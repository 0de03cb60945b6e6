"""Fixtures of the Python suite: the repository root and the `amca` CLI binary."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    """The repository root."""
    return ROOT


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    """The release `amca` binary (tests/python/run.sh builds it; AMCA_CLI overrides)."""
    path = pathlib.Path(os.environ.get("AMCA_CLI", ROOT / "target" / "release" / "amca"))
    if not path.is_absolute():
        path = ROOT / path
    if not path.exists():
        subprocess.run(
            ["cargo", "build", "--release", "-p", "amca-cli"], cwd=ROOT, check=True, timeout=1800
        )
    return path
