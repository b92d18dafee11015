"""Provenance of a solve: config hash, code version, package versions, host.

Every stored record carries these columns (:func:`provenance`), and the sweep runner
compares them between its client and its dask workers (:mod:`pipeline.backends`).
The config hash covers exactly what changes a solve's result: the resolved config
without ``seed``, ``sweep``, ``paths`` and ``output``.
"""
from __future__ import annotations

import hashlib
import json
import platform
import socket
import subprocess
from pathlib import Path
from typing import Dict

from omegaconf import OmegaConf

from pipeline.config import Config

ROOT = Path(__file__).resolve().parent.parent  # the checkout (for git_commit)
DIST_NAME = "hto-sweep"  # the distribution name in pyproject.toml
# top-level keys that do not change a solve's result (not hashed, not in config_yaml)
UNHASHED_KEYS = ("seed", "sweep", "paths", "output")


def solve_config_yaml(cfg: Config) -> str:
    """The resolved config of a solve, without the keys that do not change its result."""
    node = OmegaConf.to_container(OmegaConf.structured(cfg), enum_to_str=True)
    for key in UNHASHED_KEYS:
        node.pop(key, None)
    return OmegaConf.to_yaml(OmegaConf.create(node), sort_keys=True)


def config_hash(cfg: Config) -> str:
    """First 16 hex digits of the SHA-256 of :func:`solve_config_yaml`."""
    return hashlib.sha256(solve_config_yaml(cfg).encode()).hexdigest()[:16]


def git_commit() -> str:
    """HEAD of the checkout that holds this code, ``-dirty`` if tracked files changed."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, capture_output=True, text=True, timeout=10).stdout
        return (head or "unknown") + ("-dirty" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def package_version() -> str:
    """The installed version of this project (``make install``), or ``unknown``."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(DIST_NAME)
    except PackageNotFoundError:
        return "unknown"


def versions() -> Dict[str, str]:
    """Versions of the packages a solve's result depends on."""
    import casadi
    import numpy
    import pandas
    import pyarrow

    return {"casadi": casadi.__version__, "numpy": numpy.__version__,
            "pandas": pandas.__version__, "pyarrow": pyarrow.__version__,
            "python": platform.python_version(), "ipopt": "bundled with casadi " +
            casadi.__version__}


def provenance(cfg: Config) -> Dict[str, str]:
    """Columns that every stored record of this terrain carries."""
    from pipeline.solve import ipopt_options

    return {"config_hash": config_hash(cfg), "config_yaml": solve_config_yaml(cfg),
            "git_commit": git_commit(), "versions": json.dumps(versions(), sort_keys=True),
            "hostname": socket.gethostname(), "machine": platform.platform(),
            "ipopt_options": json.dumps(ipopt_options(cfg.solver), sort_keys=True, default=str),
            "base_seed": str(cfg.base_seed), "n_nodes": json.dumps(
                cfg.nodes or [d.nodes for d in cfg.schedule.domains])}
