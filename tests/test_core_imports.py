"""core/ runs without the web stack: no module under core imports it."""

import ast
from pathlib import Path

FORBIDDEN = {"fastapi", "uvicorn", "starlette", "viser"}
CORE = Path(__file__).resolve().parents[1] / "core"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_core_imports_no_web_stack():
    files = sorted(CORE.rglob("*.py"))
    assert len(files) > 10
    offenders = {
        str(p.relative_to(CORE)): sorted(_imports(p) & FORBIDDEN)
        for p in files
        if _imports(p) & FORBIDDEN
    }
    assert offenders == {}


def test_only_driver_transports_import_pyserial():
    offenders = [
        str(p.relative_to(CORE))
        for p in sorted(CORE.rglob("*.py"))
        if "serial" in _imports(p) and "drivers" not in p.parts
    ]
    assert offenders == []
