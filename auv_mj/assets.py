"""Where the packaged data files are, in every install mode.

The MJCF models live in the top-level ``mjcf/`` folder of the source tree. ``pyproject.toml`` ships
that folder as the package ``auv_mj.mjcf``: a wheel (``pip install .``) holds it as
``site-packages/auv_mj/mjcf``, and an editable install (``pip install -e .``) maps the name to the
source folder through setuptools' editable finder. A plain source checkout on ``sys.path`` has
neither, so the folder beside the package is the last resort.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

__all__ = ["mjcf_dir", "mjcf_path"]


def mjcf_dir() -> Path:
    """The directory that holds the MJCF files, as a real filesystem path."""
    try:
        path = Path(str(importlib.resources.files("auv_mj.mjcf")))
    except ModuleNotFoundError:
        path = Path(__file__).resolve().parent.parent / "mjcf"
    if not (path / "flatfish.xml").is_file():
        raise FileNotFoundError(f"auv-mj's MJCF files are missing (looked in {path}); reinstall auv-mj")
    return path


def mjcf_path(name: str) -> Path:
    """Path of one MJCF file, e.g. ``mjcf_path("flatfish.xml")``."""
    return mjcf_dir() / name
