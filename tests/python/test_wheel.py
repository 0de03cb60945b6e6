"""The wheel `cargo xtask wheel` built installs and runs where there is no Rust.

tests/python/run.sh builds the wheel into dist/ and names it in AMCA_WHEEL. This test makes
a fresh venv (no ``--system-site-packages``) in a tmp dir and runs pip and Python in it with
PATH holding only that venv's bin/ and every CARGO*/RUSTC*/RUSTUP* variable unset, so no
cargo or rustc is reachable: a wheel that needed a build would fail to install.

numpy, the package's one dependency, is not downloaded again (the test must not depend on
the network): a directory in the tmp dir holds symlinks to the suite venv's numpy (its
package, its bundled libraries and its dist-info, nothing else), and a ``.pth`` file in the
fresh venv appends that directory to sys.path. pip then sees numpy as installed (it reads
the dist-info), so the wheel is installed with its dependency check (no ``--no-deps``) and
``--no-index`` (nothing fetched). The suite venv's own ``amca`` is not visible: the test
checks that ``amca`` is imported from the fresh venv.
"""

import os
import pathlib
import subprocess
import time
import venv

import numpy
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def wheel_path() -> pathlib.Path:
    env = os.environ.get("AMCA_WHEEL")
    if env:
        return pathlib.Path(env)
    found = sorted((ROOT / "dist").glob("amca-*.whl"))
    if len(found) != 1:
        pytest.fail(f"expected one amca-*.whl in {ROOT / 'dist'}, found {found}: run `cargo xtask wheel`")
    return found[0]


def numpy_only_dir(into: pathlib.Path) -> pathlib.Path:
    """A directory of symlinks to this interpreter's numpy and nothing else."""
    site = pathlib.Path(numpy.__file__).resolve().parents[1]
    into.mkdir()
    names = ["numpy", "numpy.libs", *[p.name for p in site.glob("numpy-*.dist-info")]]
    for name in names:
        if (site / name).exists():
            (into / name).symlink_to(site / name)
    assert (into / "numpy").exists(), f"no numpy in {site}"
    return into


def test_wheel_tags(tmp_path):
    name = wheel_path().name
    assert name.startswith("amca-") and name.endswith(".whl"), name
    python_tag, abi_tag, platform_tag = name[: -len(".whl")].split("-")[-3:]
    assert abi_tag == "abi3", name
    assert python_tag == "cp39", name  # abi3-py39: one wheel for CPython 3.9 and later
    assert "manylinux" in platform_tag, name


def test_wheel_installs_and_runs_without_rust(tmp_path):
    wheel = wheel_path()
    env_dir = tmp_path / "fresh"
    venv.EnvBuilder(with_pip=True, system_site_packages=False, symlinks=True).create(env_dir)
    py = env_dir / "bin" / "python"
    site = pathlib.Path(
        subprocess.run(
            [py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True, capture_output=True, text=True,
        ).stdout.strip()
    )
    (site / "outer-numpy.pth").write_text(str(numpy_only_dir(tmp_path / "numpy-only")) + "\n")

    env = {
        k: v for k, v in os.environ.items()
        if not k.startswith(("CARGO", "RUSTC", "RUSTUP", "PIP_", "PYTHON", "VIRTUAL_ENV"))
    }
    env["PATH"] = str(env_dir / "bin")
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    for tool in ("cargo", "rustc", "maturin"):
        assert not any(
            (pathlib.Path(d) / tool).exists() for d in env["PATH"].split(os.pathsep)
        ), f"{tool} is reachable from the test's PATH"

    start = time.monotonic()
    pip = subprocess.run(
        [py, "-m", "pip", "install", "--no-index", "--no-cache-dir", str(wheel)],
        env=env, capture_output=True, text=True, timeout=600,
    )
    seconds = time.monotonic() - start
    assert pip.returncode == 0, pip.stdout + pip.stderr
    print(f"\nwheel {wheel.name} ({wheel.stat().st_size / 1e6:.1f} MB) installed in a fresh venv in {seconds:.1f} s")
    assert seconds < 120, f"pip took {seconds:.0f} s to install the wheel"

    script = (
        "import amca, pathlib, sys\n"
        "print(amca.__file__)\n"
        "r = amca.run()\n"
        "print(r)\n"
        "sys.exit(0 if r.passed else 1)\n"
    )
    got = subprocess.run(
        [py, "-c", script], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert got.returncode == 0, got.stdout + got.stderr
    first = got.stdout.splitlines()[0]
    assert pathlib.Path(first).resolve().is_relative_to(env_dir.resolve()), (
        f"amca was imported from {first}, not from the fresh venv"
    )
