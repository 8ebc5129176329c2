"""scripts/check_import_cycles.py: what counts as an import cycle, and its exit code."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

from helpers import load_script

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "check_import_cycles.py"


cic = load_script(SCRIPT)


def _package(root: Path, files: dict[str, str]) -> Path:
    """A package ``pkg`` under root with the given files (relative paths -> source)."""
    pkg = root / "pkg"
    for rel, src in {"__init__.py": "", **files}.items():
        f = pkg / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        (f.parent / "__init__.py").touch()
        f.write_text(textwrap.dedent(src))
    return pkg


def _run(*args: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True)


def test_module_level_cycle_is_reported_with_its_lines_and_exit_1(tmp_path: Path) -> None:
    pkg = _package(tmp_path, {"a.py": "import os\nfrom . import b\n", "b.py": "from .a import f\n"})
    out = _run(pkg)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "import cycles in" in out.stdout and ": 1" in out.stdout
    assert "pkg.a -> pkg.b (" in out.stdout and "a.py:2)" in out.stdout and "b.py:1)" in out.stdout


def test_function_local_import_counts(tmp_path: Path) -> None:
    pkg = _package(tmp_path, {"a.py": "from .b import g\n", "b.py": "def g():\n    from .a import x\n    return x\n"})
    [cycle] = cic.find_cycles([pkg])
    assert set(cycle.modules) == {"pkg.a", "pkg.b"}
    assert [(e.src, e.dst, e.line) for e in cycle.edges] == [("pkg.a", "pkg.b", 1), ("pkg.b", "pkg.a", 2)]


def test_imports_under_type_checking_do_not_count_but_its_else_branch_does(tmp_path: Path) -> None:
    quiet = _package(
        tmp_path / "q",
        {
            "a.py": "from .b import g\n",
            "b.py": "import typing\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import x\n"
            "if typing.TYPE_CHECKING:\n    from . import a\n",
        },
    )
    assert cic.find_cycles([quiet]) == []
    assert _run(quiet).returncode == 0
    loud = _package(
        tmp_path / "l",
        {
            "a.py": "from .b import g\n",
            "b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    pass\nelse:\n    from .a import x\n",
        },
    )
    assert len(cic.find_cycles([loud])) == 1


def test_from_package_import_name_is_an_edge_to_its_init(tmp_path: Path) -> None:
    # pkg/sub/__init__ imports m; m takes a name defined in sub's __init__: a real cycle
    pkg = _package(
        tmp_path,
        {"sub/__init__.py": "from .m import f\nX = 1\n", "sub/m.py": "from . import X\ndef f():\n    return X\n"},
    )
    [cycle] = cic.find_cycles([pkg])
    assert set(cycle.modules) == {"pkg.sub", "pkg.sub.m"}
    # ... while taking a sibling module from the package is an edge to that module only
    ok = _package(
        tmp_path / "ok",
        {"sub/__init__.py": "from .m import f\n", "sub/m.py": "from . import n\n", "sub/n.py": "import pkg.sub.m\n"},
    )
    [cycle] = cic.find_cycles([ok])
    assert set(cycle.modules) == {"pkg.sub.m", "pkg.sub.n"}


def test_longer_cycle_reports_every_module_of_the_group(tmp_path: Path) -> None:
    pkg = _package(
        tmp_path,
        {
            "a.py": "from . import b\n",
            "b.py": "from . import c\n",
            "c.py": "from .b import y\nfrom . import d\n",
            "d.py": "import pkg.a\n",
        },
    )
    [cycle] = cic.find_cycles([pkg])
    assert set(cycle.modules) == {"pkg.a", "pkg.b", "pkg.c", "pkg.d"}
    assert [(e.src, e.dst) for e in cycle.edges] == [("pkg.b", "pkg.c"), ("pkg.c", "pkg.b")]  # the shortest
    assert cic.format_cycle(cycle, tmp_path) == (
        "pkg.b -> pkg.c (pkg/b.py:1) -> pkg.b (pkg/c.py:1); in the same group: pkg.a, pkg.d"
    )


def test_imports_of_modules_outside_the_scanned_directory_are_ignored(tmp_path: Path) -> None:
    pkg = _package(tmp_path, {"a.py": "import numpy\nfrom .. import elsewhere\n"})
    assert cic.find_cycles([pkg]) == []


def test_missing_directory_and_syntax_error_exit_2_naming_the_file(tmp_path: Path) -> None:
    out = _run(tmp_path / "nope")
    assert out.returncode == 2 and "nope: no such file or directory" in out.stderr
    pkg = _package(tmp_path, {"bad.py": "def (:\n"})
    out = _run(pkg)
    assert out.returncode == 2 and "bad.py:1: syntax error" in out.stderr


def test_package_has_no_import_cycle() -> None:
    root = SCRIPT.parent.parent / "tire_enveloping"
    assert [cic.format_cycle(c, root) for c in cic.find_cycles([root])] == []


def test_model_core_has_no_import_cycle() -> None:
    root = SCRIPT.parent.parent / "tire_enveloping" / "model"
    assert [cic.format_cycle(c, root) for c in cic.find_cycles([root])] == []


def test_only_the_demo_uses_the_test_harness_and_the_node_package_ships_none() -> None:
    root = SCRIPT.parent.parent / "tire_enveloping"
    modules = cic.modules_under([root])
    users = {e.src for e in cic.import_edges(modules) if e.dst.startswith("tire_enveloping.testing")}
    assert users - {"tire_enveloping.testing", "tire_enveloping.testing.crossing"} == {"tire_enveloping.demo"}
    assert not [m for m in modules if m.startswith("tire_enveloping.ros.") and "crossing" in m]
