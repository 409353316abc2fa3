import importlib.util
import os
import sys
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
REALDATA = Path(os.environ.get("ACBB_REALDATA", SHARED / "realdata"))
SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


@pytest.fixture(scope="session")
def load_script():
    """``load_script(name)`` -> the module ``scripts/<name>.py`` (scripts are not a package)."""

    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod  # dataclasses resolve annotations through sys.modules
        spec.loader.exec_module(mod)
        return mod

    return load


@pytest.fixture(scope="session")
def qin():
    from acbb_sim.bearing import get_preset

    return get_preset("qin2020")


@pytest.fixture(scope="session")
def skf():
    from acbb_sim.bearing import get_preset

    return get_preset("skf6205")
