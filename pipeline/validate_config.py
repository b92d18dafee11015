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
        self.terrain.check()


ConfigStore.instance().store(name="validate_schema", node=ValidateConfig)
