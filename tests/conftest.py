import importlib.util
import os
import sys
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
# The real-data root of the test session (docs/real-data.md): ACBB_REAL_DATA where set (or ACBB_REALDATA, the name
# the tests read before), else ../shared/realdata beside the repository. The shipped manifests (`# root: data`) read
# their recordings under it; tests that need recordings skip, naming the folder, when it lacks them.
REALDATA = Path(os.environ.get("ACBB_REAL_DATA") or os.environ.get("ACBB_REALDATA") or SHARED / "realdata")
SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


@pytest.fixture(scope="session", autouse=True)
def real_data_root():
    """``ACBB_REAL_DATA`` set to ``REALDATA`` for the whole session (subprocesses included); a test of the manifest
    rules removes or replaces it with ``monkeypatch``."""
    mp = pytest.MonkeyPatch()
    mp.setenv("ACBB_REAL_DATA", str(REALDATA))
    yield REALDATA
    mp.undo()


@pytest.fixture(scope="session")
def load_script():
    """``load_script(name)`` -> the module ``scripts/<name>.py`` (scripts are not a package); ``name`` may name a
    subfolder, as in ``load_script("experiments/dev_sets")``."""

    def load(name: str):
        stem = Path(name).name
        spec = importlib.util.spec_from_file_location(stem, SCRIPTS / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[stem] = mod  # dataclasses resolve annotations through sys.modules
        spec.loader.exec_module(mod)
        return mod

    return load


@pytest.fixture(scope="session")
def qin():
    from acbb_sim.physics.bearing import get_preset

    return get_preset("qin2020")


@pytest.fixture(scope="session")
def skf():
    from acbb_sim.physics.bearing import get_preset

    return get_preset("skf6205")
