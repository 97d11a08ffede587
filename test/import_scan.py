"""Which modules a Python source file imports (for the ROS-boundary tests)."""
from __future__ import annotations

import ast
from pathlib import Path


def imported_modules(path: Path) -> list[str]:
    """Absolute module names of every `import x` / `from x import y` in the file."""
    names: list[str] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
    return names


def top_level_imports(path: Path) -> list[str]:
    """Like imported_modules, but only the imports run when the module is imported
    (module level, not inside functions or classes)."""
    names: list[str] = []
    for node in ast.parse(path.read_text(), str(path)).body:
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
    return names


def package_imports(path: Path, module: str) -> set[str]:
    """Absolute names of the modules the file of `module` (dotted, e.g. ``pkg.sub.mod``; a
    package's ``__init__`` as ``pkg.sub``) imports anywhere in it, relative imports resolved
    (``from . import x`` -> ``pkg.sub.x``, ``from ..core import y`` -> ``pkg.core``)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
            if node.module:
                names.add(f"{base}.{node.module}")
            else:  # from . import a, b: submodules (or names) of the package
                names |= {f"{base}.{a.name}" for a in node.names}
    return names
