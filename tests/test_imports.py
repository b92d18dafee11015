"""The analysis side needs no CasADi: importing analysis/ and pipeline.store must not load it.

Each check runs in a fresh interpreter, so that modules imported by other tests do not
hide an import of CasADi.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ANALYSIS = sorted("analysis." + p.stem for p in (ROOT / "analysis").glob("*.py")
                  if p.stem != "__init__")
NUMPY_SIDE = ("pipeline.store", "pipeline.terrain", "pipeline.npmodel", "pipeline.robot")


def _imports_casadi(modules) -> subprocess.CompletedProcess:
    code = (f"import {', '.join(modules)}; import sys; "
            "assert 'casadi' not in sys.modules, 'casadi imported'")
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


def test_analysis_modules_are_listed():
    assert {"analysis.table2", "analysis.histograms", "analysis.tiles", "analysis.gaits",
            "analysis.drawing", "analysis.animation", "analysis.report"} <= set(ANALYSIS)


@pytest.mark.parametrize("module", ANALYSIS + list(NUMPY_SIDE))
def test_module_does_not_import_casadi(module):
    proc = _imports_casadi([module])
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_all_analysis_modules_together_do_not_import_casadi():
    proc = _imports_casadi(["analysis"] + ANALYSIS + list(NUMPY_SIDE))
    assert proc.returncode == 0, proc.stderr[-2000:]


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
