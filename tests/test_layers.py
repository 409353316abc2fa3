"""The layers as folders: no import reaches up a layer, no import cycle, and the packages meet only downward.

Every module of ``acbb_sim`` and ``training`` is parsed with ``ast`` (imports inside functions included, so a lazy
import cannot hide an upward dependency). A module's layer is the folder it lies in; ``LAYERS`` lists the folders
lowest first:

acbb_sim (the package top)
    ``__init__.py`` alone: ``__version__``, ``DATA_FORMAT_VERSION`` and the Python API re-exported lazily.
acbb_sim/physics
    the signal chain as pure functions on arrays: bearing, hertz, kinematics, quasi_static, defects, the ring
    dynamics (kernel ``dynamics``, ``dynamics_setup``, ``time_grid``, ``trajectory``, ``dynamics_reference``), sensor,
    spectra.
acbb_sim/dataset
    the table of per-sample options and one sample through the stages (``options``, ``simulate``); the grid file
    (``validate``, ``realism``, ``grid``); generation along its stages (``plan``, ``sampling``, ``generate``,
    ``shards``, ``card``, ``folder``, ``rebuild``, ``timing``); measured recordings and hybrid backgrounds; input and
    run-folder checks; the files that ship with the package.
training
    learning: windows, features, data, model, keys, train, evaluate, baseline, benchmark, and ``compare``
    (simulated-vs-measured metrics, on the envelope-order spectrum of ``training.features``).
acbb_sim/cli
    every entry point: ``acbb``, ``generate-dataset``, ``train-diagnosis``, ``sim2real`` and the seed ensembles
    (``workflow``), the Python API (``api``), the command line's figures (``plotting``).

A module may import modules of its own folder and of lower ones, never of a later one, and no modules import each
other in a cycle. So the two packages meet only downward: ``training`` imports ``acbb_sim``'s physics and dataset
layers, and the only imports from ``acbb_sim`` into ``training`` are the command line's. The package top re-exports
the API lazily (PEP 562 ``__getattr__``: ``acbb_sim.simulate_signal`` imports ``acbb_sim.cli.api`` on first use,
after the package is loaded); that one edge, from the package to its facade, is the only import allowed to point up
(``FACADES``), and it is left out of the cycle check: it never runs while a layer is being imported.

No module is longer than ``MAX_LINES`` lines. ``python tests/test_layers.py`` prints the map (so does
``python -m pytest tests/test_layers.py -s -k map``).
"""

import ast
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("acbb_sim", "training")

LAYERS = (
    ("acbb_sim", "the package top: the version, the data-format version, the API re-exported lazily"),
    ("acbb_sim/physics", "the signal chain: pure functions on arrays"),
    ("acbb_sim/dataset", "per-sample options, one sample, grids, generation, shards, recordings"),
    ("training", "learning: windows, features, data, model, training, evaluation, benchmark"),
    ("acbb_sim/cli", "every entry point: the commands, sim2real, seed ensembles, the Python API"),
)
ORDER = tuple(folder for folder, _ in LAYERS)  # lowest first
FACADES = {"acbb_sim": {"acbb_sim.cli.api"}}  # package -> the modules its __getattr__ imports on attribute access
COMMAND_LINE = "acbb_sim/cli"
MAX_LINES = 800


def _modules() -> dict[str, Path]:
    """Every module of the packages: dotted name -> file (a package's ``__init__.py`` under the package name)."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


MODULES = _modules()
FOLDER = {name: path.parent.relative_to(ROOT).as_posix() for name, path in MODULES.items()}


def _imports(name: str, path: Path) -> set[str]:
    """The project modules ``name`` imports anywhere in its file (module level, functions, ``try`` blocks)."""
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module
            # ``from pkg import sub`` imports the submodule ``pkg.sub`` where there is one, else a name of ``pkg``
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in MODULES:  # ``import acbb_sim.physics.spectra.x`` -> the deepest module that exists
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


GRAPH = {name: _imports(name, path) - FACADES.get(name, set()) for name, path in MODULES.items()}


def _lines(path: Path) -> int:
    return len(path.read_text().splitlines())


def layer_map() -> str:
    """The map: each layer's folder, highest first, with its modules, their lengths and what they import from the
    layers below."""
    out = []
    for folder, what in reversed(LAYERS):
        out.append(f"{folder}/  {what}")
        for name in sorted(m for m in MODULES if FOLDER[m] == folder):
            below = {}
            for dep in sorted(GRAPH[name]):
                if FOLDER[dep] != folder:
                    below.setdefault(FOLDER[dep], []).append(dep.rpartition(".")[2] if dep != "acbb_sim" else "top")
            uses = "; ".join(f"{f}: {', '.join(below[f])}" for f in ORDER if f in below)
            leaf = MODULES[name].name
            out.append(f"    {leaf:<24}{_lines(MODULES[name]):>5} lines" + (f"   <- {uses}" if uses else ""))
    return "\n".join(out)


def test_every_module_lies_in_a_layer_folder():
    strays = sorted(f"{m} ({FOLDER[m]})" for m in MODULES if FOLDER[m] not in ORDER)
    assert not strays, f"modules outside the layer folders of tests/test_layers.py: {strays}"
    top = sorted(m for m in MODULES if FOLDER[m] == "acbb_sim" and m != "acbb_sim")
    assert not top, f"the package top holds its __init__.py only; put {top} into the folder of its layer"
    assert all(any(FOLDER[m] == folder for m in MODULES) for folder in ORDER), "a layer folder holds no module"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_import_reaches_up_a_layer(name):
    mine = ORDER.index(FOLDER[name])
    up = sorted(t for t in GRAPH[name] if ORDER.index(FOLDER[t]) > mine)
    assert not up, f"{name} ({FOLDER[name]}) imports {', '.join(f'{t} ({FOLDER[t]})' for t in up)}"


def test_the_packages_meet_only_through_the_command_line():
    into_training = sorted(f"{m} -> {t}" for m, deps in GRAPH.items() for t in deps
                           if m.startswith("acbb_sim") and t.startswith("training") and FOLDER[m] != COMMAND_LINE)
    assert not into_training, f"imports from acbb_sim into training outside the command line: {into_training}"
    into_cli = sorted(f"{m} -> {t}" for m, deps in GRAPH.items() for t in deps
                      if m.startswith("training") and FOLDER[t] == COMMAND_LINE)
    assert not into_cli, f"training imports the command line: {into_cli}"


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_the_import_parser_sees_relative_absolute_and_lazy_imports():
    deps = GRAPH["acbb_sim.dataset.simulate"]
    # ``from acbb_sim import __version__``, ``from acbb_sim.physics.dynamics import ...``, ``from .options import ...``
    assert {"acbb_sim", "acbb_sim.physics.dynamics", "acbb_sim.dataset.options"} <= deps
    assert "acbb_sim.dataset.background" in GRAPH["acbb_sim.dataset.grid"]  # imported inside a function
    assert "acbb_sim.cli.generate" in GRAPH["acbb_sim.cli.acbb"]  # ``from . import generate as cli_generate``


def test_no_import_cycle():
    assert _cycles(GRAPH) == []


def test_no_module_is_too_long():
    long = {name: n for name, path in MODULES.items() if (n := _lines(path)) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines (split them along their parts): {long}"


def test_the_map(capsys):
    text = layer_map()
    print(text)
    assert all(f"{folder}/" in text for folder in ORDER)
    assert "dynamics_setup.py" in text and "acbb.py" in capsys.readouterr().out


def test_one_label_list_one_band_one_windowing():
    """The label vocabulary, the demodulation band and the windowing rule each have one definition."""
    from acbb_sim.dataset.realism import realism_sections
    from acbb_sim.dataset.recordings import LABELS as RECORDING_LABELS
    from acbb_sim.dataset.simulate import FAULTS
    from acbb_sim.physics.spectra import DEMODULATION_BAND
    from training import data, windows
    from training.baseline import default_band
    from training.train import TrainConfig

    assert RECORDING_LABELS is FAULTS and data.LABELS is FAULTS
    assert TrainConfig().envelope_band is DEMODULATION_BAND
    assert realism_sections("standard", 12000.0, [1797.0])["training"]["envelope_band"] == list(DEMODULATION_BAND)
    assert default_band(12000.0) == (DEMODULATION_BAND[0] * 12000.0, DEMODULATION_BAND[1] * 12000.0)
    assert data.window_starts is windows.window_starts  # WindowSpec.cut's starts are the benchmark's
    x = np.arange(1000.0)
    for length, hop in ((256, None), (256, 100), (1000, 7), (1001, None)):
        starts = windows.window_starts(len(x), length, hop or length)
        np.testing.assert_array_equal(windows.cut_windows(x, length, hop),
                                      x[starts[:, None] + np.arange(length)].reshape(-1, length))


def test_the_facade_edge_is_a_lazy_attribute_import_only():
    """The package top reaches its facade only inside ``__getattr__``, never at import time."""
    for pkg, facades in FACADES.items():
        tree = ast.parse(MODULES[pkg].read_text())
        top_level = {n.module for n in tree.body if isinstance(n, ast.ImportFrom) and n.module}
        top_level |= {a.name for n in tree.body if isinstance(n, ast.Import) for a in n.names}
        top_level |= {a.name for n in tree.body if isinstance(n, ast.ImportFrom) for a in n.names}
        assert not {f.rpartition(".")[2] for f in facades} & top_level and not facades & top_level
        getattr_fn = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "__getattr__"]
        assert getattr_fn, f"{pkg} re-exports {facades} without a __getattr__"
        inside = {a.name for n in ast.walk(getattr_fn[0]) if isinstance(n, ast.ImportFrom) for a in n.names}
        assert {f.rpartition(".")[2] for f in facades} <= inside


if __name__ == "__main__":
    print(layer_map())
