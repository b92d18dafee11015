"""Walking tiles (the paper's Fig. 4 and 5): the best verified gait per terrain as stick figures.

    python -m analysis.tiles --run runs/table2 --out runs/table2/analysis
    python -m analysis.tiles --run runs/table2 --out runs/table2/analysis --gif  # animation

For every terrain of a stored sweep, the verified solve of lowest COT (the one Table II
reports) is drawn at several instants of its step, side by side, over the terrain profile
(ramps and stair edges visible), in world coordinates (m, equal aspect). Leg A is the stance
leg of the step and leg B the swing leg (it lands at heel strike), in different colours; contact
points that carry load (normal force > 1 % of the robot's weight) are marked, and the paths
of the swing toe and of the hip over the whole step are drawn faintly in every tile.

:func:`walking_gif` animates several consecutive steps of one such gait (the stored periodic
step repeated, shifted along the terrain, legs coloured by physical leg) as a GIF played at
real speed.

Only stored trajectories are read (``pipeline.store.load_trajectories``); nothing is
re-solved. The geometry is rebuilt from the record's configuration.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.animation import PillowWriter  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from analysis.common import (load_run, run_parser,   # noqa: E402
    best_record,
    best_solves,
    record_config,
    terrain_label,
    terrain_order,
    verified_mask,
)
from pipeline.config import TerrainConfig  # noqa: E402
from pipeline.npmodel import NumpyModel  # noqa: E402
from pipeline.robot import build_geometry  # noqa: E402
from pipeline.store import load_records, load_trajectories, trajectory_arrays  # noqa: E402
from pipeline.terrain import ground_height, periodic_shift  # noqa: E402

N_SNAPSHOTS = 6
LOAD_FRACTION = 0.01  # a contact is drawn as loaded above this fraction of m g
COLOURS = {"A": "tab:blue", "B": "tab:orange", "torso": "0.1", "ground": "0.55"}


def snapshot_nodes(t: np.ndarray, node: np.ndarray, n: int = N_SNAPSHOTS) -> List[int]:
    """Node indices of the tiles: every domain start, the last node, then evenly in time.

    The first node of each domain (the contact events: lift-off of the stance heel, heel
    strike, toe strike) and the last node of the step are always drawn when ``n`` allows;
    the remaining tiles go, one at a time, to the node farthest in time from those already
    chosen. With ``n`` smaller than the number of events, ``n`` instants evenly spaced over
    the step are used instead.

    Parameters
    ----------
    t : numpy.ndarray
        Node times (s) in node order (a domain boundary appears twice, at the same time:
        the last node of one domain and node 0 of the next).
    node : numpy.ndarray
        Node index within its domain (0 at a domain start), same length as ``t``.
    n : int
        Number of tiles, >= 2.

    Returns
    -------
    list of int
        Distinct node indices in time order, with distinct times.
    """
    t = np.asarray(t, dtype=float)
    node = np.asarray(node)
    n = max(int(n), 2)
    events = [int(k) for k in np.flatnonzero(node == 0)] + [len(t) - 1]
    if len(events) <= n:
        picks = events
    else:
        picks = [int(np.argmin(np.abs(t - x))) for x in np.linspace(t[0], t[-1], n)]
    picks = sorted(set(picks), key=lambda k: (t[k], k))
    # drop a second node at an instant already drawn (keep the domain start)
    unique: List[int] = []
    for k in picks:
        if not unique or t[k] > t[unique[-1]] + 1e-9:
            unique.append(k)
    picks = unique
    candidates = [k for k in range(len(t)) if node[k] != 0 or k == 0]
    while len(picks) < n:
        chosen = np.array([t[k] for k in picks])
        gaps = [(np.min(np.abs(chosen - t[k])), k) for k in candidates if k not in picks]
        if not gaps:
            break
        gap, k = max(gaps)
        if gap <= 1e-9:
            break
        picks = sorted(picks + [k], key=lambda j: t[j])
    return picks


def _leg(points: Dict[str, np.ndarray], leg: str) -> np.ndarray:
    # hip -> knee -> ankle -> heel -> toe -> ankle: the foot as a closed triangle
    names = [f"thigh_{leg}", f"shank_{leg}", f"foot_{leg}", f"{leg}_heel", f"{leg}_toe",
             f"foot_{leg}"]
    return np.array([points[n] for n in names])


class Gait:
    """One stored gait (normally the best of its terrain), with its drawing geometry.

    Parameters
    ----------
    run_dir : path-like
        The run directory (the trajectory is read with ``load_trajectories``).
    record : pandas.Series
        The solve's record (``terrain`` and ``seed`` select the trajectory; its
        configuration gives the geometry, see :func:`analysis.common.record_config`).

    Attributes
    ----------
    frame : pandas.DataFrame
        The stored long trajectory table, in node order.
    arrays : dict of str to numpy.ndarray
        ``trajectory_arrays(frame)``.
    cfg, geom, model
        Configuration, robot geometry and numpy model of the solve.
    t : numpy.ndarray
        Node times (s).
    points : list of dict
        Per node, the model's named points (x, z) (m).
    com : numpy.ndarray
        Centre of mass per node, [nodes x 2] (m).
    loaded : dict of str to numpy.ndarray
        Per contact, nodes whose normal force exceeds ``LOAD_FRACTION`` of m g.

    Raises
    ------
    FileNotFoundError
        If the run holds no valid trajectory for the solve.
    """

    def __init__(self, run_dir: Path, record: pd.Series):
        self.record = record
        self.terrain = str(record["terrain"])
        self.cfg = record_config(record)
        self.geom = build_geometry(self.cfg.robot)
        self.model = NumpyModel(self.geom)
        df = load_trajectories(run_dir, terrain=self.terrain, seeds=[int(record["seed"])])
        if df.empty:
            raise FileNotFoundError(f"no stored trajectory for terrain {self.terrain!r} seed "
                                    f"{int(record['seed'])} under {run_dir}")
        df = df.sort_values(["domain", "node"], kind="stable").reset_index(drop=True)
        self.frame = df
        self.arrays = trajectory_arrays(df)
        self.domain_name = df["domain_name"].to_numpy()
        self.t = self.arrays["t"]
        q = self.arrays["q"]
        self.points = [self.model.points(qk) for qk in q]
        self.com = np.array([self.model.com(qk, np.zeros_like(qk))[0] for qk in q])
        weight = self.geom.mass * self.geom.gravity
        self.loaded = {}
        for c in (cp.name for cp in self.geom.contacts):
            col = f"lam_n_{c}"
            lam = df[col].to_numpy(dtype=float) if col in df else np.zeros(len(df))
            self.loaded[c] = lam > LOAD_FRACTION * weight

    def bounds(self, margin: float = 0.08):
        """(xmin, xmax, zmin, zmax) of every drawn point and of the ground below it, m."""
        xy = np.array([p for pts in self.points for p in pts.values()])
        x0, x1 = xy[:, 0].min() - margin, xy[:, 0].max() + margin
        ter = self.cfg.terrain
        if ter.is_stairs:
            # show both stair edges of the stance tread
            x0 = min(x0, ter.stair_w_back - 0.1)
            x1 = max(x1, ter.stair_w_front + 0.1)
        xs = np.linspace(x0, x1, 400)
        g = ground_height(ter, xs)
        z0 = min(g.min(), xy[:, 1].min()) - 0.06
        z1 = xy[:, 1].max() + 0.13 + margin / 2  # the head circle above the shoulder
        return x0, x1, z0, z1


_Gait = Gait  # the former private name


def note_no_verified_gait(subfig, records: pd.DataFrame, terrain: str) -> None:
    """Fill a (short) subfigure with a note that a terrain has no verified solve.

    Parameters
    ----------
    subfig : matplotlib.figure.SubFigure
        The terrain's row.
    records : pandas.DataFrame
        The run's records (for the counts in the note).
    terrain : str
        The terrain.
    """
    rec = records[records["terrain"] == terrain]
    ax = subfig.add_subplot(111)
    ax.set_axis_off()
    ax.text(0.5, 0.5, f"{terrain_label(terrain)}: no verified solve "
            f"({int(verified_mask(rec).sum())} of {len(rec)} solves verified)", ha="center",
            va="center", fontsize=11, color="0.3")


def leg_colours(step: int = 0) -> Dict[str, str]:
    """Colours of the legs labelled A and B in step ``step`` (0-based) of a walk.

    The legs are relabelled A <-> B at the end of every step (the landing leg B becomes the
    stance leg A of the next step), so colouring by physical leg swaps the labels' colours
    every step: step 0 draws A blue and B orange, step 1 the other way round.
    """
    if int(step) % 2 == 0:
        return {"A": COLOURS["A"], "B": COLOURS["B"]}
    return {"A": COLOURS["B"], "B": COLOURS["A"]}


def draw_ground(ax, xs: np.ndarray, g: np.ndarray, z_floor: float) -> None:
    """The terrain profile ``g`` (m) over ``xs`` (m), filled down to ``z_floor`` (m)."""
    ax.fill_between(xs, g, z_floor, color="0.88", lw=0, zorder=0)
    ax.plot(xs, g, color=COLOURS["ground"], lw=1.2, zorder=1)


def draw_stick_figure(ax, pts: Dict[str, np.ndarray], com: Optional[np.ndarray] = None,
                      loaded: Sequence[str] = (),
                      colours: Optional[Dict[str, str]] = None) -> list:
    """Draw the robot as a stick figure: both legs, torso, head, CoM and loaded contacts.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    pts : dict of str to numpy.ndarray
        The model's named points (x, z) (m), ``NumpyModel.points``.
    com : numpy.ndarray, optional
        Centre of mass (x, z) (m), marked when given.
    loaded : sequence of str
        Contacts (``A_heel`` ...) to mark as carrying load, in their leg's colour.
    colours : dict of str to str, optional
        Colour of the legs labelled ``A`` and ``B`` (default :func:`leg_colours` ``(0)``).

    Returns
    -------
    list of matplotlib.artist.Artist
        Everything drawn (an animation removes them before the next frame).
    """
    colours = leg_colours(0) if colours is None else colours
    artists = []
    for leg, z in (("B", 3), ("A", 4)):
        chain = _leg(pts, leg)
        artists += ax.plot(chain[:, 0], chain[:, 1], color=colours[leg], lw=2.4,
                           solid_capstyle="round", solid_joinstyle="round", zorder=z)
        artists += ax.plot(chain[1:3, 0], chain[1:3, 1], "o", color=colours[leg], ms=3.5,
                           zorder=z)
    torso = np.array([pts["torso"], pts["shoulder"]])
    artists += ax.plot(torso[:, 0], torso[:, 1], color=COLOURS["torso"], lw=3.2,
                       solid_capstyle="round", zorder=5)
    artists += ax.plot(*pts["torso"], "o", color=COLOURS["torso"], ms=5, zorder=6)
    head = plt.Circle(pts["shoulder"] + 0.07 * (pts["shoulder"] - pts["torso"])
                      / np.linalg.norm(pts["shoulder"] - pts["torso"]), 0.06,
                      fc="white", ec=COLOURS["torso"], lw=1.6, zorder=5)
    artists.append(ax.add_patch(head))
    if com is not None:
        artists += ax.plot(*com, marker="P", color="tab:green", ms=6, mec="k", mew=0.5,
                           zorder=7)
    for c in loaded:
        leg = c.split("_", 1)[0]
        artists += ax.plot(*pts[c], "o", ms=6, mfc=colours.get(leg, "k"), mec="k", mew=0.8,
                           zorder=8)
    return artists


def _draw_tile(ax, gait: Gait, k: int, lims) -> None:
    x0, x1, z0, z1 = lims
    xs = np.linspace(x0, x1, 600)
    draw_ground(ax, xs, ground_height(gait.cfg.terrain, xs), z0 - 1.0)
    # whole-step paths: swing toe and hip
    toe = np.array([p["B_toe"] for p in gait.points])
    hip = np.array([p["torso"] for p in gait.points])
    ax.plot(toe[:, 0], toe[:, 1], color=COLOURS["B"], lw=0.8, ls="--", alpha=0.6, zorder=2)
    ax.plot(hip[:, 0], hip[:, 1], color="0.5", lw=0.8, ls="--", alpha=0.6, zorder=2)
    draw_stick_figure(ax, gait.points[k], gait.com[k],
                      [c for c, loaded in gait.loaded.items() if loaded[k]])
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal", adjustable="box")
    node = int(gait.arrays["node"][k])
    if k == len(gait.t) - 1:
        phase = f"{gait.domain_name[k]}, end of step"
    elif node == 0:
        phase = f"start of {gait.domain_name[k]}"
    else:
        phase = gait.domain_name[k]
    ax.set_title(f"t = {gait.t[k]:.3f} s\n{phase}", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.25, lw=0.5)


def plot_tiles(run_dir, out_dir, records: Optional[pd.DataFrame] = None,
               terrains: Optional[Sequence[str]] = None, n_snapshots: int = N_SNAPSHOTS,
               filename: str = "walking_tiles.png", dpi: int = 130) -> Path:
    """Draw the walking tiles of the best verified gait of each terrain.

    Parameters
    ----------
    run_dir : path-like
        The run directory ``runs/<sweep>`` (trajectories are read from it).
    out_dir : path-like
        Output folder (created if needed).
    records : pandas.DataFrame, optional
        The run's records (default: ``load_records(run_dir)``); which solves count as
        verified, and hence which gait is drawn, comes from these.
    terrains : sequence of str, optional
        Terrains to draw (default: every terrain of the records, in Table II order). A
        terrain without a verified solve gets a row saying so.
    n_snapshots : int
        Tiles per terrain: the contact events and the end of the step, then evenly in
        time (see :func:`snapshot_nodes`).
    filename : str
        Name of the PNG in ``out_dir``.
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    pathlib.Path
        The PNG written.
    """
    run_dir = Path(run_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    records = load_records(run_dir) if records is None else records
    terrains = terrain_order(records["terrain"]) if terrains is None else list(terrains)
    best = best_solves(records)
    sweep = str(records["sweep"].iloc[0]) if "sweep" in records and len(records) else run_dir.name
    # a terrain without a verified gait gets a short row with a note
    heights = [1.0 if t in best.index else 0.22 for t in terrains] or [1.0]
    fig = plt.figure(figsize=(2.3 * n_snapshots + 0.6, 3.5 * sum(heights) + 0.9),
                     constrained_layout=True)
    subfigs = np.atleast_1d(fig.subfigures(len(heights), 1, height_ratios=heights))
    for sf, terrain in zip(subfigs, terrains, strict=False):
        n_all = int((records["terrain"] == terrain).sum())
        if terrain not in best.index:
            note_no_verified_gait(sf, records, terrain)
            continue
        rec = best_record(best, terrain)
        gait = Gait(run_dir, rec)
        lims = gait.bounds()
        nodes = snapshot_nodes(gait.t, gait.arrays["node"], n_snapshots)
        axes = np.atleast_1d(sf.subplots(1, n_snapshots, sharex=True, sharey=True))
        for ax, k in zip(axes, nodes, strict=False):
            _draw_tile(ax, gait, k, lims)
        for ax in axes[len(nodes):]:
            ax.set_axis_off()
        axes[0].set_ylabel("z (m)", fontsize=8)
        for ax in axes[:len(nodes)]:
            ax.set_xlabel("x (m)", fontsize=8)
        n_ok = int(verified_mask(records[records["terrain"] == terrain]).sum())
        sf.suptitle(f"{terrain_label(terrain)}: seed {int(rec['seed'])}, COT {rec['cot']:.3f}, "
                    f"step time {rec['step_time']:.2f} s, step length "
                    f"{rec['step_length']:.2f} m, speed {rec['speed']:.2f} m/s "
                    f"(best of {n_ok} verified / {n_all} solves)", fontsize=10)
    if not terrains:
        fig.text(0.5, 0.5, "no stored solves", ha="center")
    handles = [Line2D([], [], color=COLOURS["A"], lw=2.4, label="leg A: stance leg"),
               Line2D([], [], color=COLOURS["B"], lw=2.4,
                      label="leg B: swing leg (lands at heel strike)"),
               Line2D([], [], color=COLOURS["torso"], lw=3.2, label="torso (hip to shoulder)"),
               Line2D([], [], ls="", marker="o", mfc="white", mec="k", ms=6,
                      label=f"loaded contact, in its leg's colour "
                            f"(λ_n > {LOAD_FRACTION:.0%} of m g)"),
               Line2D([], [], ls="", marker="P", color="tab:green", mec="k", ms=6,
                      label="centre of mass"),
               Line2D([], [], color=COLOURS["B"], ls="--", lw=0.8, label="swing toe path"),
               Line2D([], [], color="0.5", ls="--", lw=0.8, label="hip path"),
               Line2D([], [], color=COLOURS["ground"], lw=1.2, label="terrain")]
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=8, frameon=False)
    fig.suptitle(f"Walking tiles of the best verified gait per terrain, sweep '{sweep}'",
                 fontsize=12)
    path = out / filename
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------ walking animation
GIF_STEPS = 4
GIF_FPS = 20


def step_rise(terrain: TerrainConfig, step_length: float) -> float:
    """Height gained per step (m): ``step_length tan(slope)`` on ramps, the riser on stairs.

    The periodic shift of eq. 8 (:func:`pipeline.terrain.periodic_shift`) at a travel of
    ``step_length`` (m).
    """
    slope_rate, riser = periodic_shift(terrain)
    return float(step_length) * slope_rate + riser


def walk_ground(terrain: TerrainConfig, x, step_length: float, steps: int) -> np.ndarray:
    """Terrain height (m) under ``steps`` consecutive steps, at world positions ``x`` (m).

    A stored terrain describes one step in the frame of its stance toe; step ``i`` is that
    terrain shifted by ``i`` step lengths and ``i`` rises (:func:`step_rise`). Each ``x`` is
    taken from the step whose stance tread is nearest (on stairs the tread's centre, the
    switch falls on the stair edge between two treads since the step length is the tread;
    on ramps every step gives the same line), and the first and last steps extend the
    profile behind and in front of the walk.
    """
    x = np.asarray(x, dtype=float)
    length = float(step_length)
    centre = 0.5 * (terrain.stair_w_back + terrain.stair_w_front) if terrain.is_stairs else 0.0
    i = np.clip(np.round((x - centre) / length), 0, max(int(steps) - 1, 0))
    return ground_height(terrain, x - i * length) + i * step_rise(terrain, length)


@dataclass
class Walk:
    """Consecutive steps of a stored gait, resampled uniformly in time (one row per frame).

    Attributes
    ----------
    t : numpy.ndarray
        Frame times (s) from the start of the first step, evenly spaced.
    step : numpy.ndarray
        0-based step of each frame.
    q : numpy.ndarray
        [frames x 9] coordinates in world frame (x, z shifted by the steps already walked).
    points : list of dict
        Per frame, the model's named points (x, z) (m), labels A/B of the frame's step.
    com : numpy.ndarray
        [frames x 2] centre of mass (m).
    loaded : list of list of str
        Per frame, the contacts loaded at the nearest node (see ``Gait.loaded``).
    step_length, rise, step_time : float
        Shift per step in x (m) and z (m), and the step's duration (s).
    """

    t: np.ndarray
    step: np.ndarray
    q: np.ndarray
    points: List[Dict[str, np.ndarray]]
    com: np.ndarray
    loaded: List[List[str]]
    step_length: float
    rise: float
    step_time: float

    @property
    def hip(self) -> np.ndarray:
        """[frames x 2] hip position (x, z) (m) per frame."""
        return np.array([p["torso"] for p in self.points])


def walking_frames(gait: Gait, steps: int = GIF_STEPS, fps: float = GIF_FPS) -> Walk:
    """``steps`` consecutive steps of ``gait``, sampled at ``fps`` frames per second.

    Step ``i + 1`` starts where step ``i`` ends: the stored (periodic) step is repeated
    with x shifted by ``i`` times the record's ``step_length`` and z by ``i`` rises
    (:func:`step_rise`); the joint angles keep their labels (A: stance leg of the step), so
    a physical leg is A and B in alternate steps. Within a step, q is interpolated
    linearly over the node times (a domain boundary's duplicate node is dropped; q is
    continuous there), so that frames are evenly spaced in real time, from the start of
    the first step to the end of the last.

    Parameters
    ----------
    gait : Gait
    steps : int
        Number of steps, >= 1.
    fps : float
        Frames per second of real time (> 0).

    Returns
    -------
    Walk
    """
    steps = int(steps)
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    t_nodes = gait.t - gait.t[0]
    q_nodes = gait.arrays["q"]
    keep = np.concatenate([[True], np.diff(t_nodes) > 1e-12])
    tk, qk = t_nodes[keep], q_nodes[keep]
    period = float(tk[-1])
    length = float(gait.record["step_length"])
    rise = step_rise(gait.cfg.terrain, length)
    n = int(np.ceil(steps * period * fps - 1e-9)) + 1
    t = np.linspace(0.0, steps * period, max(n, 2))
    step = np.minimum(np.floor(t / period + 1e-12), steps - 1).astype(int)
    local = np.clip(t - step * period, 0.0, period)
    q = np.column_stack([np.interp(local, tk, qk[:, j]) for j in range(qk.shape[1])])
    q[:, 0] += step * length
    q[:, 1] += step * rise
    points = [gait.model.points(qf) for qf in q]
    com = np.array([gait.model.com(qf, np.zeros_like(qf))[0] for qf in q])
    nearest = [int(np.argmin(np.abs(t_nodes - s))) for s in local]
    loaded = [[c for c, flags in gait.loaded.items() if flags[k]] for k in nearest]
    return Walk(t=t, step=step, q=q, points=points, com=com, loaded=loaded,
                step_length=length, rise=rise, step_time=period)


@dataclass
class WalkingGif:
    """The written animation and its frames (path-like: ``open(gif)`` opens the GIF).

    Attributes
    ----------
    path : pathlib.Path
        The GIF.
    terrain : str
    seed : int
        The solve drawn.
    steps : int
    fps : float
    walk : Walk
        The frames drawn (times, hip positions, ...).
    """

    path: Path
    terrain: str
    seed: int
    steps: int
    fps: float
    walk: Walk

    def __fspath__(self) -> str:
        return str(self.path)

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def t(self) -> np.ndarray:
        """Frame times (s)."""
        return self.walk.t

    @property
    def hip(self) -> np.ndarray:
        """[frames x 2] hip position (x, z) (m) per frame."""
        return self.walk.hip

    @property
    def n_frames(self) -> int:
        return len(self.walk.t)


def gif_terrain(records: pd.DataFrame, terrain: Optional[str] = None) -> str:
    """The terrain to animate: ``terrain``, or the first one (Table II order) with a verified gait.

    Raises
    ------
    ValueError
        If ``terrain`` (or, without it, every terrain) has no verified solve.
    """
    best = best_solves(records)
    if terrain is not None:
        if terrain not in best.index:
            raise ValueError(f"terrain {terrain!r} has no verified solve to animate")
        return str(terrain)
    for name in terrain_order(records["terrain"]):
        if name in best.index:
            return name
    raise ValueError("no terrain has a verified solve to animate")


def walking_gif(records: Optional[pd.DataFrame], run_dir, out_dir,
                terrain: Optional[str] = None, steps: int = GIF_STEPS, fps: float = GIF_FPS,
                filename: Optional[str] = None, dpi: int = 80) -> WalkingGif:
    """Animate consecutive steps of the best verified gait of a terrain as a GIF.

    The stored periodic step is repeated ``steps`` times (:func:`walking_frames`) and
    played at real speed (``fps`` frames per second of walking), over the terrain profile
    of the whole distance (:func:`walk_ground`), in world coordinates (m, equal aspect).
    Legs are coloured by physical leg (:func:`leg_colours`), so the colours of labels A
    and B swap every step; the hip path of the whole walk is drawn faintly.

    Parameters
    ----------
    records : pandas.DataFrame or None
        The run's records (None: ``load_records(run_dir)``).
    run_dir : path-like
        The run directory ``runs/<sweep>``.
    out_dir : path-like
        Output folder (created if needed).
    terrain : str, optional
        Terrain to animate (default: the first terrain, in Table II order, with a
        verified gait).
    steps : int
        Consecutive steps drawn.
    fps : float
        Frames per second (of real time and of the GIF).
    filename : str, optional
        Name of the GIF in ``out_dir`` (default ``walking_<terrain>.gif``).
    dpi : int
        Resolution of the frames.

    Returns
    -------
    WalkingGif
        The GIF's path and the frames drawn (``.t``, ``.hip``); path-like.

    Raises
    ------
    ValueError
        If the terrain has no verified solve (see :func:`gif_terrain`).
    FileNotFoundError
        If its trajectory is not stored.
    """
    run_dir = Path(run_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    records = load_records(run_dir) if records is None else records
    terrain = gif_terrain(records, terrain)
    rec = best_record(best_solves(records), terrain)
    gait = Gait(run_dir, rec)
    walk = walking_frames(gait, steps, fps)
    ter = gait.cfg.terrain

    xy = np.array([p for pts in walk.points for p in pts.values()])
    x0, x1 = xy[:, 0].min() - 0.15, xy[:, 0].max() + 0.15
    if ter.is_stairs:  # the edges behind the first and in front of the last tread
        x0 = min(x0, ter.stair_w_back - 0.1)
        x1 = max(x1, ter.stair_w_front + (steps - 1) * walk.step_length + 0.1)
    xs = np.linspace(x0, x1, 1500)
    g = walk_ground(ter, xs, walk.step_length, steps)
    z0 = min(g.min(), xy[:, 1].min()) - 0.08
    z1 = xy[:, 1].max() + 0.35  # head, and room for the time label
    width = 10.0
    height = float(np.clip(width * (z1 - z0) / (x1 - x0) + 1.1, 3.0, 9.0))
    fig, ax = plt.subplots(figsize=(width, height))
    draw_ground(ax, xs, g, z0 - 1.0)
    hip = walk.hip
    ax.plot(hip[:, 0], hip[:, 1], color="0.5", lw=0.8, ls="--", alpha=0.6, zorder=2)
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.grid(alpha=0.25, lw=0.5)
    ax.set_title(f"{terrain_label(terrain)}: seed {int(rec['seed'])}, COT {rec['cot']:.3f}, "
                 f"speed {rec['speed']:.2f} m/s\n{steps} consecutive steps of "
                 f"{walk.step_length:.2f} m in {walk.step_time:.2f} s, played at real speed",
                 fontsize=10)
    handles = [Line2D([], [], color=COLOURS["A"], lw=2.4,
                      label="leg 1 (stance in steps 1, 3, ...)"),
               Line2D([], [], color=COLOURS["B"], lw=2.4,
                      label="leg 2 (stance in steps 2, 4, ...)"),
               Line2D([], [], ls="", marker="o", mfc="white", mec="k", ms=6,
                      label="loaded contact"),
               Line2D([], [], ls="", marker="P", color="tab:green", mec="k", ms=6,
                      label="centre of mass"),
               Line2D([], [], color="0.5", ls="--", lw=0.8, label="hip path")]
    ax.legend(handles=handles, loc="upper right", fontsize=7, ncols=2, framealpha=0.85)
    clock = ax.text(0.01, 0.97, "", transform=ax.transAxes, ha="left", va="top", fontsize=9,
                    family="monospace", zorder=10)
    fig.tight_layout()

    path = out / (filename or f"walking_{terrain}.gif")
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi):
        for k in range(len(walk.t)):
            i = int(walk.step[k])
            clock.set_text(f"t = {walk.t[k]:5.2f} s   step {i + 1} of {steps}")
            artists = draw_stick_figure(ax, walk.points[k], walk.com[k], walk.loaded[k],
                                        leg_colours(i))
            writer.grab_frame()
            for a in artists:
                a.remove()
    plt.close(fig)
    return WalkingGif(path=path, terrain=terrain, seed=int(rec["seed"]), steps=steps,
                      fps=fps, walk=walk)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.tiles --run runs/<sweep> --out <dir> [--gif]``."""
    ap = run_parser(__doc__, "analysis")
    ap.add_argument("--terrains", nargs="*", default=None,
                    help="terrains (default: all); with --gif the first one is animated "
                         "(default: the first terrain with a verified gait)")
    ap.add_argument("--snapshots", type=int, default=N_SNAPSHOTS, help="tiles per terrain")
    ap.add_argument("--gif", action="store_true",
                    help="write the walking animation walking_<terrain>.gif instead of the tiles")
    ap.add_argument("--steps", type=int, default=GIF_STEPS,
                    help=f"consecutive steps of the animation (default {GIF_STEPS})")
    ap.add_argument("--fps", type=float, default=GIF_FPS,
                    help=f"frames per second of the animation (default {GIF_FPS})")
    args = ap.parse_args(argv)
    records = load_run(args.run)
    if records is None:
        return 2
    out = args.out or args.run / "analysis"
    if args.gif:
        terrain = args.terrains[0] if args.terrains else None
        try:
            gif = walking_gif(records, args.run, out, terrain=terrain, steps=args.steps,
                              fps=args.fps)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {gif.path} ({gif.n_frames} frames, {gif.terrain} seed {gif.seed})")
        return 0
    path = plot_tiles(args.run, out, records, args.terrains, args.snapshots)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
