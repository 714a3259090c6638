"""The public API: every name in ``cargo_opt.API`` resolves, is documented in docs/api.md,
the notebooks use nothing else, and the example of docs/api.md runs."""

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import cargo_opt

REPO = Path(__file__).resolve().parent.parent
API_DOC = (REPO / "docs" / "api.md").read_text()


@pytest.mark.parametrize("name", sorted(cargo_opt.API))
def test_every_public_name_resolves_and_is_documented(name):
    assert getattr(cargo_opt, name) is not None
    assert re.search(rf"`{name}[`(,]", API_DOC), f"docs/api.md does not describe {name}"


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        cargo_opt.no_such_name  # noqa: B018


def test_importing_the_package_imports_no_numerics():
    """``import cargo_opt`` must stay cheap: CasADi, NumPy and matplotlib load on first use."""
    code = "import sys, cargo_opt; print(sorted(m for m in ('casadi', 'numpy', 'matplotlib') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def _cargo_opt_imports(source: str) -> list[str]:
    modules = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("cargo_opt"):
            modules.append(node.module)
        elif isinstance(node, ast.Import):
            modules += [alias.name for alias in node.names if alias.name.startswith("cargo_opt")]
    return modules


@pytest.mark.parametrize("path", sorted((REPO / "notebooks").glob("*.ipynb")), ids=lambda p: p.name)
def test_notebooks_use_only_the_public_api(path):
    cells = json.loads(path.read_text())["cells"]
    source = "\n".join("".join(cell["source"]) for cell in cells if cell["cell_type"] == "code")
    assert set(_cargo_opt_imports(source)) <= {"cargo_opt"}, _cargo_opt_imports(source)


def test_the_example_of_the_api_page_runs():
    example = re.search(r"```python\n(.*?)```", API_DOC, re.S).group(1)
    namespace: dict = {}
    exec(compile(example, "docs/api.md", "exec"), namespace)
    assert namespace["run"].classification == "successful_running"
    assert namespace["gait"].status == "converged"
