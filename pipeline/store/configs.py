"""A stored solve's configuration: its node counts and the whole :class:`Config` again.

Records written by older code may spell configuration keys differently; the alias tables
below translate them, so that such records still rebuild their own configuration instead
of falling back to ``conf/``.
"""
from __future__ import annotations

import copy
import dataclasses
import functools
import json
import warnings
from typing import Any, List, Mapping, Optional

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from pipeline.compose import compose, to_object
from pipeline.config import Config, ConfigError, GuessConfig

#: Old -> new key names of the ``guess`` group (the ranges of the random initial guess),
#: from the rename to the variables' own spellings (q, dq, ddq, u, lam_n, lam_t, gam, pow,
#: imp, step). A stored key is renamed only when the schema lacks it and has the new one,
#: so this table is harmless with either spelling of :class:`pipeline.config.GuessConfig`.
GUESS_ALIASES: Mapping[str, str] = {
    "joint_velocity": "dq",
    "acceleration": "ddq",
    "torque": "u",
    "normal_force": "lam_n",
    "tangential_force": "lam_t",
    "contact_velocity": "gam",
    "power": "pow",
    "impulse": "imp",
    "step_length": "step",
}

#: Alias tables per configuration group.
CONFIG_ALIASES: Mapping[str, Mapping[str, str]] = {"guess": GUESS_ALIASES}

#: Keys that older code stored and the schema no longer has, per group: the polish as
#: ``solver.polish_*`` keys (now ``method.stages``; a record without ``method`` rebuilds
#: with the default method), builds and JIT, and experiment-only formulation knobs. They
#: shaped how a gait was found, not what it is, so a stored gait's rebuilt configuration
#: (robot, terrain, schedule, formulation, nodes) is complete without them.
RETIRED: Mapping[str, tuple] = {
    "solver": ("polish", "polish_reg_factor", "polish_mu_init", "polish_max_iter",
               "polish_quadrature_points", "polish_acceleration_rows", "polish_regulariser",
               "polish_continuation", "polish_compl_inf_tol", "polish_nodes_factor", "build",
               "jit", "jit_cache", "jit_flags", "drop_free_rows", "keep_freed_memory"),
    "formulation": ("energy_balance", "clearance_ramp", "sole_points", "sole_tolerance",
                    "polish_reg_scale"),
    "terrain": ("stair_envelope_shift",),
    "sweep": ("debug_crash_seeds", "debug_hang_seeds"),
}
_SCHEMAS = {"guess": GuessConfig}


def node_counts(record: pd.Series) -> Optional[List[int]]:
    """The node counts per domain of a record's stored trajectory (``trajectory_nodes``,
    JSON text: the polish's mesh where it was kept), else of its stage 1 (``n_nodes``),
    or None."""
    raw = _present(record, "trajectory_nodes")
    raw = _present(record, "n_nodes") if raw is None else raw
    if raw is None:
        return None
    if isinstance(raw, str):
        return [int(v) for v in json.loads(raw)]
    return [int(v) for v in raw]


def _present(record: pd.Series, key: str) -> Any:
    raw = record.get(key) if hasattr(record, "get") else None
    return None if raw is None or (isinstance(raw, float) and np.isnan(raw)) else raw


def translate_aliases(stored: DictConfig) -> DictConfig:
    """``stored`` (a stored configuration) with old key names renamed (:data:`CONFIG_ALIASES`).

    Parameters
    ----------
    stored : omegaconf.DictConfig
        A configuration as written into a record's ``config_yaml``; not modified.

    Returns
    -------
    omegaconf.DictConfig
        A copy in which each old key of a group is renamed to its new name when the
        group's schema has the new name and not the old one (a stored value under the
        new name, if both are present, wins).
    """
    out = OmegaConf.to_container(stored, resolve=False)
    for group, aliases in CONFIG_ALIASES.items():
        section = out.get(group) if isinstance(out, dict) else None
        if not isinstance(section, dict):
            continue
        fields = {f.name for f in dataclasses.fields(_SCHEMAS[group])}
        for old, new in aliases.items():
            if old in section and old not in fields and new in fields:
                value = section.pop(old)
                section.setdefault(new, value)
    _drop_retired(out)
    return OmegaConf.create(out)


def _drop_retired(out: dict) -> None:
    """Remove the :data:`RETIRED` keys from a stored configuration (in place), also from
    the formulation's per-terrain entries."""
    for group, keys in RETIRED.items():
        section = out.get(group) if isinstance(out, dict) else None
        if not isinstance(section, dict):
            continue
        entries = [section]
        if group == "formulation":
            entries += [v for v in (section.get("per_terrain") or {}).values()
                        if isinstance(v, dict)]
        for entry in entries:
            for key in keys:
                entry.pop(key, None)


@functools.lru_cache(maxsize=64)
def _stored_config(text: str) -> Config:
    """The Config of a stored ``config_yaml`` text; cached, since the records of one sweep
    share a handful of texts and OmegaConf's merge takes about a second per call."""
    stored = translate_aliases(OmegaConf.create(text))
    return to_object(OmegaConf.merge(OmegaConf.structured(Config), stored))


def record_config(record: pd.Series) -> Config:
    """Rebuild the configuration of a stored solve.

    The record's ``config_yaml`` (the resolved configuration of the solve) is used when
    present, so that a sweep run with another robot or schedule is drawn with its own
    geometry; old key names in it are translated first (:func:`translate_aliases`).
    Otherwise, or when it does not load, ``conf/`` is composed from the record's
    terrain, node counts and formulation. Its ``nodes`` are those of the stored
    trajectory (:func:`node_counts`), where a kept polish at its stage's ``nodes_factor``
    put it, so that the configuration describes the stored gait.

    Parameters
    ----------
    record : pandas.Series
        One row of ``load_records``.

    Returns
    -------
    pipeline.config.Config
    """
    text = record.get("config_yaml")
    if isinstance(text, str) and text.strip():
        try:
            cfg = copy.deepcopy(_stored_config(text))  # a copy: the caller may change it
            return dataclasses.replace(cfg, nodes=node_counts(record) or cfg.nodes)  # stored mesh
        except (ConfigError, OmegaConfBaseException, ValueError, TypeError) as exc:
            # an older or foreign schema: fall back to conf/
            warnings.warn(f"stored config_yaml of {record.get('terrain')!r} seed "
                          f"{record.get('seed')!r} does not load ({exc}); composing conf/ "
                          "from its terrain and node counts instead", RuntimeWarning,
                          stacklevel=2)
    overrides = [f"terrain={record['terrain']}"]
    nodes = node_counts(record)
    if nodes:
        overrides.append("nodes=[" + ",".join(str(n) for n in nodes) + "]")
    form = record.get("formulation")
    if isinstance(form, str) and form:
        overrides.append(f"formulation={form}")
    return compose(overrides)
