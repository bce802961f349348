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


_NRT_PROBE = r'''
import numpy as np
from numba import typeof, types
from estimator import stages as S
from estimator.observations import nhc, odometer, pendulum
w = S.make_work(15, 11, 5, 6, 4)
imu = S.ImuInput(np.zeros(10), np.zeros((10, 3)), np.zeros((10, 3)), np.zeros((10, 2)))
W, i64, f64 = typeof(w), types.int64, types.float64
hot = {"ukf_sigma_point": (S.ukf_sigma_point, (W, i64, f64, i64)),
       "imu_sample": (S.imu_sample, (W, typeof(imu), i64, f64)),
       "odometer.predict": (odometer.predict, (W, types.literal(3), types.literal(0))),
       "nhc.predict": (nhc.predict, (W, types.literal(4), types.literal(0))),
       "pendulum.predict": (pendulum.predict, (W, types.literal(6), types.literal(0)))}
for name, (f, sig) in hot.items():
    f.compile(sig)
    ir = f.inspect_llvm(sig)
    bodies = [b for b in ir.split("\ndefine ")[1:] if "cpython" not in b[:300] and "cfunc." not in b[:300]
              and not b.startswith("linkonce_odr void @NRT")]
    assert any(f.py_func.__name__ in b[:300] for b in bodies), name   # the function itself was compiled here
    n = sum(b.count("call void @NRT_incref") + b.count("call void @NRT_decref") for b in bodies)
    print(name, n)
'''


def test_hot_path_has_no_reference_count_calls(tmp_path):
    """The functions that run 2 nx + 1 times an epoch or every IMU sample keep no NRT incref /
    decref call (each an out-of-line atomic; see "Reference counts" in estimator/stages.py):
    compiled afresh (empty numba cache) and counted in their optimized LLVM IR."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nb"))
    r = subprocess.run([sys.executable, "-c", _NRT_PROBE], capture_output=True, text=True, env=env,
                       cwd=str(__import__("pathlib").Path(__file__).resolve().parents[1]))
    assert r.returncode == 0, r.stderr[-2000:]
    counts = dict((ln.split()[0], int(ln.split()[1])) for ln in r.stdout.splitlines())
    assert len(counts) == 5
    # imu_sample keeps one pair: the ImuInput record passed on to reverse_earth_rate's branch
    assert counts.pop("imu_sample") <= 2, counts
    assert all(n == 0 for n in counts.values()), counts
