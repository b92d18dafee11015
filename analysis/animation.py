"""Walking animation: several consecutive steps of a stored gait as a GIF at real speed.

    python -m analysis.tiles --run runs/table2 --out runs/table2/analysis --gif

:func:`walking_gif` animates the best verified gait of one terrain: the stored periodic
step repeated, shifted along the terrain (eq. 8), legs coloured by physical leg. Only
stored trajectories are read (:class:`analysis.gaits.Gait`); nothing is re-solved.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.animation import PillowWriter  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from analysis.common import best_record, best_solves, terrain_label, terrain_order  # noqa: E402
from analysis.drawing import COLOURS, draw_ground, draw_stick_figure, leg_colours  # noqa: E402
from analysis.gaits import Gait  # noqa: E402
from pipeline.config import TerrainConfig  # noqa: E402
from pipeline.store import load_records  # noqa: E402
from pipeline.terrain import ground_height, periodic_shift  # noqa: E402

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


def _walk_limits(walk: Walk, ter: TerrainConfig, steps: int):
    """(xs, ground heights, (x0, x1, z0, z1)) of the whole walk, m."""
    xy = np.array([p for pts in walk.points for p in pts.values()])
    x0, x1 = xy[:, 0].min() - 0.15, xy[:, 0].max() + 0.15
    if ter.is_stairs:  # the edges behind the first and in front of the last tread
        x0 = min(x0, ter.stair_w_back - 0.1)
        x1 = max(x1, ter.stair_w_front + (steps - 1) * walk.step_length + 0.1)
    xs = np.linspace(x0, x1, 1500)
    g = walk_ground(ter, xs, walk.step_length, steps)
    z0 = min(g.min(), xy[:, 1].min()) - 0.08
    z1 = xy[:, 1].max() + 0.35  # head, and room for the time label
    return xs, g, (x0, x1, z0, z1)


def _walk_legend(ax) -> None:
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


def _walk_figure(walk: Walk, ter: TerrainConfig, steps: int, rec: pd.Series, terrain: str):
    """The animation's figure without the robot: ground, hip path, labels; (fig, ax, clock)."""
    xs, g, (x0, x1, z0, z1) = _walk_limits(walk, ter, steps)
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
    _walk_legend(ax)
    clock = ax.text(0.01, 0.97, "", transform=ax.transAxes, ha="left", va="top", fontsize=9,
                    family="monospace", zorder=10)
    fig.tight_layout()
    return fig, ax, clock


def _write_frames(fig, ax, clock, walk: Walk, steps: int, path: Path, fps: float,
                  dpi: int) -> None:
    """Draw the robot frame by frame into the GIF ``path``."""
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


def walking_gif(records: Optional[pd.DataFrame], run_dir, out_dir,
                terrain: Optional[str] = None, steps: int = GIF_STEPS, fps: float = GIF_FPS,
                filename: Optional[str] = None, dpi: int = 80) -> WalkingGif:
    """Animate consecutive steps of the best verified gait of a terrain as a GIF.

    The stored periodic step is repeated ``steps`` times (:func:`walking_frames`) and
    played at real speed (``fps`` frames per second of walking), over the terrain profile
    of the whole distance (:func:`walk_ground`), in world coordinates (m, equal aspect).
    Legs are coloured by physical leg (:func:`analysis.drawing.leg_colours`), so the
    colours of labels A and B swap every step; the hip path of the whole walk is drawn
    faintly.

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
    fig, ax, clock = _walk_figure(walk, gait.cfg.terrain, steps, rec, terrain)
    path = out / (filename or f"walking_{terrain}.gif")
    _write_frames(fig, ax, clock, walk, steps, path, fps, dpi)
    plt.close(fig)
    return WalkingGif(path=path, terrain=terrain, seed=int(rec["seed"]), steps=steps,
                      fps=fps, walk=walk)
