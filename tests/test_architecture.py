"""The architecture's rules (docs/architecture.md), checked on the source tree.

- the import contracts of pyproject.toml (import-linter: layers, forbidden imports, private
  modules, no cycles);
- no private name is imported across packages;
- no function or class of a package shadows one of its own submodules;
- outside ``jaxstat/cli/`` and ``optimize/cli.py`` no string mentions a command-line flag;
- ``import jaxstat`` imports no matplotlib, diffrax, optax or optimize and starts no JAX backend.
"""

from __future__ import annotations

import ast
import importlib
import io
import os
import pathlib
import re
import subprocess
import sys
import tokenize

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("jaxstat", "optimize")
CLI_FILES = {ROOT / "optimize" / "cli.py"}
CLI_DIRS = (ROOT / "jaxstat" / "cli",)


def _sources():
    for package in PACKAGES:
        yield from sorted((ROOT / package).rglob("*.py"))


def _module_name(path):
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _package_of(path):
    """The top-level subpackage a file belongs to: jaxstat.tether for jaxstat/tether/x.py,
    jaxstat.atmosphere for jaxstat/atmosphere.py, optimize for optimize/*.py."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    if parts[0] == "optimize":
        return "optimize"
    if len(parts) == 2:
        return "jaxstat" if parts[1] == "__init__" else f"jaxstat.{parts[1]}"
    return f"jaxstat.{parts[1]}"


def _resolve(path, node):
    """The absolute module an ImportFrom names."""
    if node.level == 0:
        return node.module or ""
    base = _module_name(path).split(".")
    if path.name != "__init__.py":
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def test_import_contracts_hold():
    proc = subprocess.run([sys.executable, "-m", "importlinter.cli"], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0 and "No module named importlinter.cli" in proc.stderr:
        proc = subprocess.run(["lint-imports"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]


def test_no_private_name_is_imported_across_packages():
    offences = []
    for path in _sources():
        tree = ast.parse(path.read_text())
        own = _package_of(path)
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom):
                continue
            target = _resolve(path, node)
            if not target.startswith(PACKAGES):
                continue
            target_pkg = _package_of(ROOT / (target.replace(".", "/") + ".py")) if "." in target else target
            if target_pkg == own:
                continue
            private_module = any(p.startswith("_") and not p.startswith("__") for p in target.split("."))
            private_names = [a.name for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
            if private_module or private_names:
                offences.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {target} {private_names or ''}")
    assert not offences, "\n".join(offences)


def test_no_function_shadows_its_own_submodule():
    offences = []
    for package_init in sorted(ROOT.glob("jaxstat/**/__init__.py")) + [ROOT / "optimize" / "__init__.py"]:
        name = _module_name(package_init)
        module = importlib.import_module(name)
        for child in package_init.parent.iterdir():
            sub = child.stem if child.suffix == ".py" else (child.name if (child / "__init__.py").exists() else None)
            if sub is None or sub.startswith("_"):
                continue
            value = getattr(module, sub, None)
            if value is not None and not isinstance(value, type(module)):
                offences.append(f"{name}.{sub} is {type(value).__name__}, not the module {name}.{sub}")
    assert not offences, "\n".join(offences)


FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")


def test_only_the_cli_mentions_command_line_flags():
    offences = []
    for path in _sources():
        if path in CLI_FILES or any(d in path.parents for d in CLI_DIRS):
            continue
        for tok in tokenize.generate_tokens(io.StringIO(path.read_text()).readline):
            if tok.type == tokenize.STRING and FLAG.search(tok.string):
                offences.append(f"{path.relative_to(ROOT)}:{tok.start[0]}: {FLAG.search(tok.string).group(0)}")
    assert not offences, "\n".join(offences)


def test_import_jaxstat_is_light():
    code = (
        "import sys, jaxstat, jax; "
        "heavy = [m for m in ('matplotlib', 'diffrax', 'optax', 'optimize', 'jaxstat.plotting', 'jaxstat.cli') "
        "if m in sys.modules]; "
        "from jax._src import xla_bridge; "
        "print(heavy, bool(xla_bridge._backends))"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[] False", proc.stdout


@pytest.mark.parametrize("argv", [["--help"], ["trim", "--help"], ["atmosphere", "--height", "1000", "--json"],
                                  ["hull", "--json"], ["trim", "--speed", "5", "--json"], ["cache", "info", "--json"]])
def test_cli_help_imports_no_heavy_package(argv):
    code = (
        "import sys\n"
        "from jaxstat.cli import main\n"
        "try:\n"
        f"    main({argv!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        "print([m for m in ('matplotlib', 'diffrax', 'optax', 'optimize') if m in sys.modules], file=sys.stderr)\n"
    )
    env = {**os.environ, "JAXSTAT_CACHE": "off"}  # a statics command runs: nothing written to the user's cache
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, env=env)
    assert proc.stderr.strip().splitlines()[-1] == "[]", proc.stderr
