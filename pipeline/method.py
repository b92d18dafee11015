"""The solve's method as data: ``method.stages`` resolved into one NLP configuration each.

A method is a list of stages (:class:`pipeline.config.StageConfig`). Stage ``i`` of a run
is the run's configuration with that stage's overrides applied, in this order: the
terrain's formulation keys (``formulation.per_terrain``), the stage's own keys on this
terrain (``stages[i].per_terrain``), its formulation and solver keys, its regulariser
factor (``reg_factor`` x ``reg_scale``), and its node counts (``nodes_factor`` x the intervals of ``nodes``). What the stage
imposes beyond the formulation is its ``rows``. Nothing else decides what a stage is:
:func:`pipeline.nlp.build_problem` reads :class:`Stage` and :mod:`pipeline.solve` runs the
stages in order.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import FrozenSet, List

from pipeline.config import (Config, ConfigError, RowPolicy, StageConfig, StageStart,
                             merge_formulation, replace_typed)
from pipeline.schedule import scaled_node_counts


# contact-acceleration rows, fewest first: a stage's ``formulation.acceleration_rows`` is a
# minimum, so that a stage adds rows to a formulation but never removes the ones it imposes
# (formulation=paper keeps eq. 4 at every node; with velocity rows thinned it must)
ACCELERATION_ROWS = (RowPolicy.none, RowPolicy.once_per_domain, RowPolicy.every_node)


@dataclass(frozen=True)
class Stage:
    """One resolved stage: its index and name, where it starts, its NLP's configuration
    (``cfg``: ``method`` reduced to this stage alone, its overrides applied) and the optional row families it
    imposes (``rows``, of :data:`pipeline.config.STAGE_ROWS`)."""

    index: int
    name: str
    start: StageStart
    cfg: Config
    rows: FrozenSet[str]

    @property
    def warm(self) -> bool:
        """Starts from a previous stage's primal-dual solution (IPOPT's warm start)."""
        return self.start is StageStart.previous


def stage_spec(cfg: Config, index: int) -> StageConfig:
    """``method.stages[index]`` with its keys for ``cfg``'s terrain merged in."""
    spec = cfg.method.stages[index]
    extra = spec.per_terrain.get(cfg.terrain.name)
    if not extra:
        return spec
    try:
        return replace_typed(spec, extra)
    except Exception as exc:  # omegaconf names the key within the stage
        raise ConfigError(f"method.stages.{index}.per_terrain.{cfg.terrain.name}: {exc}") from exc


def resolve_stage(cfg: Config, index: int, scale_nodes: bool = True) -> Stage:
    """Stage ``index`` of ``cfg``'s method (see the module docstring).

    Parameters
    ----------
    cfg : the run's configuration (``method`` lists every stage)
    index : the stage, 0 = the first (from the random guess)
    scale_nodes : apply the stage's ``nodes_factor`` (False: the stage on ``cfg``'s own
        node counts, e.g. to polish a stored gait on its mesh)
    """
    spec = stage_spec(cfg, index)
    base = cfg.terrain_formulation
    f = merge_formulation(base, dict(spec.formulation))
    rank = ACCELERATION_ROWS.index
    if rank(f.acceleration_rows) < rank(base.acceleration_rows):  # never thinned
        f = dataclasses.replace(f, acceleration_rows=base.acceleration_rows)
    k = spec.reg_factor * spec.reg_scale
    f = dataclasses.replace(f, reg_acceleration=k * f.reg_acceleration,
                            reg_torque_rate=k * f.reg_torque_rate, per_terrain={})
    solver = replace_typed(cfg.solver, dict(spec.solver))
    nodes = cfg.nodes or [d.nodes for d in cfg.schedule.domains]
    if scale_nodes and spec.nodes_factor != 1:
        nodes = scaled_node_counts(nodes, spec.nodes_factor)
    # its overrides consumed: resolving stage 0 of the stage's own cfg gives the same stage
    done = StageConfig(name=spec.name, start=spec.start, rows=list(spec.rows))
    method = dataclasses.replace(cfg.method, stages=[done])
    scfg = dataclasses.replace(cfg, formulation=f, solver=solver, nodes=list(nodes),
                               method=method)
    return Stage(index, spec.name, spec.start, scfg, frozenset(spec.rows))


def stage_names(cfg: Config) -> List[str]:
    """The names of the method's stages, in order."""
    return [s.name for s in cfg.method.stages]
