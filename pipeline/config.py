"""Typed configuration schema (Hydra structured configs) and validation.

Every YAML file under ``conf/`` is merged onto these dataclasses, so a wrong type or an
unknown key fails when the config is composed. Checks that need more than types (odd node
counts, ordered bounds, schedule consistency) live in ``__post_init__`` and in
:func:`validate`, which runs before any CasADi object is built.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf  # noqa: F401

from omegaconf import MISSING

from pipeline.enums import (ClearanceProfile, ConfigError, ContactMode,  # noqa: F401
                            FrictionFrame, GuessKind, ImpactContacts, OutputFormat, RowPolicy,
                            StageStart, StairShape)
from pipeline.typed import replace_typed

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


def _require(condition: bool, key: str, message: str) -> None:
    if not condition:
        raise ConfigError(f"{key}: {message}")


def _check_interval(key: str, interval: List[float], allow_equal: bool = True) -> None:
    _require(len(interval) == 2, key, f"expected [lower, upper], got {list(interval)}")
    lo, hi = float(interval[0]), float(interval[1])
    ok = lo <= hi if allow_equal else lo < hi
    _require(ok, key, f"lower bound {lo} must not exceed upper bound {hi} (reversed bounds)")


# ---- Robot (YAML home: conf/robot/<name>.yaml holds every value; the schema types them) --
@dataclass
class SegmentConfig:
    """One segment as fractions of body height / mass (Winter, Table 4.1)."""

    length_frac: float = MISSING  # -, segment length / robot.height
    mass_frac: float = MISSING  # -, segment mass / robot.mass
    com_frac: float = MISSING  # -, COM from the proximal joint / segment length
    gyration_frac: float = MISSING  # -, radius of gyration about the COM / segment length


@dataclass
class RobotConfig:
    name: str = MISSING  # the robot's name (conf/robot/<name>.yaml)
    height: float = MISSING  # m, body height H
    mass: float = MISSING  # kg, body mass M
    gravity: float = MISSING  # m/s^2, gravitational acceleration
    torso: SegmentConfig = MISSING  # head-arms-trunk, hip -> shoulder
    thigh: SegmentConfig = MISSING  # hip -> knee
    shank: SegmentConfig = MISSING  # knee -> ankle
    foot: SegmentConfig = MISSING  # ankle -> toe; length_frac is the foot length / H
    ankle_height_frac: float = MISSING  # -, ankle above the sole / H
    heel_frac: float = MISSING  # -, heel contact behind the ankle / foot length
    legs: List[str] = MISSING  # the two legs' labels: stance leg of the step first
    hip_limits: List[float] = MISSING  # rad, [lower, upper] hip angle (negative: flexion)
    knee_limits: List[float] = MISSING  # rad, [lower, upper] knee angle (positive: flexion)
    ankle_limits: List[float] = MISSING  # rad, [lower, upper] ankle angle (positive: toe down)
    hip_torque: float = MISSING  # N m, |u| limit of the hips
    knee_torque: float = MISSING  # N m, |u| limit of the knees
    ankle_torque: float = MISSING  # N m, |u| limit of the ankles
    joint_velocity: float = MISSING  # rad/s, |qdot| bound on every actuated joint
    # s, fastest 0 -> torque limit: |du/dt| <= limit / rise time, in the stages whose rows
    # list torque_rate (method.stages[].rows), checked by the verifier; null: no limit
    torque_rise_time: Optional[float] = MISSING

    def check(self) -> None:
        _require(self.height > 0, "robot.height", f"must be > 0 m, got {self.height}")
        _require(self.mass > 0, "robot.mass", f"must be > 0 kg, got {self.mass}")
        for name in ("hip_limits", "knee_limits", "ankle_limits"):
            _check_interval(f"robot.{name}", getattr(self, name), allow_equal=False)
        for name in ("torso", "thigh", "shank", "foot"):
            seg = getattr(self, name)
            _require(seg.length_frac > 0 and seg.mass_frac > 0, f"robot.{name}",
                     "length_frac and mass_frac must be > 0")
        total = self.torso.mass_frac + 2 * (self.thigh.mass_frac + self.shank.mass_frac
                                            + self.foot.mass_frac)
        _require(abs(total - 1.0) < 1e-6, "robot", f"mass fractions sum to {total}, expected 1")
        _require(len(self.legs) == 2, "robot.legs", "a planar biped has exactly two legs")
        _require(self.torque_rise_time is None or self.torque_rise_time > 0,
                 "robot.torque_rise_time", f"must be > 0 s or null, got {self.torque_rise_time}")


# ---- Terrain (eq. 16-17); the schema holds flat ground, conf/terrain/ the departures --


@dataclass
class TerrainConfig:
    name: str = "flat"  # the terrain's name (conf/terrain/<name>.yaml)
    slope: float = 0.0  # rad, alpha; positive = upslope in the walking direction
    stair_height: float = 0.0  # m, h; positive = stair ascent, 0 = no stairs
    stair_w_back: float = -0.3  # m, x of the edge behind the stance tread
    stair_w_front: float = 0.2  # m, x of the edge in front of the stance tread
    # smooth: the logistic edges of eq. 17; envelope: the same shifted toward the lower tread,
    # never below the real stair; exact: the step function (verification only)
    stair_shape: StairShape = StairShape.smooth
    stair_smoothing: float = 0.005  # m, logistic width of a smoothed edge
    friction: float = 0.6  # -, Coulomb coefficient mu

    @property
    def is_stairs(self) -> bool:
        return self.stair_height != 0.0

    @property
    def tread(self) -> float:
        return self.stair_w_front - self.stair_w_back

    def check(self) -> None:
        _require(abs(self.slope) < 0.6, "terrain.slope", f"|alpha| must be < 0.6 rad, got {self.slope}")
        _require(self.friction > 0, "terrain.friction", f"must be > 0, got {self.friction}")
        _require(self.stair_w_front > self.stair_w_back, "terrain.stair_w_front",
                 "must be greater than terrain.stair_w_back")
        _require(self.stair_smoothing > 0, "terrain.stair_smoothing", "must be > 0 m")
        _require(self.stair_w_back < 0.0 < self.stair_w_front, "terrain.stair_w_back",
                 "the stance tread [stair_w_back, stair_w_front] must contain the origin x = 0 "
                 "(the stance toe)")
        _require(not (self.is_stairs and self.slope != 0.0), "terrain",
                 "stairs on a ramp are not supported: set slope or stair_height, not both")


# ---- Contact schedule (Fig. 2; YAML home: conf/schedule/<name>.yaml) -----------------


@dataclass
class DomainConfig:
    name: str = MISSING  # the domain's name (flat_foot, heel_off, ...)
    nodes: int = MISSING  # collocation nodes of the domain (odd: 2 per interval + 1)
    modes: Dict[str, ContactMode] = MISSING  # contact -> active, inactive or guard


@dataclass
class ScheduleConfig:
    name: str = MISSING  # the schedule's name (conf/schedule/<name>.yaml)
    contacts: List[str] = MISSING  # contact labels, <leg>_<heel|toe>
    domains: List[DomainConfig] = MISSING  # the contact domains of one step, in order
    relabel: Dict[str, str] = MISSING  # leg -> leg at the end of the step (eq. 8, matrix R)


# ---- Formulation: the schema holds the default (robust), conf/formulation/ the others ---


@dataclass
class FormulationConfig:
    name: str = "robust"  # the formulation's name (conf/formulation/<name>.yaml)
    # where Phi = 0 holds on an active contact: every_node (eq. 13), or once_per_span (at
    # the guard that starts its contact span: the rest is implied by the velocity rows)
    position_rows: RowPolicy = RowPolicy.once_per_span
    velocity_rows: RowPolicy = RowPolicy.every_node  # where gamma = J qdot = 0 (eq. 13)
    # where J qddot + Jdot qdot = 0 (eq. 4): none (implied up to discretization),
    # once_per_domain (the odd-even mode of Hermite-Simpson removed), every_node (eq. 4)
    acceleration_rows: RowPolicy = RowPolicy.none
    # m/s^2, |J qddot + Jdot qdot| <= band at active nodes without an acceleration row, in
    # the stages whose rows list acceleration_band (method.stages[].rows); null: free there
    acceleration_band: Optional[float] = 0.5
    drop_boundary_duplicates: bool = True  # rows a domain's first node repeats from the last
    drop_flat_foot_redundancy: bool = True  # heel + toe of one foot: toe tangential rows dropped
    inactive_friction_row: str = "free"  # equality (eq. 14 as written) or free (lambda = 0 by bounds)
    impact_contacts: ImpactContacts = ImpactContacts.all_active  # where impulses act (eq. 7)
    # |Lambda_t| <= mu Lambda_n on every impact impulse (rows impulse_friction); false: eq. 7
    impulse_friction: bool = False
    # m/s, -normal <= gamma_n <= 0, |gamma_t| <= tangential at touch-down (eq. 15); null: free
    touchdown_speed: Optional[List[float]] = None
    # N, lambda_n >= this on every active contact of a domain that ends in an impact (a
    # loaded stance foot until the touch-down); null: lambda_n >= 0 (eq. 13)
    stance_load: Optional[float] = None
    friction_frame: FrictionFrame = FrictionFrame.terrain  # friction cone's frame (eq. 13)
    dt_bounds: List[float] = field(default_factory=lambda: [0.005, 0.04])  # s per HS interval
    # s, bounds of each domain's duration T_n = (M_n - 1)/2 dt_n; when set they replace
    # dt_bounds, so that node counts are a pure discretization choice (null: dt_bounds)
    duration_bounds: Optional[List[float]] = field(default_factory=lambda: [0.01, 0.4])
    # s, {domain: [lower, upper]}: a domain's own duration bounds (replace duration_bounds)
    domain_duration_bounds: Dict[str, List[float]] = field(default_factory=dict)
    torso_pitch: float = 0.15  # rad, |pitch| bound on flat ground (ramps: |alpha|, Sec. V-A)
    d_min: float = 0.2  # m, minimum COM travel per step (eq. 8)
    min_speed: Optional[float] = 0.5  # m/s, average speed over the step; null: none
    step_time: List[float] = field(default_factory=lambda: [0.0, math.inf])  # s, step duration
    clearance: float = 0.01  # m, swing clearance height (the profile's top), 0 = none
    # node: Phi >= clearance at one node (clearance_domain, clearance_at); sine: Phi >=
    # clearance sin(pi s) along the whole swing of the swing heel and toe (s = node index
    # from the first inactive node of the step to touch-down, a bound)
    clearance_profile: ClearanceProfile = ClearanceProfile.sine
    clearance_domain: str = "heel_off"  # clearance_profile=node: the domain of the node
    clearance_at: float = 0.5  # -, clearance_profile=node: fraction of that domain's nodes
    # rate: int ||qddot||^2 dt + sum ||du||^2 / h (shapes every gait); curvature: the same
    # weights on the second differences of qddot and u node to node, which vanish on smooth
    # gaits and penalise only the odd-even alternation that node-sampled power can exploit
    regulariser: str = "rate"
    reg_acceleration: float = 1e-4  # -, weight of int ||qddot||^2 dt (x method.stages[].reg_factor)
    reg_torque_rate: float = 1e-5  # -, weight of sum ||du||^2 / h (x method.stages[].reg_factor)
    # COT quadrature: 0 = |u qdot| slacks at the nodes, Simpson weights (eq. 10, the paper);
    # G > 0 = at G Gauss points of each interval's interpolants (not cheated node by node)
    cot_quadrature_points: int = 0
    scale_variables: bool = True  # NLP variables O(1): forces / m g, dt / 0.02 s, ...
    pin_origin: bool = True  # stance toe x = 0 at the first node (removes the shift invariance)
    # {terrain: {key: value}}: formulation keys that differ on a terrain
    # (Config.terrain_formulation; conf/formulation/robust.yaml)
    per_terrain: Dict[str, Dict[str, Any]] = field(default_factory=dict)

    def check(self) -> None:
        _check_interval("formulation.dt_bounds", self.dt_bounds, allow_equal=False)
        _require(self.position_rows is not RowPolicy.none, "formulation.position_rows",
                 "allowed values: every_node, once_per_span")
        _require(self.velocity_rows is RowPolicy.every_node
                 or self.acceleration_rows is RowPolicy.every_node, "formulation.velocity_rows",
                 "velocity rows may be thinned (once_per_span, none) only with "
                 "formulation.acceleration_rows=every_node, else an active contact is free")
        _require(self.acceleration_rows is not RowPolicy.once_per_span,
                 "formulation.acceleration_rows",
                 "allowed values: every_node, once_per_domain, none")
        _require(self.position_rows is not RowPolicy.once_per_domain
                 and self.velocity_rows is not RowPolicy.once_per_domain,
                 "formulation.position_rows", "once_per_domain is for acceleration_rows only")
        _require(self.dt_bounds[0] > 0, "formulation.dt_bounds", "lower bound must be > 0 s")
        durations = {"formulation.duration_bounds": self.duration_bounds} if \
            self.duration_bounds is not None else {}
        durations.update({f"formulation.domain_duration_bounds.{k}": v
                          for k, v in self.domain_duration_bounds.items()})
        for key, interval in durations.items():
            _check_interval(key, interval, allow_equal=False)
            _require(interval[0] > 0, key, f"lower bound must be > 0 s, got {interval[0]}")
        _check_interval("formulation.step_time", self.step_time)
        _require(self.inactive_friction_row in ("equality", "free"),
                 "formulation.inactive_friction_row",
                 f"allowed values: equality, free; got {self.inactive_friction_row!r}")
        _require(self.torso_pitch > 0, "formulation.torso_pitch", "must be > 0 rad")
        _require((self.stance_load or 0) >= 0, "formulation.stance_load", "must be >= 0 N")
        _require(self.touchdown_speed is None or (len(self.touchdown_speed) == 2 and min(
            self.touchdown_speed) >= 0), "formulation.touchdown_speed", "[normal, tangential] >= 0")
        _require(self.acceleration_band is None or self.acceleration_band > 0,
                 "formulation.acceleration_band", "must be > 0 m/s^2 or null")
        _require(0.0 <= self.clearance_at < 1.0, "formulation.clearance_at",
                 "must be in [0, 1): the last node of a domain is its guard")
        _require(self.clearance >= 0, "formulation.clearance", "must be >= 0 m (0 = none)")
        _require(self.d_min > 0, "formulation.d_min", f"must be > 0 m, got {self.d_min}")
        _require(0 <= self.cot_quadrature_points <= 8, "formulation.cot_quadrature_points",
                 f"must be 0 (nodes) or 1..8 Gauss points, got {self.cot_quadrature_points}")
        _require(self.regulariser in ("rate", "curvature"), "formulation.regulariser",
                 f"allowed values: rate, curvature; got {self.regulariser!r}")
        _require(self.reg_acceleration >= 0 and self.reg_torque_rate >= 0,
                 "formulation.reg_*", "weights must be >= 0")
        _require(self.min_speed is None or self.min_speed > 0, "formulation.min_speed",
                 "must be > 0 m/s or null")


# ---- Solver: the schema holds IPOPT with MUMPS; conf/solver/ the other linear solvers ---
LINEAR_SOLVERS = ("mumps", "ma27", "ma57", "ma77", "ma86", "ma97", "spral")


@dataclass
class SolverConfig:
    name: str = "ipopt_mumps"  # the option's name (conf/solver/<name>.yaml)
    linear_solver: str = "mumps"  # IPOPT's linear solver: mumps ships with CasADi, HSL needs hsllib
    hsllib: Optional[str] = None  # path to libhsl.so / libcoinhsl.so for the HSL solvers
    tol: float = 1e-6  # -, IPOPT's tol (scaled NLP error)
    constr_viol_tol: float = 1e-6  # -, IPOPT's constr_viol_tol (scaled NLP units)
    max_iter: int = 3000  # -, IPOPT iterations per stage
    max_wall_time: float = 600.0  # s, IPOPT's own limit per stage
    print_level: int = 0  # -, IPOPT's print_level (0: silent, 5: the iteration log)
    mu_strategy: str = "monotone"  # IPOPT's barrier update: monotone or adaptive
    # -, IPOPT's initial barrier parameter (its default 0.1). 1e-3 cuts the median
    # iterations from a random guess by ~30 % at the same verified rate
    mu_init: float = 1e-3
    # IPOPT's expect_infeasible_problem heuristic: restoration sooner, left only after a
    # larger infeasibility reduction; from a random guess IPOPT otherwise spends ~250
    # iterations on tiny steps first (flat median 226 against 410)
    expect_infeasible_problem: bool = True
    # -, IPOPT's compl_inf_tol; null: IPOPT's 1e-4 (where both |power| slacks of a Gauss
    # point may stay above zero together)
    compl_inf_tol: Optional[float] = None
    extra: Dict[str, Any] = field(default_factory=dict)  # further IPOPT options, passed verbatim

    def check(self) -> None:
        _require(self.linear_solver in LINEAR_SOLVERS, "solver.linear_solver",
                 f"allowed values: {', '.join(LINEAR_SOLVERS)}; got {self.linear_solver!r}")
        _require(self.tol > 0, "solver.tol", "must be > 0")
        _require(self.constr_viol_tol > 0, "solver.constr_viol_tol", "must be > 0")
        _require(self.max_iter > 0, "solver.max_iter", "must be > 0")
        _require(self.max_wall_time > 0, "solver.max_wall_time", "must be > 0 s")
        _require(self.mu_init > 0, "solver.mu_init", f"must be > 0, got {self.mu_init}")
        _require(self.compl_inf_tol is None or self.compl_inf_tol > 0, "solver.compl_inf_tol",
                 f"must be > 0 or null, got {self.compl_inf_tol}")


# ---- Method: the solve's stages, in order (the schema holds the default, two stages) ----
STAGE_ROWS = ("torque_rate", "acceleration_band")  # optional row families a stage may impose


@dataclass
class StageConfig:
    """One stage of a solve: an IPOPT run on the NLP of ``formulation`` and ``solver`` with
    this stage's overrides, started from the random guess or from the last kept stage."""

    name: str = MISSING  # the stage's name (explore, polish, ...)
    # guess: from the random initial guess (the first stage); previous: from the last kept
    # stage's primal-dual solution (on another mesh its gait on the interpolants, zero
    # multipliers), with IPOPT's warm-start options
    start: StageStart = StageStart.previous
    nodes_factor: float = 1.0  # -, intervals per domain x this (pipeline.schedule.scaled_node_counts)
    reg_factor: float = 1.0  # -, x formulation.reg_acceleration and formulation.reg_torque_rate
    # -, x reg_factor: set per terrain (per_terrain), so that an override of reg_factor
    # still applies on every terrain, scaled
    reg_scale: float = 1.0
    # optional row families of this stage: torque_rate (robot.torque_rise_time),
    # acceleration_band (formulation.acceleration_band); absent: not imposed in this stage
    rows: List[str] = field(default_factory=list)
    # formulation keys in this stage; acceleration_rows is a minimum (a stage never thins
    # the contact-acceleration rows of its formulation)
    formulation: Dict[str, Any] = field(default_factory=dict)
    solver: Dict[str, Any] = field(default_factory=dict)  # solver keys in this stage
    # {terrain: {stage key: value}}: this stage's keys that differ on a terrain (they win
    # over the stage's own keys there)
    per_terrain: Dict[str, Dict[str, Any]] = field(default_factory=dict)

    def check(self, key: str) -> None:
        _require(bool(self.name), f"{key}.name", "every stage needs a name")
        _require(self.nodes_factor > 0, f"{key}.nodes_factor", "must be > 0")
        _require(self.reg_factor >= 0, f"{key}.reg_factor", "must be >= 0")
        _require(self.reg_scale >= 0, f"{key}.reg_scale", "must be >= 0")
        unknown = sorted(set(self.rows) - set(STAGE_ROWS))
        _require(not unknown, f"{key}.rows",
                 f"unknown row families {unknown}; allowed values: {', '.join(STAGE_ROWS)}")
        _require("per_terrain" not in self.formulation, f"{key}.formulation",
                 "per_terrain cannot be set by a stage")


def _two_stages() -> List[StageConfig]:
    """The default method. explore: the regularised COT from the random guess, power at
    the nodes. polish: every stage-1 gait again at twice the intervals, curvature
    regulariser x 1e-4 (x 0.5 on flat ground: its COT is ~9x smaller than a ramp's, so the
    same weights are ~9x its share), |power| at 8 Gauss points, one contact-acceleration
    row per contact and domain, complementarity to 1e-9, the torque-rate and acceleration-
    band rows; kept only if it verifies."""
    return [StageConfig(name="explore", start=StageStart.guess),
            StageConfig(name="polish", start=StageStart.previous, nodes_factor=2.0,
                        reg_factor=1e-4, rows=["torque_rate", "acceleration_band"],
                        formulation={"regulariser": "curvature", "cot_quadrature_points": 8,
                                     "acceleration_rows": "once_per_domain"},
                        solver={"mu_init": 1e-6, "max_iter": 3000, "compl_inf_tol": 1e-9,
                                "expect_infeasible_problem": False},
                        per_terrain={"flat": {"reg_scale": 0.5}})]


@dataclass
class MethodConfig:
    name: str = "two_stage"  # the method's name (conf/method/<name>.yaml)
    # the stages in order; the first starts from the random guess, each later one from the
    # last kept stage and is kept only if it succeeds and verifies (or nothing kept did)
    stages: List[StageConfig] = field(default_factory=_two_stages)

    def check(self) -> None:
        _require(len(self.stages) >= 1, "method.stages", "a method needs at least one stage")
        for i, stage in enumerate(self.stages):
            stage.check(f"method.stages.{i}")
        _require(self.stages[0].start is StageStart.guess, "method.stages.0.start",
                 "the first stage starts from the random guess (start: guess)")
        _require(all(s.start is StageStart.previous for s in self.stages[1:]),
                 "method.stages.start", "only the first stage starts from the guess")
        names = [s.name for s in self.stages]
        _require(len(set(names)) == len(names), "method.stages.name",
                 f"stage names must differ, got {names}")


@dataclass
class GuessConfig:
    """Uniform ranges of the random initial guess, clipped to each variable's bounds.

    Keys are the variable blocks' spellings (:mod:`pipeline.names`): ``lam_t`` serves
    lam_tm and lam_tp, ``gam`` gam_t and gam_n, ``pow`` pow_pos and pow_neg, ``imp`` imp_n
    (and imp_t as [-hi, hi]). ``kind`` chooses how the ranges are used (:mod:`pipeline.guess`):
    ``uniform`` draws in them; ``bounds`` draws within each variable's own bounds and uses
    the ranges only where a bound is infinite; ``smooth`` draws ``knots`` values per domain in
    them and interpolates; ``perturbed`` adds ``noise`` x (range width) x N(0, 1) to the best
    verified gait of the run folder ``source`` on the same terrain. The paper used MATLAB
    rand() without saying how it was scaled; these ranges avoid absurd values (10 s
    domains, 1000 N tangential forces) that send IPOPT into restoration.
    """

    name: str = "uniform"  # the option's name (conf/guess/<name>.yaml)
    kind: GuessKind = GuessKind.uniform  # uniform, bounds, smooth or perturbed
    knots: int = 4  # -, smooth: random knots per domain (>= 2), PCHIP between them
    source: Optional[str] = None  # perturbed: a run folder holding a verified gait
    noise: float = 0.1  # -, perturbed: noise std as a fraction of each range's width
    base_x: List[float] = field(default_factory=lambda: [-0.3, 0.3])  # m, hip x at every node
    base_z: List[float] = field(default_factory=lambda: [0.65, 0.8])  # m, hip height above the terrain
    dq: List[float] = field(default_factory=lambda: [-1.0, 1.0])  # rad/s, every qdot (m/s: base)
    ddq: List[float] = field(default_factory=lambda: [-5.0, 5.0])  # rad/s^2, every qddot (m/s^2: base)
    u: List[float] = field(default_factory=lambda: [-20.0, 20.0])  # N m, joint torques
    lam_n: List[float] = field(default_factory=lambda: [0.0, 1.0])  # x m g, normal forces
    lam_t: List[float] = field(default_factory=lambda: [0.0, 0.1])  # x m g, each of lambda^- and lambda^+
    gam: List[float] = field(default_factory=lambda: [-0.5, 0.5])  # m/s, gamma (gam_t and gam_n)
    pow: List[float] = field(default_factory=lambda: [0.0, 20.0])  # W, each |power| slack
    imp: List[float] = field(default_factory=lambda: [0.0, 2.0])  # N s, imp_n (imp_t in [-hi, hi])
    dt: List[float] = field(default_factory=lambda: [0.01, 0.04])  # s, per interval
    step: List[float] = field(default_factory=lambda: [0.2, 0.6])  # m, the step length d

    def check(self) -> None:
        for key in ("step", "base_x", "base_z", "dq", "ddq", "u", "lam_n", "lam_t", "gam", "pow",
                    "imp", "dt"):
            _check_interval(f"guess.{key}", getattr(self, key))
        _require(self.knots >= 2, "guess.knots", f"must be >= 2, got {self.knots}")
        _require(self.noise >= 0, "guess.noise", f"must be >= 0, got {self.noise}")
        _require(self.kind is not GuessKind.perturbed or bool(self.source), "guess.source",
                 "guess=perturbed needs a run folder holding a verified gait (guess.source=...)")


@dataclass
class VerifyConfig:
    """Tolerances of the independent verification (numpy, not the NLP's functions)."""

    defect: float = 1e-5  # rad, Hermite-Simpson defects (rad, m, rad/s, ...)
    dynamics: float = 1e-4  # N m, residual of eq. 1 (N for the base)
    contact_position: float = 2e-3  # m, |Phi| on active contacts and guards
    contact_velocity: float = 2e-2  # m/s, on active contacts, at nodes and between them
    # m/s^2, on active contacts: with velocity rows at every node the acceleration vanishes
    # only up to discretization (0.18 m/s^2 at [21,21,21,5], 0.30 at [11,11,11,5])
    contact_acceleration: float = 1.0
    force: float = 1e-5  # N, sign / cone / zero-force violations
    impact: float = 1e-4  # N s, momentum residual of eq. 7
    periodic: float = 1e-5  # -, periodicity residual (rad, m, rad/s)
    clearance: float = 1e-4  # m, penetration allowed for swing contacts at the nodes
    energy: float = 1e-2  # -, |energy audit residual| / (m g d) (COT units)
    # -, the same residual / |work| of the step: a COT is only as accurate as its gait's
    # energy balance (0.01 % for stage 1)
    energy_share: float = 1e-2
    cot_agreement: float = 0.3  # -, |COT_integrated - COT_objective| / COT_integrated (cot_consistent)
    interpolation_points: int = 16  # -, per HS interval for the integrated COT and energy audit
    # m, depth of heel or toe into the exact terrain (eq. 17, unsmoothed) on the Hermite
    # interpolants between the nodes (res_terrain_penetration); .inf: measured, not gating
    penetration: float = 0.002
    penetration_points: int = 10  # -, samples per HS interval of the penetration check
    # N s, |Lambda_t| - mu Lambda_n of the impact impulses (res_impulse_friction); .inf:
    # measured, not gating (formulation.impulse_friction off)
    impulse_friction: float = math.inf
    # -, active-bound report (pipeline.active): a bound or row is active where its IPOPT
    # multiplier |lam| max(1, |b|) > tol (NLP units; measured gap of the polish: 6e-6..1.3e-5)
    active_tol: float = 1e-5

    def check(self) -> None:
        for key, value in vars(self).items():
            _require(value > 0, f"verify.{key}", f"must be > 0, got {value}")
        _require(self.interpolation_points >= 2, "verify.interpolation_points", "must be >= 2")
        _require(self.penetration_points >= 2, "verify.penetration_points", "must be >= 2")


# ---- Sweep ---------------------------------------------------------------------------
BACKENDS = ("loky", "dask", "sequential")


@dataclass
class SweepConfig:
    name: str = "default"  # the run's folder under paths.runs
    terrains: List[str] = field(default_factory=list)  # empty: the selected terrain only
    seeds: int = 200  # replicates per terrain (seeds 0 .. seeds-1)
    seed_block: int = 0  # > 0: seeds 0..b-1 of every terrain, then b..2b-1, ... (0: by terrain)
    n_jobs: int = 2  # worker processes
    force: bool = False  # recompute seeds that already have a valid record
    backend: str = "loky"  # loky (one machine), dask (a dask.distributed cluster), sequential
    dask_address: Optional[str] = None  # scheduler address for backend=dask, e.g. tcp://host:8786
    watchdog_s: float = 60.0  # s a solve may run past solver.max_wall_time before it is killed
    store_trajectories: bool = True  # store each solve's trajectory beside its record
    # -, > 0: a later stage (the polish) from a first-stage solution within this of one
    # already polished in the run (largest difference of the scaled NLP vectors) is served
    # from the run folder's stage cache (record column polish_source); 0: every solve polishes
    # (the default polish ends up to 1.7 % apart from starts 1e-8 apart: docs/benchmarks.md)
    stage_cache_tol: float = 0.0
    dask_timeout_s: float = 30.0  # s to reach the scheduler, see a worker, check the workers
    # named variants [{name, overrides: [Hydra overrides]}]: one sub-run each (pipeline.run)
    variants: List[Dict[str, Any]] = field(default_factory=list)

    def check(self) -> None:
        _require(bool(self.name) and "/" not in self.name and not self.name.startswith("."),
                 "sweep.name", f"must be a plain folder name, got {self.name!r}")
        _require(self.seeds > 0, "sweep.seeds", f"must be > 0, got {self.seeds}")
        _require(self.seed_block >= 0, "sweep.seed_block", "must be >= 0 (0: terrain by terrain)")
        _require(self.n_jobs > 0, "sweep.n_jobs", f"must be > 0, got {self.n_jobs}")
        _require(self.backend in BACKENDS, "sweep.backend",
                 f"allowed values: {', '.join(BACKENDS)}; got {self.backend!r}")
        _require(self.backend != "dask" or bool(self.dask_address), "sweep.dask_address",
                 "backend=dask needs the address of a dask.distributed scheduler")
        _require(self.watchdog_s > 0, "sweep.watchdog_s", "must be > 0 s")
        _require(self.dask_timeout_s > 0, "sweep.dask_timeout_s", "must be > 0 s")
        _require(self.stage_cache_tol >= 0, "sweep.stage_cache_tol", "must be >= 0 (0: off)")


# ---- Top level -----------------------------------------------------------------------
@dataclass
class PathsConfig:
    runs: str = "runs"  # every output goes under this folder


@dataclass
class Config:
    robot: RobotConfig = field(default_factory=RobotConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    formulation: FormulationConfig = field(default_factory=FormulationConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    guess: GuessConfig = field(default_factory=GuessConfig)
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    method: MethodConfig = field(default_factory=MethodConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    paths: PathsConfig = field(default_factory=PathsConfig)
    base_seed: int = 0  # with (terrain, seed) it seeds the random initial guess
    seed: int = 0  # replicate index of a single solve
    nodes: Optional[List[int]] = None  # collocation nodes per domain; null: the schedule's own
    output: OutputFormat = OutputFormat.text  # text (key: value lines) or json

    @property
    def terrain_formulation(self) -> FormulationConfig:
        """``formulation`` with ``formulation.per_terrain[terrain.name]`` merged in."""
        extra = self.formulation.per_terrain.get(self.terrain.name)
        return merge_formulation(self.formulation, extra) if extra else self.formulation


def merge_formulation(base: FormulationConfig, extra: Dict[str, Any]) -> FormulationConfig:
    """``base`` with the keys of ``extra`` replaced, type-checked (raises on a bad key)."""
    _require("per_terrain" not in extra, "formulation.per_terrain", "cannot be nested")
    return replace_typed(base, extra)


def register_configs() -> None:
    """Register the schema so that every YAML file is type-checked against it."""
    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    for group, node in (("robot", RobotConfig), ("terrain", TerrainConfig),
                        ("schedule", ScheduleConfig), ("formulation", FormulationConfig),
                        ("solver", SolverConfig), ("guess", GuessConfig),
                        ("method", MethodConfig), ("sweep", SweepConfig)):
        cs.store(group=group, name=f"{group}_schema", node=node)


register_configs()
