"""Ground truth stays out of the real-data path: only the simulator (with its simulated
annotator), the oracle registration and the evaluation against truth read ``data/truth``.

A lab has no truth, so no setting or decision of the analysis may depend on it. The check is
static: every module of the package is parsed and each place that reads a truth file (the
reader ``read_truth``, or the files ``truth.parquet`` / ``contours.npz`` by name) must lie in
an allowed module.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "fingernail"

ALLOWED = {
    "io/truth.py": "the truth files' own reader and writer",
    "io/__init__.py": "re-exports the reader",
    "registration/convert.py": "the oracle registration: the true contours resampled like the landmarks",
    "registration/error.py": "the landmark error against truth, reported beside the kernel error",
}
"""Modules outside the simulator (``acquisition/sim/``, which writes truth and holds the simulated
annotator) that may read truth, with the reason."""

TRUTH_FILES = ("truth.parquet", "contours.npz")


def truth_reads(path: Path) -> list[str]:
    """Where a module reads truth: calls or imports of ``read_truth``, and string constants
    naming a truth file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and any(a.name == "read_truth" for a in node.names):
            found.append(f"line {node.lineno}: imports read_truth")
        elif isinstance(node, ast.Name) and node.id == "read_truth":
            found.append(f"line {node.lineno}: uses read_truth")
        elif isinstance(node, ast.Attribute) and node.attr == "read_truth":
            found.append(f"line {node.lineno}: uses read_truth")
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                any(f in node.value for f in TRUTH_FILES) and not _is_docstring(tree, node):
            found.append(f"line {node.lineno}: names a truth file ({node.value[:40]!r})")
    return found


def _is_docstring(tree: ast.AST, const: ast.Constant) -> bool:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and first.value is const:
                return True
    return False


def test_only_the_simulator_the_oracle_and_the_evaluation_against_truth_read_truth():
    offenders = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith("acquisition/sim/") or rel in ALLOWED:
            continue
        reads = truth_reads(path)
        if reads:
            offenders[rel] = reads
    assert not offenders, f"modules reading ground truth outside the allowed ones: {offenders}"


def test_the_check_finds_a_truth_read(tmp_path):
    module = tmp_path / "m.py"
    module.write_text('"""Mentions contours.npz in its docstring only."""\n')
    assert truth_reads(module) == []
    module.write_text("from fingernail.io import read_truth\n\ndef f(d):\n    return read_truth(d)\n")
    assert [r.split(":")[1].strip() for r in truth_reads(module)] == ["imports read_truth", "uses read_truth"]
    module.write_text("import pandas as pd\n\ndef f(d):\n    return pd.read_parquet(d + '/truth.parquet')\n")
    assert "names a truth file" in truth_reads(module)[0]


@pytest.mark.parametrize("rel", sorted(ALLOWED))
def test_every_allowed_module_exists(rel):
    assert (PACKAGE / rel).is_file(), rel
