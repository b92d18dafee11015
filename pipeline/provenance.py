"""Provenance of a solve: config hash, code version, package versions, host.

Every stored record carries these columns (:func:`provenance`), and the sweep runner
compares them between its client and its dask workers (:mod:`pipeline.backends`).
The config hash covers exactly what changes a solve's result: the resolved config
without ``seed``, ``sweep``, ``paths`` and ``output``.
"""
from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import json
import platform
import socket
import subprocess
import typing
from pathlib import Path
from typing import Any, Dict

import yaml
from omegaconf._utils import get_omega_conf_dumper

from pipeline.config import Config

ROOT = Path(__file__).resolve().parent.parent  # the checkout (for git_commit)
DIST_NAME = "hto-sweep"  # the distribution name in pyproject.toml
# top-level keys that do not change a solve's result (not hashed, not in config_yaml)
UNHASHED_KEYS = ("seed", "sweep", "paths", "output")


def solve_config_yaml(cfg: Config) -> str:
    """The resolved config of a solve, without the keys that do not change its result.

    The text of ``OmegaConf.to_yaml(OmegaConf.structured(cfg), sort_keys=True)`` without those
    keys (tests/test_provenance.py compares the two), 20x faster: an experiment of 48 variants
    hashes about 100 configs before its first solve."""
    node = _container(cfg)
    for key in UNHASHED_KEYS:
        node.pop(key, None)
    return yaml.dump(node, default_flow_style=False, allow_unicode=True, sort_keys=True,
                     Dumper=get_omega_conf_dumper())


@functools.lru_cache(maxsize=None)
def _hints(cls: type) -> Dict[str, Any]:
    return typing.get_type_hints(cls)


def _container(value: Any, hint: Any = Any) -> Any:
    """``value`` as plain dicts, lists and scalars, as OmegaConf converts a structured config:
    enums by name, an int in a float field as a float (``1`` and ``1.0`` hash differently)."""
    if typing.get_origin(hint) is typing.Union:  # Optional[X] -> X
        other = [a for a in typing.get_args(hint) if a is not type(None)]
        hint = other[0] if len(other) == 1 else Any
    args = typing.get_args(hint)
    if dataclasses.is_dataclass(value):
        hints = _hints(type(value))
        return {f.name: _container(getattr(value, f.name), hints[f.name])
                for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.name
    if isinstance(value, (list, tuple)):
        return [_container(v, args[0] if args else Any) for v in value]
    if isinstance(value, dict):
        return {(k.name if isinstance(k, enum.Enum) else k):
                _container(v, args[1] if len(args) == 2 else Any) for k, v in value.items()}
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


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
    from pipeline.ipopt import stage_options
    from pipeline.method import resolve_stage

    options = {s.name: stage_options(resolve_stage(cfg, i))
               for i, s in enumerate(cfg.method.stages)}
    return {"config_hash": config_hash(cfg), "config_yaml": solve_config_yaml(cfg),
            "git_commit": git_commit(), "versions": json.dumps(versions(), sort_keys=True),
            "hostname": socket.gethostname(), "machine": platform.platform(),
            "ipopt_options": json.dumps(options, sort_keys=True, default=str),  # per stage
            "base_seed": str(cfg.base_seed), "n_nodes": json.dumps(
                cfg.nodes or [d.nodes for d in cfg.schedule.domains])}
