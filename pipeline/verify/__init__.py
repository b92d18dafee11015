"""Independent verification of a returned trajectory (numpy, not the NLP's functions).

"Converged" in this project means verified: IPOPT reports success *and* every residual
family below, recomputed from the stored trajectory with :class:`pipeline.npmodel.NumpyModel`
(geometric Jacobians, no automatic differentiation), is within the tolerances of
``verify.*`` (docs/config.md). The checks are physical, not formulation-specific: they hold for the
robust and the paper formulation alike (e.g. contact velocity is checked at every active
node even where the robust formulation imposes it only once per span, so drift is caught).

One ``check_<family>`` per residual family, named like the NLP rows it re-checks, in
the paper's order:

====================  ==========================================  ===================
family                re-checks                                   module
====================  ==========================================  ===================
collocation           eq. 3 (``collocation_mid/end``)             :mod:`.dynamics`
dynamics              eq. 1 / 4 (``dynamics``)                    :mod:`.dynamics`
contact_position      eq. 13, 15, 16 (``contact_position``)       :mod:`.contact`
contact_velocity      eq. 13 (``contact_velocity``), between nodes :mod:`.contact`
contact_acceleration  eq. 4 (``contact_acceleration``)            :mod:`.contact`
guard_velocity        eq. 15 (``contact_velocity`` of guards)     :mod:`.contact`
normal_force          eq. 13 (lambda_n >= 0)                      :mod:`.contact`
friction_cone         eq. 13 (``friction``)                       :mod:`.contact`
inactive_force        eq. 14, 15 (lambda = 0)                     :mod:`.contact`
swing_clearance       eq. 14 (Phi >= 0)                           :mod:`.contact`
impact_momentum       eq. 2, 7 (``impact_momentum``)              :mod:`.transitions`
impact_impulse        eq. 7 (impulse bounds)                      :mod:`.transitions`
impulse_friction      ``impulse_friction`` (impulse in the cone)  :mod:`.transitions`
boundary_continuity   ``boundary_q``                              :mod:`.transitions`
periodicity           eq. 8 (``periodic_q/shift/travel``)         :mod:`.transitions`
limits                variable bounds (Sec. V-A)                  :mod:`.dynamics`
energy                eq. 1 integrated, eq. 7 (no energy gain)    :mod:`.energy`
energy_share          eq. 1 integrated, per |work| of the step    :mod:`.energy`
terrain_penetration   eq. 16-17 exact, between nodes (sole too)   :mod:`.terrain`
====================  ==========================================  ===================
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, List, Tuple

import numpy as np

from pipeline.config import Config
from pipeline.robot import RobotGeometry
from pipeline.verify.contact import (SLIP_TAU, check_contact_acceleration,
                                     check_contact_position, check_contact_velocity,
                                     check_friction_cone, check_guard_velocity,
                                     check_inactive_force, check_normal_force,
                                     check_swing_clearance, contact_metrics)
from pipeline.verify.context import VerifyContext
from pipeline.verify.dynamics import check_collocation, check_dynamics, check_limits
from pipeline.verify.energy import check_energy, check_energy_share, energy_audit
from pipeline.verify.terrain import check_terrain_penetration
from pipeline.verify.transitions import (check_boundary_continuity, check_impact_impulse,
                                         check_impact_momentum, check_impulse_friction,
                                         check_periodicity, impact_loss,
                                         impulse_friction_ratio)

__all__ = ["CHECKS", "FAMILIES", "SLIP_TAU", "Verification", "VerifyContext",
           "verify_trajectory"]

Check = Callable[[VerifyContext], List[float]]

# residual family (the stored column res_<family>), its check, the tolerance attribute
# of VerifyConfig it must stay within
CHECKS: Tuple[Tuple[str, Check, str], ...] = (
    ("collocation", check_collocation, "defect"),
    ("dynamics", check_dynamics, "dynamics"),
    ("contact_position", check_contact_position, "contact_position"),
    ("contact_velocity", check_contact_velocity, "contact_velocity"),
    ("contact_acceleration", check_contact_acceleration, "contact_acceleration"),
    ("guard_velocity", check_guard_velocity, "contact_velocity"),
    ("normal_force", check_normal_force, "force"),
    ("friction_cone", check_friction_cone, "force"),
    ("inactive_force", check_inactive_force, "force"),
    ("swing_clearance", check_swing_clearance, "clearance"),
    ("impact_momentum", check_impact_momentum, "impact"),
    ("impact_impulse", check_impact_impulse, "force"),
    ("impulse_friction", check_impulse_friction, "impulse_friction"),
    ("boundary_continuity", check_boundary_continuity, "periodic"),
    ("periodicity", check_periodicity, "periodic"),
    ("limits", check_limits, "force"),
    ("energy", check_energy, "energy"),
    ("energy_share", check_energy_share, "energy_share"),
    ("terrain_penetration", check_terrain_penetration, "penetration"),
)

# residual family -> tolerance attribute of VerifyConfig
FAMILIES: Dict[str, str] = {family: tol for family, _, tol in CHECKS}


@dataclass
class Verification:
    residuals: Dict[str, float]  # worst residual per family (>= 0)
    passed: Dict[str, bool]
    metrics: Dict[str, float] = field(default_factory=dict)

    @property
    def verified(self) -> bool:
        return all(self.passed.values())

    @property
    def failed_families(self):
        return [k for k, ok in self.passed.items() if not ok]


def _worst(values) -> float:
    arr = np.asarray(values, dtype=float)
    return float(np.max(arr)) if arr.size else 0.0


def trajectory_metrics(ctx: VerifyContext) -> Dict[str, float]:
    """Work per domain (J), travel (m), integrated COT on both velocity interpolants, energy
    residual (per m g d), impact loss (J), the worst impulse's |Lambda_t| / mu Lambda_n,
    extreme contact forces and swing heights (see :func:`contact_metrics`)."""
    audit = energy_audit(ctx)
    metrics: Dict[str, float] = {f"work_domain{n + 1}": w for n, w in enumerate(audit.work)}
    metrics.update({"travel": ctx.travel, "cot_integrated": audit.abs_work / ctx.energy_scale,
                    # the same on the velocity cubic: the COT's dependence on the interpolant
                    "cot_integrated_velocity": audit.abs_work_velocity / ctx.energy_scale,
                    "energy_residual": audit.residual / ctx.energy_scale,
                    "impact_loss": impact_loss(ctx),
                    "max_impulse_friction_ratio": impulse_friction_ratio(ctx)})
    metrics.update(contact_metrics(ctx))
    return metrics


def verify_trajectory(cfg: Config, traj: Dict[str, np.ndarray],
                      geom: RobotGeometry | None = None) -> Verification:
    """Recompute every residual family of a trajectory (see :func:`pipeline.solve.solve`).

    ``traj`` holds node arrays ``q, dq, ddq, u, lam_n, lam_tm, lam_tp`` ([nodes x n]),
    ``imp_t, imp_n`` ([contacts x domains], impulse into each domain) and ``dt`` ([1 x
    domains], s per interval). Contacts are in the schedule's order.
    """
    ctx = VerifyContext.build(cfg, traj, geom)
    residuals = {family: _worst(check(ctx)) for family, check, _ in CHECKS}
    passed = {family: residuals[family] <= getattr(cfg.verify, tol) for family, _, tol in CHECKS}
    return Verification(residuals, passed, trajectory_metrics(ctx))
