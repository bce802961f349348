"""The estimator runs on real field logs: importing it must not pull in the simulator."""
import subprocess
import sys


def test_estimator_does_not_import_simulator():
    code = ("import sys, importlib, pkgutil, estimator\n"
            "for m in pkgutil.walk_packages(estimator.__path__, 'estimator.'):\n"
            "    importlib.import_module(m.name)\n"
            "bad = [m for m in sys.modules if m == 'pybullet' or m.split('.')[0] in ('twin', 'sensors', 'scenarios')]\n"
            "print(bad)\n"
            "sys.exit(1 if bad else 0)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_navcore_is_a_leaf():
    code = ("import sys, navcore.schema, navcore.geodesy, navcore.rotations, navcore.seeds\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('twin', 'sensors', 'estimator', 'scenarios', 'pybullet')]\n"
            "sys.exit(1 if bad else 0)\n")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_cli_help_runs_without_pybullet():
    code = ("import sys\nfrom scenarios.cli import build_parser\nbuild_parser()\n"
            "sys.exit(1 if 'pybullet' in sys.modules else 0)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_estimator_functions_are_short_with_few_parameters():
    """Issue 12: no function in estimator/ longer than 120 lines or with more than 12 parameters
    (measured on the source with ast: end_lineno - lineno + 1, every positional, keyword-only and
    star parameter counted)."""
    import ast
    from pathlib import Path
    root = Path(__file__).resolve().parents[1] / "estimator"
    bad = []
    for p in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                a = node.args
                n_par = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + bool(a.vararg) + bool(a.kwarg)
                n_lines = node.end_lineno - node.lineno + 1
                if n_lines > 120 or n_par > 12:
                    bad.append(f"{p.relative_to(root.parent)}:{node.lineno} {node.name}: {n_lines} lines, {n_par} params")
    assert not bad, bad


def test_one_compiled_geodesy_copy():
    """The WGS84 constants appear as literals only in navcore.geodesy (estimator and navcore)."""
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    hits = [str(p.relative_to(root)) for d in ("estimator", "navcore") for p in (root / d).rglob("*.py")
            if p.name != "geodesy.py" and any(lit in p.read_text() for lit in ("6378137", "7.292115", "9.78032",
                                                                               "0.0066943"))]
    assert not hits, hits


def test_work_record_constructor_covers_every_field():
    import ast
    import inspect

    from estimator import stages
    src = inspect.getsource(stages._new_work.py_func)
    n = sum(isinstance(n, ast.Subscript) for n in ast.walk(ast.parse(src)))
    assert n == len(stages._WORK_FIELDS)
    src = inspect.getsource(stages._new_out.py_func)
    assert sum(isinstance(n, ast.Subscript) for n in ast.walk(ast.parse(src))) == len(stages._OUT_FIELDS)
