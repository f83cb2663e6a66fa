"""Both install modes find the MJCF files from any working directory.

Each mode is installed, without dependencies, into a fresh virtual environment, and a subprocess
started in ``/`` asks ``auv_mj.assets`` where the MJCF files are.
"""

import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROBE = ("import auv_mj, auv_mj.assets as a; p = a.mjcf_path('flatfish.xml'); "
         "assert p.is_file(), p; print(auv_mj.__file__); print(p)")


def _fresh_venv(path: Path) -> Path:
    venv.EnvBuilder(with_pip=True).create(path)
    return path / "bin" / "python"


def _probe(python: Path) -> tuple[Path, Path]:
    out = subprocess.run([str(python), "-c", PROBE], cwd="/", capture_output=True, text=True, check=True)
    pkg, xml = out.stdout.split()
    return Path(pkg), Path(xml)


def _build(hook: str, out: Path) -> Path:
    """Build a wheel with this environment's setuptools and MuJoCo headers (PEP 517/660 hook)."""
    code = f"from setuptools import build_meta as b; print(b.{hook}({str(out)!r}))"
    name = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.split()[-1]
    return out / name


def test_installed_package_finds_mjcf_from_any_directory():
    pkg, xml = _probe(Path(sys.executable))
    assert xml.name == "flatfish.xml" and pkg.name == "__init__.py"


@pytest.mark.parametrize("mode", ["wheel", "editable"])
def test_install_mode_finds_mjcf(tmp_path, mode):
    wheel = _build("build_wheel" if mode == "wheel" else "build_editable", tmp_path)
    python = _fresh_venv(tmp_path / "venv")
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True,
                   capture_output=True)
    pkg, xml = _probe(python)
    if mode == "wheel":
        assert str(pkg).startswith(str(tmp_path / "venv")), pkg  # the installed copy, not the source
        assert xml.parent == pkg.parent / "mjcf"
    else:
        assert pkg == ROOT / "auv_mj" / "__init__.py"
        assert xml == ROOT / "mjcf" / "flatfish.xml"
