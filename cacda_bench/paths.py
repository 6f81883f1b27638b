"""Where the shipped data (vehicle assets, scene files) lives.

In a source checkout or an editable install the data sits at the repository's top level
(`assets/`, `scenes/`); a wheel (`pip install .`) carries the same folders inside the package as
`cacda_bench/_data/`. Every loader goes through these two functions.
"""

from __future__ import annotations

from pathlib import Path

_PKG = Path(__file__).resolve().parent


def _data_root(name: str) -> Path:
    installed = _PKG / "_data" / name
    if installed.is_dir():
        return installed
    checkout = _PKG.parent / name
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(
        f"cacda_bench data folder {name!r} not found (looked in {installed} and {checkout})")


def assets_dir() -> Path:
    """The folder of MJCF vehicle and sensor assets."""
    return _data_root("assets")


def scenes_dir() -> Path:
    """The folder of scene files."""
    return _data_root("scenes")
