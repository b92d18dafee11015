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

from pipeline.enums import (ClearanceProfile, ConfigError, ContactMode,  # noqa: F401
                            FrictionFrame, GuessKind, ImpactContacts, OutputFormat, RowPolicy,
                            StairShape)

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


def _require(condition: bool, key: str, message: str) -> None:
    if not condition:
        raise ConfigError(f"{key}: {message}")


def _check_interval(key: str, interval: List[float], allow_equal: bool = True) -> None:
    _require(len(interval) == 2, key, f"expected [lower, upper], got {list(interval)}")
    lo, hi = float(interval[0]), float(interval[1])
    ok = lo <= hi if allow_equal else lo < hi
    _require(ok, key, f"lower bound {lo} must not exceed upper bound {hi} (reversed bounds)")


# ---- Robot ---------------------------------------------------------------------------
@dataclass
class SegmentConfig:
    """One segment as fractions of body height / mass (Winter, Table 4.1)."""

    length_frac: float = 0.0
    mass_frac: float = 0.0
    com_frac: float = 0.5  # from the proximal joint, fraction of segment length
    gyration_frac: float = 0.3  # radius of gyration about the COM / segment length


@dataclass
class RobotConfig:
    name: str = "amber3"
    height: float = 1.48  # m
    mass: float = 33.4  # kg
    gravity: float = 9.81  # m/s^2
    torso: SegmentConfig = field(default_factory=SegmentConfig)
    thigh: SegmentConfig = field(default_factory=SegmentConfig)
    shank: SegmentConfig = field(default_factory=SegmentConfig)
    foot: SegmentConfig = field(default_factory=SegmentConfig)
    ankle_height_frac: float = 0.039
    heel_frac: float = 0.25  # heel lies this fraction of foot length behind the ankle
    legs: List[str] = field(default_factory=lambda: ["A", "B"])
    hip_limits: List[float] = field(default_factory=lambda: [-1.2, 0.8])  # rad
    knee_limits: List[float] = field(default_factory=lambda: [0.0, 2.0])  # rad
    ankle_limits: List[float] = field(default_factory=lambda: [-0.8, 0.8])  # rad
    hip_torque: float = 80.0  # N m
    knee_torque: float = 80.0  # N m
    ankle_torque: float = 60.0  # N m
    joint_velocity: float = 10.0  # rad/s, |qdot| bound on every actuated joint
    # s, fastest 0 -> torque limit: |du/dt| <= limit / rise time (rows torque_rate); null: none
    torque_rise_time: Optional[float] = None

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


# ---- Terrain (eq. 16-17) -------------------------------------------------------------


@dataclass
class TerrainConfig:
    name: str = "flat"
    slope: float = 0.0  # alpha, rad; positive = upslope in walking direction
    stair_height: float = 0.0  # h, m; positive = stair ascent
    stair_w_back: float = -0.3  # m, x of the edge behind the stance tread
    stair_w_front: float = 0.2  # m, x of the edge in front of the stance tread
    stair_shape: StairShape = StairShape.smooth
    stair_smoothing: float = 0.005  # m, logistic width of a smoothed edge
    stair_envelope_shift: float = 8.0  # widths, stair_shape=envelope: 8 -> 0.03 % of h at the edge
    friction: float = 0.6  # Coulomb coefficient mu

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


# ---- Contact schedule (Fig. 2) -------------------------------------------------------


@dataclass
class DomainConfig:
    name: str = ""
    nodes: int = 21
    modes: Dict[str, ContactMode] = field(default_factory=dict)


@dataclass
class ScheduleConfig:
    name: str = "human4"
    contacts: List[str] = field(default_factory=list)
    domains: List[DomainConfig] = field(default_factory=list)
    # Relabelling at the end of the last domain, leg -> leg (eq. 8, matrix R).
    relabel: Dict[str, str] = field(default_factory=dict)


# ---- Formulation switches: each is one departure from (or interpretation of) the paper


@dataclass
class FormulationConfig:
    name: str = "robust"
    position_rows: RowPolicy = RowPolicy.once_per_span
    velocity_rows: RowPolicy = RowPolicy.every_node
    acceleration_rows: RowPolicy = RowPolicy.none
    # m/s^2, |J qddot + Jdot qdot| <= band at active nodes without an acceleration row, in the
    # last stage of a solve only (as robot.torque_rise_time); null: free there
    acceleration_band: Optional[float] = None
    energy_balance: bool = False  # rows energy_balance: eq. 1 integrated per domain (last stage)
    drop_boundary_duplicates: bool = True
    drop_flat_foot_redundancy: bool = True
    inactive_friction_row: str = "free"  # "equality" (eq. 14 as written) or "free"
    impact_contacts: ImpactContacts = ImpactContacts.all_active
    friction_frame: FrictionFrame = FrictionFrame.terrain
    dt_bounds: List[float] = field(default_factory=lambda: [0.005, 0.04])  # s per HS interval
    # s, bounds of each domain's duration T_n = (M_n - 1)/2 dt_n; when set they replace
    # dt_bounds, so that node counts are a pure discretization choice (null: dt_bounds)
    duration_bounds: Optional[List[float]] = None
    domain_duration_bounds: Dict[str, List[float]] = field(default_factory=dict)  # per domain
    torso_pitch: float = 0.15  # rad, |pitch| bound on flat ground (ramps: |alpha|)
    d_min: float = 0.2  # m, eq. 8 minimum COM travel per step
    min_speed: Optional[float] = 0.5  # m/s average speed over the step, null = none
    step_time: List[float] = field(default_factory=lambda: [0.0, math.inf])  # s
    clearance: float = 0.02  # m, swing clearance height (profile's maximum), 0 = none
    # where it holds: one node (clearance_domain, clearance_at), or along the whole swing of
    # the swing leg's heel and toe (sine, trapezoid; s = node index from the first inactive
    # node of the step to touch-down: a bound, not an expression of the durations)
    clearance_profile: ClearanceProfile = ClearanceProfile.node
    clearance_ramp: float = 0.25  # trapezoid: fraction of the swing to rise (and to fall)
    # stairs: Phi >= -sole_tolerance at sole_points evenly spaced points of each foot's sole
    # at every node (rows sole_clearance; 0 = off; never on flat ground and ramps, where the
    # heel and toe rows imply it): with terrain.stair_shape=envelope, no sole under a corner
    sole_points: int = 0
    sole_tolerance: float = 0.001  # m
    clearance_domain: str = "heel_off"
    clearance_at: float = 0.5  # fraction of that domain's nodes
    # rate: int ||qddot||^2 dt + sum ||du||^2 / h (shapes every gait); curvature: the same
    # weights on the second differences of qddot and u node to node, which vanish on smooth
    # gaits and penalise only the odd-even alternation that node-sampled power can exploit
    regulariser: str = "rate"
    reg_acceleration: float = 1e-4  # weight of int ||qddot||^2 dt
    reg_torque_rate: float = 1e-5  # weight of sum ||du||^2 / h
    # COT quadrature: 0 = |u qdot| slacks at the nodes, Simpson weights (eq. 10, the paper);
    # G > 0 = at G Gauss points of each interval's interpolants (not cheated node by node)
    cot_quadrature_points: int = 0
    # x every polish factor on this terrain (set in per_terrain): the same regulariser weights
    # are a 9x larger share of flat ground's 9x smaller COT than of a ramp's
    polish_reg_scale: float = 1.0
    scale_variables: bool = True  # NLP variables O(1): forces / m g, dt / 0.02 s, ...
    pin_origin: bool = True  # stance toe x = 0 at the first node (removes the shift invariance)
    # keys that differ on a terrain, {stair_down: {clearance: 0.02}}: Config.terrain_formulation
    per_terrain: Dict[str, Dict[str, Any]] = field(default_factory=dict)

    def check(self) -> None:
        _check_interval("formulation.dt_bounds", self.dt_bounds, allow_equal=False)
        _require(0 <= self.polish_reg_scale <= 1, "formulation.polish_reg_scale",
                 f"must be in [0, 1], got {self.polish_reg_scale}")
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
        _require(self.acceleration_band is None or self.acceleration_band > 0,
                 "formulation.acceleration_band", "must be > 0 m/s^2 or null")
        _require(0.0 <= self.clearance_at < 1.0, "formulation.clearance_at",
                 "must be in [0, 1): the last node of a domain is its guard")
        _require(self.clearance >= 0, "formulation.clearance", "must be >= 0 m (0 = none)")
        _require(0.0 < self.clearance_ramp <= 0.5, "formulation.clearance_ramp",
                 f"must be in (0, 0.5], got {self.clearance_ramp}")
        _require(self.d_min > 0, "formulation.d_min", f"must be > 0 m, got {self.d_min}")
        _require(0 <= self.cot_quadrature_points <= 8, "formulation.cot_quadrature_points",
                 f"must be 0 (nodes) or 1..8 Gauss points, got {self.cot_quadrature_points}")
        _require(self.regulariser in ("rate", "curvature"), "formulation.regulariser",
                 f"allowed values: rate, curvature; got {self.regulariser!r}")
        _require(self.reg_acceleration >= 0 and self.reg_torque_rate >= 0,
                 "formulation.reg_*", "weights must be >= 0")
        _require(self.min_speed is None or self.min_speed > 0, "formulation.min_speed",
                 "must be > 0 m/s or null")


# ---- Solver, guess, verification -----------------------------------------------------
BUILDS = ("sx", "mx", "mapped")
LINEAR_SOLVERS = ("mumps", "ma27", "ma57", "ma77", "ma86", "ma97", "spral")


@dataclass
class SolverConfig:
    name: str = "ipopt"
    linear_solver: str = "mumps"
    hsllib: Optional[str] = None  # path to libhsl.so / libcoinhsl.so for ma27/ma57
    tol: float = 1e-6
    constr_viol_tol: float = 1e-6
    max_iter: int = 3000
    max_wall_time: float = 600.0  # s, IPOPT's own limit
    print_level: int = 0
    mu_strategy: str = "monotone"
    # IPOPT's initial barrier parameter (its default 0.1). 1e-3 cuts the median iterations
    # from a random guess by ~30 % at the same verified rate (docs/benchmarks.md)
    mu_init: float = 1e-3
    # How the NLP is built and evaluated (docs/benchmarks.md, issue 6): "sx" one SX graph of
    # the whole NLP (default), "mx" the straightforward MX graph (the baseline of
    # bench/solve_speed.py), "mapped" MX with the node and collocation functions mapped.
    build: str = "sx"
    # Compile the NLP's derivatives to C (build=mapped only: gcc cannot take the whole SX
    # graph); cached in jit_cache (under paths.runs), keyed by a hash of the code.
    jit: bool = False
    jit_cache: str = ".jit-cache"
    jit_flags: List[str] = field(default_factory=lambda: ["-O1"])
    # Rows free at both ends (every formulation has the same rows) are not handed to IPOPT
    drop_free_rows: bool = True
    # IPOPT's expect_infeasible_problem heuristic: restoration sooner, left only after a
    # larger infeasibility reduction; from a random guess IPOPT otherwise spends ~250
    # iterations on tiny steps first (flat median 226 against 410, docs/benchmarks.md)
    expect_infeasible_problem: bool = True
    # glibc only: keep freed heap memory for reuse (mallopt M_MMAP_MAX = 0, 2 GiB trim
    # threshold), not mmap MUMPS's workspace at every factorization (docs/benchmarks.md)
    keep_freed_memory: bool = True
    extra: Dict[str, Any] = field(default_factory=dict)  # passed to IPOPT verbatim
    # Polish stage (issue 12): after a successful solve, IPOPT again from its primal-dual
    # solution, regulariser weights x polish_reg_factor; kept only if it verifies
    polish: bool = False
    polish_reg_factor: float = 1e-3
    polish_mu_init: float = 1e-6
    polish_max_iter: int = 500
    # the polish's Gauss points per interval (cot_quadrature_points of stage 2; 0: stage 1's)
    polish_quadrature_points: int = 8
    # the polish's acceleration_rows (null: stage 1's): once_per_domain removes the odd-even
    # mode that the regulariser hides in stage 1 and that comes back when it is reduced
    polish_acceleration_rows: Optional[RowPolicy] = RowPolicy.once_per_domain
    # the polish stage's regulariser (formulation.regulariser of stage 2; null: stage 1's)
    polish_regulariser: Optional[str] = None
    # further polish steps, each warm-started from the previous kept step with stage 1's
    # regulariser weights x this factor; the first step that fails or does not verify ends
    # the continuation and the last kept step stays (e.g. [0]: the COT alone, where it holds)
    polish_continuation: List[float] = field(default_factory=list)
    # IPOPT's compl_inf_tol in the polish (null: IPOPT's 1e-4, where both |power| slacks of a
    # Gauss point may stay above zero, +3 % COT at twice the nodes)
    polish_compl_inf_tol: Optional[float] = None
    # the polish's intervals per domain x this (pipeline.schedule.scaled_node_counts; 1: the
    # stage-1 mesh); the stage-1 gait is carried over on its interpolants, zero multipliers
    polish_nodes_factor: float = 1.0

    def check(self) -> None:
        _require(self.linear_solver in LINEAR_SOLVERS, "solver.linear_solver",
                 f"allowed values: {', '.join(LINEAR_SOLVERS)}; got {self.linear_solver!r}")
        _require(self.tol > 0, "solver.tol", "must be > 0")
        _require(self.constr_viol_tol > 0, "solver.constr_viol_tol", "must be > 0")
        _require(self.max_iter > 0, "solver.max_iter", "must be > 0")
        _require(self.max_wall_time > 0, "solver.max_wall_time", "must be > 0 s")
        _require(self.mu_init > 0, "solver.mu_init", f"must be > 0, got {self.mu_init}")
        _require(0 <= self.polish_reg_factor <= 1, "solver.polish_reg_factor",
                 f"must be in [0, 1], got {self.polish_reg_factor}")
        _require(all(0 <= k <= 1 for k in self.polish_continuation),
                 "solver.polish_continuation",
                 f"every factor must be in [0, 1], got {self.polish_continuation}")
        _require(self.polish_acceleration_rows is not RowPolicy.once_per_span,
                 "solver.polish_acceleration_rows",
                 "allowed values: null, none, once_per_domain, every_node")
        _require(0 <= self.polish_quadrature_points <= 8, "solver.polish_quadrature_points",
                 "must be 0 (as stage 1) or 1..8 Gauss points")
        _require(self.polish_compl_inf_tol is None or self.polish_compl_inf_tol > 0,
                 "solver.polish_compl_inf_tol",
                 f"must be > 0, got {self.polish_compl_inf_tol}")
        _require(self.polish_mu_init > 0 and self.polish_max_iter > 0, "solver.polish_mu_init",
                 "solver.polish_mu_init and solver.polish_max_iter must be > 0")
        _require(self.polish_nodes_factor > 0, "solver.polish_nodes_factor", "must be > 0")
        _require(self.build in BUILDS, "solver.build",
                 f"allowed values: {', '.join(BUILDS)}; got {self.build!r}")
        _require(not self.jit or self.build == "mapped", "solver.jit",
                 f"needs solver.build=mapped (got {self.build!r}): the whole-NLP SX or MX "
                 "graph generates C code too large to compile")


@dataclass
class GuessConfig:
    """Uniform ranges of the random initial guess, clipped to each variable's bounds.

    Keys are the variable blocks' spellings (:mod:`pipeline.names`): ``lam_t`` serves
    lam_tm and lam_tp, ``gam`` gam_t and gam_n, ``pow`` pow_pos and pow_neg, ``imp`` imp_n
    (and imp_t as [-hi, hi]). ``kind`` chooses how the ranges are used (:mod:`pipeline.guess`):
    ``uniform`` draws in them; ``bounds`` draws within each variable's own bounds and uses
    the ranges only where a bound is infinite; ``smooth`` draws ``knots`` values per domain in
    them and interpolates; ``perturbed`` adds ``noise`` x (range width) x N(0, 1) to the best
    verified gait of the run folder ``source`` on the same terrain.
    """

    name: str = "uniform"
    kind: GuessKind = GuessKind.uniform
    knots: int = 4  # smooth: random knots per domain (>= 2), PCHIP between them
    source: Optional[str] = None  # perturbed: a run folder holding a verified gait
    noise: float = 0.1  # perturbed: noise std as a fraction of each range's width
    base_x: List[float] = field(default_factory=lambda: [-0.3, 0.3])  # m
    base_z: List[float] = field(default_factory=lambda: [0.65, 0.8])  # m above the origin
    dq: List[float] = field(default_factory=lambda: [-1.0, 1.0])  # rad/s, m/s
    ddq: List[float] = field(default_factory=lambda: [-5.0, 5.0])  # rad/s^2, m/s^2
    u: List[float] = field(default_factory=lambda: [-20.0, 20.0])  # N m
    lam_n: List[float] = field(default_factory=lambda: [0.0, 1.0])  # x m g
    lam_t: List[float] = field(default_factory=lambda: [0.0, 0.1])  # x m g
    gam: List[float] = field(default_factory=lambda: [-0.5, 0.5])  # m/s
    pow: List[float] = field(default_factory=lambda: [0.0, 20.0])  # W
    imp: List[float] = field(default_factory=lambda: [0.0, 2.0])  # N s
    dt: List[float] = field(default_factory=lambda: [0.01, 0.04])  # s
    step: List[float] = field(default_factory=lambda: [0.2, 0.6])  # m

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

    defect: float = 1e-5  # Hermite-Simpson defects (rad, m, rad/s ...)
    dynamics: float = 1e-4  # N, N m residual of eq. 1
    contact_position: float = 2e-3  # m, |Phi| on active contacts and guards
    contact_velocity: float = 2e-2  # m/s on active contacts
    contact_acceleration: float = 1.0  # m/s^2 on active contacts (implied, see README)
    force: float = 1e-5  # N, sign / cone / zero-force violations
    impact: float = 1e-4  # N s, momentum residual of eq. 7
    periodic: float = 1e-5  # periodicity residual
    clearance: float = 1e-4  # m, penetration allowed for swing contacts
    energy: float = 1e-2  # |energy audit residual| / (m g d), dimensionless (COT units)
    energy_share: float = 1e-2  # the same residual / |work| of the step (the COT's accuracy)
    cot_agreement: float = 0.3  # |COT_integrated - COT_objective| / COT_integrated
    interpolation_points: int = 16  # per HS interval for integrated COT and energy audit
    # m, depth of heel, toe or sole into the exact terrain (eq. 17, unsmoothed) on the
    # Hermite interpolants; .inf = measured and stored (res_terrain_penetration), not gating
    penetration: float = math.inf
    penetration_points: int = 10  # samples per HS interval of the penetration check
    active_tol: float = 1e-5  # active: |multiplier| max(1, |b|) > tol, NLP units (pipeline.active)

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
    store_trajectories: bool = True
    dask_timeout_s: float = 30.0  # s to reach the scheduler, see a worker, check the workers
    # Test-only: these seeds kill their worker (SIGSEGV) / hang it, to exercise the crash
    # isolation and the watchdog (tests/test_run.py). Like all of sweep, not in the config hash.
    debug_crash_seeds: List[int] = field(default_factory=list)
    debug_hang_seeds: List[int] = field(default_factory=list)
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


# ---- Top level -----------------------------------------------------------------------
@dataclass
class PathsConfig:
    runs: str = "runs"


@dataclass
class Config:
    robot: RobotConfig = field(default_factory=RobotConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    formulation: FormulationConfig = field(default_factory=FormulationConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    guess: GuessConfig = field(default_factory=GuessConfig)
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    paths: PathsConfig = field(default_factory=PathsConfig)
    base_seed: int = 0
    seed: int = 0  # replicate index of a single solve
    nodes: Optional[List[int]] = None  # override the schedule's node counts
    output: OutputFormat = OutputFormat.text

    @property
    def terrain_formulation(self) -> FormulationConfig:
        """``formulation`` with ``formulation.per_terrain[terrain.name]`` merged in."""
        extra = self.formulation.per_terrain.get(self.terrain.name)
        return merge_formulation(self.formulation, extra) if extra else self.formulation


def merge_formulation(base: FormulationConfig, extra: Dict[str, Any]) -> FormulationConfig:
    """``base`` with the keys of ``extra`` replaced, type-checked (raises on a bad key)."""
    _require("per_terrain" not in extra, "formulation.per_terrain", "cannot be nested")
    merged = OmegaConf.merge(OmegaConf.structured(base), extra)
    return OmegaConf.to_object(merged)


def register_configs() -> None:
    """Register the schema so that every YAML file is type-checked against it."""
    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    for group, node in (("robot", RobotConfig), ("terrain", TerrainConfig),
                        ("schedule", ScheduleConfig), ("formulation", FormulationConfig),
                        ("solver", SolverConfig), ("guess", GuessConfig),
                        ("verify", VerifyConfig), ("sweep", SweepConfig)):
        cs.store(group=group, name=f"{group}_schema", node=node)


register_configs()
