"""The layout the brief fixes: no folder of a package past a dozen files, and imports that
run downwards only, through the layers ``docs/explanation/layout.md`` lists (a module may
import its own layer and those below it, never one above)."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("analytic", "reference", "verification")

# lowest first: each may import itself and those before it
LAYERS = {
    "reference": ["reference.physics", "reference.pairs", "reference"],
    "verification": ["verification.output", "verification.readers", "verification.adapters",
                     "verification.checks", "verification.problems", "verification.codes",
                     "verification.studies", "verification.commands", "verification"],
}


def _modules(package, root=ROOT):
    for path in sorted((root / package).rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        yield ".".join(parts[:-1] if parts[-1] == "__init__" else parts), path


def _imports(name, path):
    """The absolute names a module imports (relative imports resolved against ``name``)."""
    tree = ast.parse(path.read_text())
    here = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = here
            for _ in range(node.level - 1):
                base = base.rpartition(".")[0]
            mod = node.module or ""
            full = (f"{base}.{mod}" if mod else base) if node.level else mod
            yield full
            yield from (f"{full}.{alias.name}" for alias in node.names)  # `from pkg import module`


def _layer(name, layers):
    """The index of the deepest layer holding ``name`` (None: not in these layers)."""
    hit = [k for k, prefix in enumerate(layers) if name == prefix or name.startswith(prefix + ".")]
    return max(hit, key=lambda k: len(layers[k])) if hit else None


def upward_imports(package, layers, root=ROOT):
    bad = []
    for name, path in _modules(package, root):
        own = _layer(name, layers)
        for target in _imports(name, path):
            other = _layer(target, layers)
            if target in PACKAGES:  # `from verification import problems`: the module is what counts
                continue
            if other is not None and own is not None and other > own:
                bad.append(f"{name} imports {target}")
    return sorted(set(bad))


@pytest.mark.parametrize("package", sorted(LAYERS))
def test_imports_run_downwards_only(package):
    assert upward_imports(package, LAYERS[package]) == []


def test_the_reference_solver_imports_nothing_of_the_harness():
    bad = [f"{name} imports {t}" for name, path in _modules("reference") for t in _imports(name, path)
           if t == "verification" or t.startswith("verification.")]
    assert bad == []


def test_an_upward_import_is_caught(tmp_path):
    """Negative control: a physics module importing the density layer is reported."""
    pkg = tmp_path / "reference"
    (pkg / "physics").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "physics" / "__init__.py").write_text("")
    (pkg / "physics" / "eos.py").write_text("from ..density import NeighbourCache\n")
    assert upward_imports("reference", LAYERS["reference"], tmp_path) == [
        "reference.physics.eos imports reference.density",
        "reference.physics.eos imports reference.density.NeighbourCache"]


@pytest.mark.parametrize("package", PACKAGES + ("tests",))
def test_no_folder_holds_more_than_a_dozen_files(package):
    """The brief: a folder past a dozen files is grouped by role (data folders aside)."""
    crowded = []
    for folder in [ROOT / package, *sorted(p for p in (ROOT / package).rglob("*") if p.is_dir())]:
        if "__pycache__" in folder.parts or "data" in folder.relative_to(ROOT).parts:
            continue
        files = [p for p in folder.iterdir() if p.is_file() and p.suffix in (".py", ".toml")]
        if len(files) > 12:
            crowded.append(f"{folder.relative_to(ROOT)}: {len(files)}")
    assert crowded == []
