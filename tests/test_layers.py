"""The layers along the data flow: no import cycle, and no module imports one of a higher layer.

Every module of ``acbb_sim`` and ``training`` is parsed with ``ast`` (imports inside functions included, so a
lazy import cannot hide an upward dependency) and placed in exactly one layer of ``LAYERS``, lowest first:

physics
    the signal chain: bearing, contact, quasi-static, defects, dynamics, sensor / interference, spectra, the table
    of per-sample options (``acbb_sim.options``) and ``simulate`` which runs them as named stages for one sample.
dataset
    grid, plan, generation and the Parquet shards; the pure I/O of measured recordings (``acbb_sim.recordings``),
    which the hybrid datasets' backgrounds read; run-folder and input checks.
learning
    windows, representations, the envelope-order spectrum, the envelope baseline, the model, the table of
    ``acbb train`` keys (``training.keys``), training, evaluation, benchmark on real recordings,
    simulated-vs-measured comparison.
cli
    the command lines and the multi-stage workflows above both packages, and the Python API (``acbb_sim.api``),
    the command lines' steps as functions.

The package top re-exports the API lazily (PEP 562 ``__getattr__``: ``acbb_sim.simulate_signal`` imports
``acbb_sim.api`` on first use, after the package is loaded); that one edge, from the package to its facade, is the
only import allowed to point up (``FACADES``), and it is left out of the cycle check: it never runs while a layer
is being imported.

A module may import modules of its own layer and of lower ones. Physics and dataset modules live in ``acbb_sim``,
learning modules in ``training``; CLI modules in either.
"""

import ast
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("acbb_sim", "training")

LAYERS = {
    "physics": ("acbb_sim", "acbb_sim.bearing", "acbb_sim.hertz", "acbb_sim.kinematics", "acbb_sim.quasi_static",
                "acbb_sim.defects", "acbb_sim.dynamics", "acbb_sim.dynamics_setup", "acbb_sim.dynamics_reference",
                "acbb_sim.sensor", "acbb_sim.spectra", "acbb_sim.options",
                "acbb_sim.simulate", "acbb_sim.plotting"),
    "dataset": ("acbb_sim.checks", "acbb_sim.recordings", "acbb_sim.background", "acbb_sim.validate",
                "acbb_sim.realism", "acbb_sim.grid",
                "acbb_sim.plan", "acbb_sim.sampling", "acbb_sim.shards", "acbb_sim.folder", "acbb_sim.card",
                "acbb_sim.generate", "acbb_sim.rebuild", "acbb_sim.timing", "acbb_sim.shipped"),
    "learning": ("training", "training.windows", "training.features", "training.baseline", "training.compare",
                 "training.data", "training.model", "training.keys", "training.evaluate", "training.train",
                 "training.benchmark"),
    "cli": ("acbb_sim.cli", "acbb_sim.cli_generate", "training.cli", "training.workflow", "acbb_sim.api"),
}
FACADES = {"acbb_sim": {"acbb_sim.api"}}  # package -> the modules its __getattr__ imports on attribute access
ORDER = tuple(LAYERS)  # lowest first
HOME = {"physics": ("acbb_sim",), "dataset": ("acbb_sim",), "learning": ("training",), "cli": PACKAGES}
LAYER_OF = {m: layer for layer, mods in LAYERS.items() for m in mods}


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
            while t and t not in MODULES:  # ``import acbb_sim.spectra.x`` -> the deepest module that exists
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


GRAPH = {name: _imports(name, path) - FACADES.get(name, set()) for name, path in MODULES.items()}


def test_every_module_has_one_layer():
    placed = [m for mods in LAYERS.values() for m in mods]
    assert len(placed) == len(set(placed)), "a module is listed in two layers"
    unplaced = sorted(set(MODULES) - set(placed))
    assert not unplaced, f"modules in no layer of tests/test_layers.py: {unplaced}"
    gone = sorted(set(placed) - set(MODULES))
    assert not gone, f"LAYERS lists modules that do not exist: {gone}"


@pytest.mark.parametrize("name", sorted(LAYER_OF))
def test_module_lives_in_its_layers_package(name):
    assert name.split(".")[0] in HOME[LAYER_OF[name]], f"{name} is a {LAYER_OF[name]} module"


@pytest.mark.parametrize("name", sorted(LAYER_OF))
def test_no_import_reaches_up_a_layer(name):
    mine = ORDER.index(LAYER_OF[name])
    up = sorted(t for t in GRAPH[name] if t in LAYER_OF and ORDER.index(LAYER_OF[t]) > mine)
    assert not up, f"{name} ({LAYER_OF[name]}) imports {', '.join(f'{t} ({LAYER_OF[t]})' for t in up)}"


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


def test_the_import_parser_sees_relative_and_lazy_imports():
    deps = GRAPH["acbb_sim.simulate"]
    assert {"acbb_sim", "acbb_sim.dynamics", "acbb_sim.sensor"} <= deps  # ``from . import __version__``, ``.dynamics``
    assert "acbb_sim.background" in GRAPH["acbb_sim.grid"]  # imported inside a function


def test_no_import_cycle():
    assert _cycles(GRAPH) == []


def test_one_label_list_one_band_one_windowing():
    """The label vocabulary, the demodulation band and the windowing rule each have one definition."""
    from acbb_sim.realism import realism_sections
    from acbb_sim.recordings import LABELS as RECORDING_LABELS
    from acbb_sim.simulate import FAULTS
    from acbb_sim.spectra import DEMODULATION_BAND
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
        assert not {f.rpartition(".")[2] for f in facades} & top_level and not facades & top_level
        getattr_fn = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "__getattr__"]
        assert getattr_fn, f"{pkg} re-exports {facades} without a __getattr__"
        inside = {a.name for n in ast.walk(getattr_fn[0]) if isinstance(n, ast.ImportFrom) for a in n.names}
        assert {f.rpartition(".")[2] for f in facades} <= inside
