"""Typed schema of ``python -m pipeline.validate`` (conf/validate.yaml): a stored gait in MuJoCo.

Kept apart from :mod:`pipeline.config` (the schema of a solve and a sweep) because only the
MuJoCo replay (Sec. V-D) reads it; registered in Hydra's ConfigStore as ``validate_schema``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

from hydra.core.config_store import ConfigStore

from pipeline.config import TerrainConfig, _require
from pipeline.enums import OutputFormat


@dataclass
class Perturbation:
    """A model or environment error a gait should survive in MuJoCo (the robustness table).

    The defaults change nothing (the nominal walk). Applied to the simulation only, never
    to the optimized gait or its reference.
    """

    name: str = "nominal"
    torso_mass_scale: float = 1.0  # x the torso's mass and inertia
    friction: Optional[float] = None  # Coulomb mu of the simulated terrain; None: the gait's
    slope_error: float = 0.0  # deg, added to the simulated terrain's slope (not on stairs)
    torque_noise: float = 0.0  # std of an added torque, fraction of each joint's limit
    noise_hold: float = 0.01  # s, the noise is held constant over this interval
    noise_seed: int = 0

    def friction_on(self, terrain: TerrainConfig) -> float:
        """The Coulomb mu simulated on ``terrain`` under this perturbation."""
        return terrain.friction if self.friction is None else self.friction

    def check(self, key: str) -> None:
        _require(self.torso_mass_scale > 0, f"{key}.torso_mass_scale",
                 f"must be > 0, got {self.torso_mass_scale}")
        _require(self.friction is None or self.friction > 0, f"{key}.friction",
                 f"must be > 0 (or null: the gait's terrain), got {self.friction}")
        _require(abs(self.slope_error) < 10.0, f"{key}.slope_error",
                 f"must be within +-10 deg, got {self.slope_error}")
        _require(self.torque_noise >= 0, f"{key}.torque_noise",
                 f"must be >= 0 (fraction of the torque limit), got {self.torque_noise}")
        _require(self.noise_hold > 0, f"{key}.noise_hold", f"must be > 0 s, got {self.noise_hold}")


def _robustness_table() -> List[Perturbation]:
    """What a hardware user asks before trying a gait (issue 13): mass, friction, slope,
    torque errors, one at a time."""
    return [Perturbation("torso mass +10 %", torso_mass_scale=1.1),
            Perturbation("torso mass -10 %", torso_mass_scale=0.9),
            Perturbation("friction 0.4", friction=0.4),
            Perturbation("slope +1 deg", slope_error=1.0),
            Perturbation("slope -1 deg", slope_error=-1.0),
            *[Perturbation(f"torque noise 5 % (seed {k})", torque_noise=0.05, noise_seed=k)
              for k in range(3)]]


@dataclass
class ValidateConfig:
    """``python -m pipeline.validate``: replay a stored gait in MuJoCo (conf/validate.yaml)."""

    run: str = "runs/validation"  # a stored sweep (python -m pipeline.run)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)  # conf/terrain/ by name
    seed: Optional[int] = None  # None: the best verified solve of the terrain
    steps: int = 20  # consecutive steps to walk
    # PD gains per joint [hip, knee, ankle], the same for both legs (N m/rad, N m s/rad)
    kp: List[float] = field(default_factory=lambda: [3000.0, 3000.0, 1000.0])
    kd: List[float] = field(default_factory=lambda: [60.0, 60.0, 20.0])
    timestep: float = 0.0005  # s, MuJoCo's
    solref: List[float] = field(default_factory=lambda: [0.004, 1.0])  # contact (s, ratio)
    contact_radius: float = 0.005  # m, heel and toe spheres
    contact_distance: float = 1e-4  # m, a contact counts as touching below this distance
    contact_debounce: float = 0.005  # s, a touchdown/lift-off must persist this long
    # the phase clock's own: a guard contact ends its domain once down this long (0: at the
    # first sample; the contact log above keeps its debounce)
    touchdown_debounce: float = 0.0  # s
    impact_window: float = 0.02  # s, before/after an impact: impact-invariant velocity error
    reference_blend: float = 0.02  # s, a switch of the reference's domain fades over this
    event_window: float = 0.03  # s, an event this soon after a step's end belongs to it
    hold_timeout: float = 0.1  # s, longest hold of the pre-impact reference (late contact)
    min_domain_fraction: float = 0.3  # an impact is accepted after this part of its domain
    fall_hip_fraction: float = 0.6  # fall: hip above ground below this x its start height
    fall_pitch: float = 0.8  # rad, fall: |torso pitch| beyond this
    max_time_factor: float = 1.5  # simulate at most steps x period x this
    # collocation accuracy: a one-interval integration error above these is flagged
    drift_q: float = 1e-3  # rad or m
    drift_dq: float = 5e-2  # rad/s or m/s
    drift_rtol: float = 1e-9  # solve_ivp tolerances of the drift check
    gif: bool = True
    gif_steps: int = 4  # steps rendered into the GIF
    gif_fps: float = 25.0
    gif_width: int = 480
    gif_height: int = 320
    output: OutputFormat = OutputFormat.text
    perturbation: Perturbation = field(default_factory=Perturbation)  # of the walk itself
    # robustness=true: after the walk, walk again under each of these (stored apart)
    robustness: bool = False
    perturbations: List[Perturbation] = field(default_factory=_robustness_table)

    def check(self) -> None:
        _require(self.steps > 0, "steps", f"must be > 0, got {self.steps}")
        _require(self.seed is None or self.seed >= 0, "seed", f"must be >= 0, got {self.seed}")
        for key in ("kp", "kd"):
            v = getattr(self, key)
            _require(len(v) == 3 and all(g >= 0 for g in v), key,
                     f"needs three gains >= 0 [hip, knee, ankle], got {list(v)}")
        _require(len(self.solref) == 2 and self.solref[0] >= 2 * self.timestep, "solref",
                 f"needs [time constant >= 2 x timestep, damping ratio], got {list(self.solref)}")
        for key in ("timestep", "contact_radius", "contact_distance", "hold_timeout",
                    "fall_hip_fraction", "fall_pitch", "max_time_factor", "drift_q",
                    "drift_dq", "drift_rtol", "gif_fps"):
            _require(getattr(self, key) > 0, key, f"must be > 0, got {getattr(self, key)}")
        for key in ("touchdown_debounce", "impact_window", "reference_blend"):
            _require(getattr(self, key) >= 0, key, f"must be >= 0 s, got {getattr(self, key)}")
        self.terrain.check()
        self.perturbation.check("perturbation")
        _require(not (self.terrain.is_stairs and self.perturbation.slope_error != 0.0),
                 "perturbation.slope_error", "a slope error is not simulated on stairs "
                 "(their treads stay level)")
        for k, p in enumerate(self.perturbations):
            p.check(f"perturbations[{k}]")


ConfigStore.instance().store(name="validate_schema", node=ValidateConfig)
