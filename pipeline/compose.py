"""Compose and validate a run's configuration: ``conf/`` + overrides -> a checked ``Config``.

Comes after :mod:`pipeline.schedule` in the data flow, because validating a config means
building its contact schedule (which validates itself); :mod:`pipeline.config` is only the
schema, so it imports nothing of the pipeline but the leaf :mod:`pipeline.enums`.
"""
from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path
from typing import Dict, List, Optional

from omegaconf import DictConfig, OmegaConf

from pipeline.config import (CONF_DIR, Config, FormulationConfig, TerrainConfig, _require,
                             merge_formulation)
from pipeline.enums import ConfigError
from pipeline.method import resolve_stage
from pipeline.schedule import ContactSchedule


def to_object(cfg: DictConfig | Config) -> Config:
    """Convert a composed DictConfig to a validated :class:`Config`."""
    if isinstance(cfg, Config):
        obj = cfg
    else:
        try:
            obj = OmegaConf.to_object(cfg)
        except ConfigError:
            raise
        except Exception as exc:  # omegaconf validation errors name the key already
            raise ConfigError(str(exc)) from exc
    validate(obj)
    return obj


def validate(cfg: Config) -> None:
    """Cross-field checks that need more than one group (raises :class:`ConfigError`)."""
    for group in (cfg.robot, cfg.terrain, cfg.formulation, cfg.solver, cfg.guess, cfg.verify,
                  cfg.method, cfg.sweep):
        group.check()
    _check_stages(cfg)
    schedule = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    known = known_terrains()
    _check_domains(cfg.formulation, [d.name for d in schedule.domains], "formulation")
    for terrain, extra in cfg.formulation.per_terrain.items():
        key = f"formulation.per_terrain.{terrain}"
        _require(terrain in known, key, f"unknown terrain; allowed values: {', '.join(known)}")
        try:
            merged = merge_formulation(cfg.formulation, extra)
            merged.check()
        except ConfigError as exc:
            raise ConfigError(f"{key}: {exc}") from exc
        except Exception as exc:  # omegaconf names the key within the group
            raise ConfigError(f"{key}: {exc}") from exc
        _check_domains(merged, [d.name for d in schedule.domains], key)
    _require(cfg.seed >= 0, "seed", f"must be >= 0, got {cfg.seed}")
    for name in cfg.sweep.terrains:
        _require(name in known, "sweep.terrains",
                 f"unknown terrain {name!r}; allowed values: {', '.join(known)}")
    hsl = cfg.solver.hsllib
    if cfg.solver.linear_solver != "mumps" and hsl and "/" in hsl:
        # a bare name (libhsl.so) is searched on the library path by IPOPT itself
        _require(Path(hsl).exists(), "solver.hsllib", f"file {hsl!r} does not exist")


def known_terrains() -> List[str]:
    """The terrain options of ``conf/terrain/`` (the names a config may refer to)."""
    return sorted(p.stem for p in (CONF_DIR / "terrain").glob("*.yaml"))


def _check_stages(cfg: Config) -> None:
    """Every stage's overrides are keys of the schema with valid values, on every terrain
    a stage names."""
    known = known_terrains()
    for i, spec in enumerate(cfg.method.stages):
        key = f"method.stages.{i}"
        for terrain in spec.per_terrain:
            _require(terrain in known, f"{key}.per_terrain.{terrain}",
                     f"unknown terrain; allowed values: {', '.join(known)}")
        for terrain in [cfg.terrain.name, *spec.per_terrain]:
            tcfg = replace(cfg, terrain=replace(cfg.terrain, name=terrain))
            try:
                stage = resolve_stage(tcfg, i)
                stage.cfg.formulation.check()
                stage.cfg.solver.check()
            except ConfigError as exc:
                if str(exc).startswith(key):
                    raise
                raise ConfigError(f"{key}: {exc}") from exc
            except Exception as exc:  # omegaconf names the key within the stage's group
                raise ConfigError(f"{key}: {exc}") from exc


def _check_domains(f: FormulationConfig, names: List[str], group: str) -> None:
    """The domain names a formulation refers to exist in the schedule."""
    _require(f.clearance == 0 or f.clearance_domain in names, f"{group}.clearance_domain",
             f"allowed values: {', '.join(names)}; got {f.clearance_domain!r}")
    for name in f.domain_duration_bounds:
        _require(name in names, f"{group}.domain_duration_bounds.{name}",
                 f"unknown domain; allowed values: {', '.join(names)}")


def compose(overrides: Optional[List[str]] = None, config_name: str = "config") -> Config:
    """Compose ``conf/`` with Hydra overrides (for tests, benchmarks and notebooks).

    A composition is remembered for the process while no YAML under ``conf/`` changes
    (Hydra's composition takes ~0.4 s; tests and variant studies repeat many): every call
    returns its own copy."""
    key = (config_name, tuple(overrides or []), _conf_stamp())
    if key not in _COMPOSED:
        _COMPOSED[key] = _compose(list(key[1]), config_name)
    return copy.deepcopy(_COMPOSED[key][1])


def compose_more(overrides: List[str], extra: List[str]) -> Config:
    """``compose([*overrides, *extra])``, where ``extra`` only sets values.

    Hydra applies value overrides to the config after composing the defaults list, so
    ``extra`` applied to the composition of ``overrides`` gives the same config without a
    second composition (an experiment's variants: 47 of them took 40 s). An ``extra`` that
    selects a config group (or uses ``+``, ``~``, ``@``) is composed in full."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    parsed = OverridesParser.create().parse_overrides(list(extra))
    if not all(_sets_a_value(o) for o in parsed):
        return compose([*overrides, *extra])
    key = ("config", tuple(overrides) + ("|",) + tuple(extra), _conf_stamp())
    if key not in _COMPOSED:
        compose(list(overrides))  # remembered: its DictConfig below
        cfg = copy.deepcopy(_COMPOSED[("config", tuple(overrides), _conf_stamp())][0])
        ConfigLoaderImpl._apply_overrides_to_config(parsed, cfg)  # Hydra's own step
        _COMPOSED[key] = (cfg, to_object(cfg))
    return copy.deepcopy(_COMPOSED[key][1])


def _sets_a_value(override) -> bool:
    """A plain ``key=value`` of a key that is no config group (conf/<group>/)."""
    name = override.key_or_group
    return (not override.is_add() and not override.is_delete() and override.package is None
            and not override.is_sweep_override() and "/" not in name
            and not name.startswith("hydra") and not (CONF_DIR / name).is_dir())


# (config name, overrides, conf/ stamp) -> (composed DictConfig, validated Config)
_COMPOSED: Dict[tuple, tuple] = {}


def _conf_stamp() -> tuple:
    """What changes when a file under ``conf/`` is edited, added or removed."""
    stats = [p.stat() for p in CONF_DIR.rglob("*.yaml")]
    return len(stats), max(s.st_mtime_ns for s in stats), sum(s.st_size for s in stats)


def _compose(overrides: List[str], config_name: str) -> tuple:
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = hydra_compose(config_name=config_name, overrides=overrides)
    return cfg, to_object(cfg)


def load_terrain(name: str) -> TerrainConfig:
    """The validated terrain of ``conf/terrain/<name>.yaml``."""
    path = CONF_DIR / "terrain" / f"{name}.yaml"
    if not path.exists():
        known = known_terrains()
        raise ConfigError(f"terrain: unknown terrain {name!r}; allowed values: {', '.join(known)}")
    merged = OmegaConf.merge(OmegaConf.structured(TerrainConfig), OmegaConf.load(path))
    terrain = OmegaConf.to_object(merged)
    terrain.check()
    return terrain
