"""The analysis side needs no CasADi: importing analysis/ and pipeline.store must not load it.

The check runs in a fresh interpreter, so that modules imported by other tests do not
hide an import of CasADi.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ANALYSIS = sorted("analysis." + p.stem for p in (ROOT / "analysis").glob("*.py")
                  if p.stem != "__init__")
NUMPY_SIDE = ("pipeline.store", "pipeline.terrain", "pipeline.npmodel", "pipeline.robot")


# One interpreter for every module: CasADi is blocked (a finder that raises), so each module
# that reaches it fails to import, is left out of sys.modules, and fails again for every later
# module that imports it: the same verdicts as one fresh interpreter per module (14 of those
# took 45 s of `make test`), and each failure names its import chain.
_BLOCKED = """
import importlib, sys, traceback
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "casadi" or name.startswith("casadi."):
            raise ImportError("casadi is blocked")
sys.meta_path.insert(0, Block())
failed = []
for module in sys.argv[1:]:
    try:
        importlib.import_module(module)
    except ImportError:
        chain = [f.filename for f in traceback.extract_tb(sys.exc_info()[2])]
        failed.append((module, [c for c in chain if "importlib" not in c]))
assert "casadi" not in sys.modules
assert not failed, failed
"""


def _imports_casadi(modules) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _BLOCKED, *modules], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_analysis_modules_are_listed():
    assert {"analysis.table2", "analysis.histograms", "analysis.tiles", "analysis.gaits",
            "analysis.drawing", "analysis.animation", "analysis.report"} <= set(ANALYSIS)


def test_no_analysis_module_imports_casadi():
    proc = _imports_casadi(["analysis"] + ANALYSIS + list(NUMPY_SIDE))
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_the_check_names_a_module_that_imports_casadi():
    """The blocker is live: a module of the solve side is reported, with its import chain."""
    proc = _imports_casadi(["analysis.table2", "pipeline.nlp", "pipeline.store"])
    assert proc.returncode != 0
    assert "pipeline.nlp" in proc.stderr and "analysis.table2" not in proc.stderr
    assert "pipeline/store" not in proc.stderr


def test_store_api_is_re_exported():
    """``from pipeline import store; store.<name>`` keeps working for the runner and tests."""
    code = ("from pipeline import store\n"
            "names = %r\n"
            "missing = [n for n in names if not hasattr(store, n)]\n"
            "assert not missing, missing\n") % (
        ["write_result", "record_path", "trajectory_path", "scan", "quarantine",
         "config_hashes", "finished_seeds", "load_records", "load_trajectories",
         "trajectory_frame", "trajectory_arrays", "verified_mask", "best_solves",
         "node_counts", "record_config", "write_validation", "load_validation",
         "load_validation_series", "SCHEMA_VERSION", "StorableResult"],)
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
