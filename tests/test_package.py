"""The house: public names, the direction of imports, the tools the test command runs."""

import ast
import importlib
import importlib.util
import json
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import tenaci_opt

from .conftest import REPO

PACKAGE = REPO / "tenaci_opt"
# the pipeline's stages, lowest first: a module may import its own stage and those before it
STAGES = ["core", "robot", "plans", "servo", "world", "program", "task_planner", "planners",
          "verify", "pipeline", "hardware", "batch", "studies", "viz", "cli"]


def all_modules() -> list[str]:
    return ["tenaci_opt"] + [m.name for m in pkgutil.walk_packages(tenaci_opt.__path__,
                                                                   "tenaci_opt.")]


def module_imports(name: str) -> set[str]:
    """The tenaci_opt modules `name` imports anywhere in its file, lazily or not."""
    module = importlib.import_module(name)
    path = Path(module.__file__)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("tenaci_opt"):
                continue
            for alias in node.names:  # `from . import module` names a module
                sub = f"{target}.{alias.name}"
                is_module = _is_package(target) and importlib.util.find_spec(sub) is not None
                found.add(sub if is_module else target)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("tenaci_opt")}
    return found - {name}


def _is_package(name: str) -> bool:
    spec = importlib.util.find_spec(name)
    return spec is not None and spec.submodule_search_locations is not None


def stage_of(name: str) -> int | None:
    parts = name.split(".")
    return STAGES.index(parts[1]) if len(parts) > 1 else None


def test_all_names_exist():
    for name in all_modules():
        module = importlib.import_module(name)
        for exported in getattr(module, "__all__", ()):
            assert hasattr(module, exported), f"{name}.{exported}"


def test_a_name_loaded_on_first_use_is_never_shadowed_by_its_module():
    """Every module imported first, as a program may: each exported name is still the
    package's own, not a submodule bound over a name loaded on first use."""
    code = ("import importlib, pkgutil, types, tenaci_opt\n"
            "names = [m.name for m in pkgutil.walk_packages(tenaci_opt.__path__, 'tenaci_opt.')]\n"
            "for name in names: importlib.import_module(name)\n"
            "for name in ['tenaci_opt', *names]:\n"
            "    module = importlib.import_module(name)\n"
            "    for exported in getattr(module, '__all__', ()):\n"
            "        if isinstance(getattr(module, exported), types.ModuleType):\n"
            "            print(f'{name}.{exported}')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == []


def test_the_command_line_starts_without_the_numeric_libraries():
    code = ("import sys, tenaci_opt.cli\n"
            "sys.argv = ['tenaci-opt', '--help']\n"
            "try:\n    tenaci_opt.cli.main()\nexcept SystemExit:\n    pass\n"
            "print('loaded:', *[m for m in ('scipy', 'casadi', 'matplotlib', 'trimesh', "
            "'ruckig') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert [line for line in out if line.startswith("loaded:")] == ["loaded:"]


def test_every_package_says_what_it_exports():
    packages = [m for m in all_modules() if _is_package(m)]
    assert len(packages) >= 15
    missing = [m for m in packages if not getattr(importlib.import_module(m), "__all__", None)]
    assert missing == []


def test_the_only_flat_module_is_the_pipeline():
    flat = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__")
    assert flat == ["pipeline"]
    assert {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()} == (
        set(STAGES) - {"pipeline"})


def test_no_import_points_from_a_lower_stage_to_a_higher_one():
    upward = []
    for name in all_modules():
        own = stage_of(name)
        if own is None:
            continue
        for target in module_imports(name):
            other = stage_of(target)
            if other is not None and other > own:
                upward.append(f"{name} -> {target}")
    assert upward == []


def test_no_modules_import_each_other_in_a_cycle():
    graph = {name: module_imports(name) for name in all_modules() if name != "tenaci_opt"}
    done, on_path, cycles = set(), [], []

    def visit(name):
        if name in on_path:
            cycles.append(on_path[on_path.index(name):] + [name])
            return
        if name in done or name not in graph:
            return
        on_path.append(name)
        for target in sorted(graph[name]):
            # a package's __init__ gathering its own modules' names is not a cycle
            if not (_is_package(target) and name.startswith(target + ".")):
                visit(target)
        on_path.pop()
        done.add(name)

    for name in sorted(graph):
        visit(name)
    assert cycles == []


def test_planners_are_listed_by_name_and_naming_them_loads_no_solver():
    code = ("import sys; from tenaci_opt.planners import planner_names; "
            "print(planner_names(), 'casadi' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "['baseline', 'baseline-scaled', 'optimised'] False"
    for name in tenaci_opt.planners.planner_names():
        assert tenaci_opt.get_planner(name).name == name


IMPORT = re.compile(r"from (tenaci_opt[\w.]*) import (\([^)]*\)|[\w, ]+)")


def user_sources() -> list[tuple[str, str]]:
    """(where, text) of the code a user reads: benchmarks, notebooks, the docs."""
    sources = [(str(p.relative_to(REPO)), p.read_text())
               for p in [*REPO.glob("benchmarks/*.py"), *REPO.glob("docs/*.md"),
                         REPO / "README.md"]]
    for notebook in REPO.glob("notebooks/*.ipynb"):
        cells = json.loads(notebook.read_text())["cells"]
        sources += [(notebook.name, "".join(c["source"])) for c in cells
                    if c["cell_type"] == "code"]
    return sources


def test_benchmarks_notebooks_and_docs_use_only_public_names():
    private = []
    for where, text in user_sources():
        for module, names in IMPORT.findall(text):
            exported = set(getattr(importlib.import_module(module), "__all__", ()))
            for name in re.findall(r"\w+", names.replace(" as ", " ")):
                if module != "tenaci_opt.pipeline" and name not in exported:
                    private.append(f"{where}: {module}.{name}")
    assert private == []


def test_core_import_does_not_pull_in_matplotlib_or_casadi():
    code = (
        "import sys, tenaci_opt, tenaci_opt.planners.staging; "
        "print('matplotlib' in sys.modules, 'casadi' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["False", "False"]


def test_the_type_checker_is_clean():
    """mypy on the package, with the settings in pyproject.toml."""
    result = subprocess.run([sys.executable, "-m", "mypy", "--no-error-summary"],
                            capture_output=True, text=True, cwd=REPO)
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_is_clean():
    result = subprocess.run([sys.executable, "-m", "ruff", "check", str(REPO)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
