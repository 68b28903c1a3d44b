"""Where the bundled data files are: the MJCF model, the scenarios and the sweep populations.

The repository keeps them at its top level (``models/``, ``scenarios/``, ``sweeps/``); the build
maps those folders into the package (``stewart_twin.models`` ...), so a wheel carries them and an
editable install reads the repository's own copies. Both are found through the import system.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path


def _data_dir(package: str) -> Path:
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError(f"data package {package} is not installed")
    return Path(next(iter(spec.submodule_search_locations)))


MODELS_DIR: Path = _data_dir("stewart_twin.models")
"""Folder of ``scene.xml`` and ``stewart.xml``."""
SCENARIOS_DIR: Path = _data_dir("stewart_twin.scenarios")
"""Folder of the bundled scenario TOML files."""


SWEEPS_DIR: Path = _data_dir("stewart_twin.sweeps")
"""Folder of the bundled sweep specs (``train.toml``, ``test.toml``)."""
