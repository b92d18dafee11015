"""Robustness of a stored gait in MuJoCo: the walk again under each perturbation.

``python -m pipeline.validate ... robustness=true`` walks the gait once per entry of
``ValidateConfig.perturbations`` (torso mass +-10 %, friction 0.4, slope error +-1 deg, seeded
torque noise of 5 % of the limit; conf/validate.yaml can list others), one error at a
time, with the same controller and gains, and stores one row per walk in
``<run>/robustness/terrain=<t>/seed=<k>.parquet``. A slope error is not simulated on
stairs (their treads stay level). This answers what a hardware user asks before trying a
gait: how far from the model may the robot and the ground be?
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any, Dict, List

import numpy as np

from pipeline.config import TerrainConfig
from pipeline.robot import RobotGeometry
from pipeline.schedule import ContactSchedule
from pipeline.sim import applies, simulate
from pipeline.validate_config import Perturbation, ValidateConfig


def perturbation_columns(p: Perturbation, terrain: TerrainConfig) -> Dict[str, Any]:
    """What was simulated, as stored columns (the friction actually used, never null)."""
    return {"perturbation": p.name, "torso_mass_scale": p.torso_mass_scale,
            "friction_sim": p.friction_on(terrain),
            "slope_error_deg": p.slope_error, "torque_noise": p.torque_noise,
            "noise_seed": p.noise_seed}


def robustness_rows(geom: RobotGeometry, terrain: TerrainConfig, schedule: ContactSchedule,
                    traj: Dict[str, np.ndarray], vcfg: ValidateConfig,
                    cot_opt: float) -> List[Dict[str, Any]]:
    """One row per applicable perturbation of ``vcfg.perturbations``: steps walked, the
    fall's reason, simulated COT and the largest tracking RMS (rad)."""
    rows = []
    for p in vcfg.perturbations:
        if not applies(p, terrain):
            continue
        walk = simulate(geom, terrain, schedule, traj, replace(vcfg, perturbation=p))
        rows.append({**perturbation_columns(p, terrain),
                     "steps_requested": walk.steps_requested,
                     "steps_completed": walk.steps_completed,
                     "walked": walk.walked,
                     "fall_reason": walk.fall_reason, "cot_sim": walk.cot_sim,
                     "cot_opt": cot_opt, "rms_max": max(walk.rms.values()),
                     "sim_wall_s": walk.wall_s})
    return rows
