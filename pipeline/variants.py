"""An experiment's named variants: override sets as data, composed and checked before any solve.

An experiment config lists its variants under ``sweep.variants``, each a folder name and a list
of Hydra override strings::

    sweep:
      variants:
        - {name: v0.30, overrides: ["formulation.min_speed=0.3"]}
        - {name: v0.40, overrides: ["formulation.min_speed=0.4"]}

Every variant's config is composed by Hydra (:func:`pipeline.compose.compose`) from the
experiment's own overrides followed by the variant's, and validated like any run; a bad
override in any variant raises :class:`ConfigError` ``sweep.variants[<name>] (<overrides>):
<key>: <message>`` before the first solve of the first variant. :func:`pipeline.run.run_variants`
then runs each as a sweep of its own in ``<paths.runs>/<sweep.name>/<name>/``.
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import List, Mapping, Optional, Sequence, Tuple

from pipeline import store
from pipeline.compose import compose, compose_more, load_terrain
from pipeline.config import Config, ConfigError, GuessKind, TerrainConfig, _require
from pipeline.provenance import config_hash

# folder names a variant may not take: they are the parts of a run folder itself
RESERVED = (store.RECORDS, store.TRAJECTORIES, store.VALIDATION, store.VALIDATION_SERIES,
            store.ROBUSTNESS)


@dataclasses.dataclass
class Variant:
    """One variant: its folder name, its own overrides and its composed, validated config."""

    name: str
    overrides: List[str]
    cfg: Config  # with sweep.variants emptied: a variant is one plain sweep


def compose_anywhere(overrides: Sequence[str], extra: Sequence[str] = ()) -> Config:
    """:func:`pipeline.compose.compose` of ``[*overrides, *extra]``
    (:func:`pipeline.compose.compose_more`), also inside a running ``@hydra.main`` app.

    Hydra allows one initialised config search at a time; the app's is set aside while
    composing and restored afterwards. Hydra's and OmegaConf's errors (an unknown key, a bad
    value, a missing config group option) become :class:`ConfigError` with their message.
    """
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from hydra.initialize import get_gh_backup, restore_gh_from_backup
    from omegaconf.errors import OmegaConfBaseException

    backup = get_gh_backup() if GlobalHydra.instance().is_initialized() else None
    GlobalHydra.instance().clear()
    try:
        return compose_more(list(overrides), list(extra))
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(" ".join(str(exc).split())) from None
    finally:
        if backup is not None:
            restore_gh_from_backup(backup)


def terrains_of(cfg: Config) -> List[TerrainConfig]:
    """The terrains a sweep runs: ``sweep.terrains``, or the selected terrain."""
    names = list(cfg.sweep.terrains) or [cfg.terrain.name]
    return [load_terrain(n) if n != cfg.terrain.name else cfg.terrain for n in names]


def one_configuration(run_dir: Path, terrain: str, config_hash: str, valid: Mapping) -> None:
    """Refuse to resume another configuration's results: a run folder holds one.

    ``valid``: :func:`pipeline.store.scan`'s valid records of ``run_dir``.
    """
    # the files scan() validated, one column each: not a second read of the whole run
    hashes = store.config_hashes(p for (t, _), p in valid.items() if t == terrain)
    if hashes - {config_hash}:
        raise ConfigError(
            f"sweep.name: {run_dir} already holds {terrain} results of another configuration "
            f"(config_hash {sorted(hashes - {config_hash})} vs {config_hash}); choose "
            "another sweep.name, or sweep.force=true to replace them")


def check_solver(cfg: Config) -> None:
    """An HSL linear solver must load (checked once, before any solve)."""
    if cfg.solver.linear_solver != "mumps":
        from pipeline.solve import check_linear_solver

        check_linear_solver(cfg.solver)


def _spec(i: int, spec) -> Tuple[str, List[str]]:
    """(name, overrides) of the i-th entry of ``sweep.variants``, its shape checked."""
    spec = dict(spec) if isinstance(spec, Mapping) else {}
    name, extra = spec.get("name"), spec.get("overrides", [])
    plain = isinstance(name, str) and bool(name) and "/" not in name \
        and not name.startswith(".") and name not in RESERVED
    _require(set(spec) <= {"name", "overrides"} and plain and isinstance(extra, (list, tuple))
             and all(isinstance(o, str) for o in extra), f"sweep.variants[{i}]",
             "expected {name: <plain folder name>, overrides: [<key=value>, ...]} (a name "
             f"other than {', '.join(RESERVED)}), got {spec or None}")
    return name, list(extra)


def compose_variant(base: Config, overrides: Sequence[str], name: str,
                    extra: Sequence[str]) -> Variant:
    """The variant ``name``: ``overrides`` then ``extra`` composed and validated.

    Raises
    ------
    ConfigError
        ``sweep.variants[<name>] (<extra>): <key>: <message>`` for a bad override, an
        invalid config, an HSL solver that does not load, a variant that moves its folder
        (sets ``sweep.name`` or ``paths.runs``), or a folder that holds results of another
        configuration (:func:`one_configuration`; not with ``sweep.force``).
    """
    try:
        cfg = compose_anywhere(overrides, extra)
        _require((cfg.sweep.name, cfg.paths.runs) == (base.sweep.name, base.paths.runs),
                 "sweep.name", "a variant runs inside the experiment's folder: it may not "
                 "set sweep.name or paths.runs")
        check_solver(cfg)
        run_dir = Path(cfg.paths.runs) / cfg.sweep.name / name
        valid = store.scan(run_dir)[0] if not cfg.sweep.force else {}
        for terrain in terrains_of(cfg):  # the folder's configuration, before any solve
            tcfg = dataclasses.replace(cfg, terrain=terrain)
            one_configuration(run_dir, terrain.name, config_hash(tcfg), valid)
    except ConfigError as exc:
        raise ConfigError(f"sweep.variants[{name}] ({' '.join(extra)}): {exc}") from None
    return Variant(name, list(extra), dataclasses.replace(
        cfg, sweep=dataclasses.replace(cfg.sweep, variants=[])))


def check_sources(base: Config, variants: Sequence[Variant]) -> None:
    """``guess=perturbed`` variants: their source gaits exist, before any solve.

    A source that is the folder of an earlier variant of the same experiment is produced by
    the experiment itself; :func:`pipeline.run.run` checks it again right before its solves.
    """
    from pipeline.guess import check_source  # CasADi: only when an experiment runs

    root = (Path(base.paths.runs) / base.sweep.name).resolve()
    for i, v in enumerate(variants):
        source = v.cfg.guess.source
        earlier = {(root / w.name) for w in variants[:i]}
        if v.cfg.guess.kind is not GuessKind.perturbed or Path(str(source)).resolve() in earlier:
            continue
        try:
            check_source(v.cfg, [t.name for t in terrains_of(v.cfg)])
        except ConfigError as exc:
            raise ConfigError(f"sweep.variants[{v.name}] ({' '.join(v.overrides)}): {exc}") \
                from None


def compose_variants(overrides: Sequence[str],
                     variants: Optional[Sequence[Mapping]] = None) -> Tuple[Config, List[Variant]]:
    """The experiment's config and every variant's, all validated (nothing is solved).

    Parameters
    ----------
    overrides : sequence of str
        The experiment's Hydra overrides, e.g. ``["experiment=speed", "sweep.seeds=4"]``.
    variants : sequence of {name, overrides}, optional
        Default: the composed ``sweep.variants``. Names must be plain folder names, unique.

    Returns
    -------
    base : Config
        The experiment's config (without any variant's overrides).
    variants : list of Variant
        In the given order.
    """
    base = compose_anywhere(overrides)
    specs = [_spec(i, v) for i, v in
             enumerate(base.sweep.variants if variants is None else variants)]
    _require(bool(specs), "sweep.variants", "no variants given")
    names = [n for n, _ in specs]
    _require(len(set(names)) == len(names), "sweep.variants", f"names repeat: {names}")
    out = [compose_variant(base, overrides, n, extra) for n, extra in specs]
    check_sources(base, out)
    hashes = {}
    for v in out:  # the default terrain's hash: enough to spot two identical variants
        hashes.setdefault(config_hash(v.cfg), []).append(v.name)
    for same in (group for group in hashes.values() if len(group) > 1):
        print(f"warning: variants {same} compose the same solve configuration",
              file=sys.stderr)
    return base, out
