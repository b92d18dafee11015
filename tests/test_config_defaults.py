"""Every default has one home, and choosing a group option changes only what it owns.

The schema (``pipeline/config.py``) holds every default but the robot's and the schedule's,
whose data live in their YAML files (the schema's fields there have none). A group option
lists only how it differs from the schema, and composing it changes only the keys it lists.
"""
from __future__ import annotations

import dataclasses
import enum
import functools
import re
from pathlib import Path

import pytest
import yaml
from omegaconf import MISSING

from pipeline import config as schema
from pipeline.compose import compose
from pipeline.config import CONF_DIR

GROUPS = ("robot", "terrain", "schedule", "formulation", "solver", "guess", "method", "sweep")
YAML_HOME = ("robot", "schedule")  # their YAML files hold the data, the schema none of it
DEFAULTS = {"robot": "amber3", "terrain": "flat", "schedule": "human4", "formulation": "robust",
            "solver": "ipopt_mumps", "guess": "uniform", "method": "two_stage", "sweep": "default"}
SCHEMAS = {"robot": schema.RobotConfig, "terrain": schema.TerrainConfig,
           "schedule": schema.ScheduleConfig, "formulation": schema.FormulationConfig,
           "solver": schema.SolverConfig, "guess": schema.GuessConfig,
           "method": schema.MethodConfig, "sweep": schema.SweepConfig}


def _flat(value, prefix: str = "") -> dict:
    """Leaf key -> value of nested dicts (a list is one leaf)."""
    if isinstance(value, dict) and value:
        out = {}
        for k, v in value.items():
            out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: value}


def _plain(cfg) -> dict:
    """A composed Config as nested plain values (enums by value) for comparison."""
    def conv(v):
        if isinstance(v, enum.Enum):
            return v.value
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [conv(x) for x in v]
        return v
    return conv(dataclasses.asdict(cfg))


@functools.lru_cache(maxsize=1)
def _base() -> dict:
    return _flat(_plain(compose([])))


def _changed(overrides: list) -> set:
    base, other = _base(), _flat(_plain(compose(overrides)))
    return {k for k in base.keys() | other.keys() if base.get(k, MISSING) != other.get(k, MISSING)}


def _options(group: str) -> list:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def _owned(group: str, option: str) -> set:
    """The leaf keys an option's YAML sets, including keys below a dict it sets."""
    data = yaml.safe_load((CONF_DIR / group / f"{option}.yaml").read_text()) or {}
    data.pop("defaults", None)
    return set(_flat(data, group))


def _covered(key: str, owned: set) -> bool:
    return any(key == k or key.startswith(k + ".") or k.startswith(key + ".") for k in owned)


# the keys an option needs on the command line (guess=perturbed: a run folder)
REQUIRED = {("guess", "perturbed"): ["guess.source=runs/example"]}


@pytest.mark.parametrize("group, option", [(g, o) for g in GROUPS for o in _options(g)])
def test_a_group_option_changes_only_the_keys_it_lists(group, option):
    """... or the default option lists (a sibling replaces it)."""
    extra = REQUIRED.get((group, option), [])
    changed = _changed([f"{group}={option}", *extra])
    owned = _owned(group, option) | _owned(group, DEFAULTS[group]) | {e.split("=")[0] for e in extra}
    stray = sorted(k for k in changed if not _covered(k, owned))
    assert not stray, f"{group}={option} changes keys it does not list: {stray}"


@pytest.mark.parametrize("option", _options("experiment"))
def test_an_experiment_changes_only_the_keys_it_lists(option):
    data = yaml.safe_load((CONF_DIR / "experiment" / f"{option}.yaml").read_text())
    owned = set(_flat({k: v for k, v in data.items() if k != "defaults"}))
    for entry in data.get("defaults", []):  # override /group: option
        for key, value in (entry.items() if isinstance(entry, dict) else []):
            group = key.split("/")[-1].removeprefix("override ").strip()
            owned |= _owned(group, value) | {f"{group}.name"}
    stray = sorted(k for k in _changed([f"experiment={option}"]) if not _covered(k, owned))
    assert not stray, f"experiment={option} changes keys it does not list: {stray}"


def test_choosing_ma57_changes_the_linear_solver_and_nothing_else():
    assert _changed(["solver=ipopt_ma57"]) == {"solver.name", "solver.linear_solver",
                                               "solver.hsllib"}
    ma57 = compose(["solver=ipopt_ma57"])
    assert [s.name for s in ma57.method.stages] == ["explore", "polish"]  # the polish stays


@pytest.mark.parametrize("group", GROUPS)
def test_each_default_has_one_home(group):
    """A default option repeats nothing of the schema (its name aside), and the YAML-home
    groups' schema fields have no default."""
    fields = {f.name: f for f in dataclasses.fields(SCHEMAS[group])}
    listed = set(_owned(group, DEFAULTS[group]))
    if group in YAML_HOME:
        assert all(f.default is MISSING for f in fields.values()), group
        return
    assert fields["name"].default == DEFAULTS[group]  # the schema's default is that option
    for key in listed - {f"{group}.name"}:
        top = fields[key.split(".")[1]]
        empty = top.default_factory() if top.default_factory is not dataclasses.MISSING \
            else top.default
        assert empty in ({}, []), f"{key}: the schema has a default and {DEFAULTS[group]}.yaml too"


def test_composition_matches_the_schema_where_yaml_is_silent():
    """Composing the defaults gives the schema's own values (Config() itself, but for the
    YAML-home groups and the formulation's per-terrain entries)."""
    composed = compose([])
    plain = schema.Config()
    for group in ("terrain", "solver", "guess", "verify", "method", "sweep", "paths"):
        assert getattr(composed, group) == getattr(plain, group), group
    assert dataclasses.replace(composed.formulation, per_terrain={}) == plain.formulation


def test_the_config_reference_names_every_key():
    """docs/config.md is generated from this schema (tests/test_config_reference.py checks it
    is current); here only that it lists the method's stage keys."""
    text = (Path(schema.CONF_DIR).parent / "docs" / "config.md").read_text()
    for key in ("method.stages[].nodes_factor", "method.stages[].rows", "solver.compl_inf_tol"):
        assert f"`{key}`" in text, key


@pytest.mark.parametrize("override, words", [
    ("+method.stages.1.formulation.bogus=1", "method.stages.1: Key 'bogus' not in"),
    ("method.stages.1.rows=[foo]", "method.stages.1.rows: unknown row families"),
    ("method.stages.1.solver={max_iter:-1}", "method.stages.1: solver.max_iter: must be > 0"),
    ("method.stages.0.start=previous", "method.stages.0.start: the first stage starts"),
    ("+method.stages.1.per_terrain.moon={reg_factor:1}", "per_terrain.moon: unknown terrain"),
])
def test_a_bad_stage_fails_naming_its_key(override, words):
    from pipeline.config import ConfigError

    with pytest.raises(ConfigError, match=re.escape(words)):
        compose([override])


def test_a_stage_is_configuration_not_code():
    """Three stages, or one, are an override: each stage's NLP follows its own keys."""
    from pipeline.method import resolve_stage

    cfg = compose(["method.stages=[{name: a, start: guess}, {name: b, nodes_factor: 2},"
                   " {name: c, nodes_factor: 3, reg_factor: 0, rows: [torque_rate]}]"])
    a, b, c = (resolve_stage(cfg, i) for i in range(3))
    assert (a.cfg.nodes, b.cfg.nodes, c.cfg.nodes) == ([21, 21, 21, 5], [41, 41, 41, 9],
                                                       [61, 61, 61, 13])
    assert c.cfg.formulation.reg_acceleration == 0 and b.cfg.formulation.reg_acceleration == 1e-4
    assert (a.rows, c.rows) == (frozenset(), frozenset({"torque_rate"}))
    assert not a.warm and b.warm and c.warm
    flat = resolve_stage(compose([]), 1)
    assert flat.cfg.formulation.reg_acceleration == pytest.approx(0.5 * 1e-4 * 1e-4)  # scale
    off = compose(["method.stages.1.reg_factor=0"])  # an override applies on every terrain
    assert resolve_stage(off, 1).cfg.formulation.reg_acceleration == 0.0


def test_a_composition_is_remembered_but_every_call_gets_its_own_copy():
    first = compose(["terrain=flat"])
    first.formulation.d_min = -1.0  # a caller may change what it was given
    again = compose(["terrain=flat"])
    assert again.formulation.d_min == schema.Config().formulation.d_min and again is not first
