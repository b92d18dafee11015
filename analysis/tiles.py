"""Walking tiles (the paper's Fig. 4 and 5): the best verified gait per terrain as stick figures.

    python -m analysis.tiles --run runs/table2 --out runs/table2/analysis

For every terrain of a stored sweep, the verified solve of lowest COT (the one Table II
reports) is drawn at several instants of its step, side by side, over the terrain profile
(ramps and stair edges visible), in world coordinates (m, equal aspect). Leg A is the stance
leg of the step and leg B the swing leg (it lands at heel strike), in different colours; contact
points that carry load (normal force > 1 % of the robot's weight) are marked, and the paths
of the swing toe and of the hip over the whole step are drawn faintly in every tile.

Only stored trajectories are read (``pipeline.store.load_trajectories``); nothing is
re-solved. The geometry is rebuilt from the record's configuration.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from analysis.common import (  # noqa: E402
    best_record,
    best_solves,
    record_config,
    terrain_label,
    terrain_order,
    verified_mask,
)
from pipeline.npmodel import NumpyModel  # noqa: E402
from pipeline.robot import build_geometry  # noqa: E402
from pipeline.store import load_records, load_trajectories, trajectory_arrays  # noqa: E402
from pipeline.terrain import ground_height  # noqa: E402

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


def _draw_tile(ax, gait: Gait, k: int, lims) -> None:
    x0, x1, z0, z1 = lims
    xs = np.linspace(x0, x1, 600)
    g = ground_height(gait.cfg.terrain, xs)
    ax.fill_between(xs, g, z0 - 1.0, color="0.88", lw=0, zorder=0)
    ax.plot(xs, g, color=COLOURS["ground"], lw=1.2, zorder=1)
    # whole-step paths: swing toe and hip
    toe = np.array([p["B_toe"] for p in gait.points])
    hip = np.array([p["torso"] for p in gait.points])
    ax.plot(toe[:, 0], toe[:, 1], color=COLOURS["B"], lw=0.8, ls="--", alpha=0.6, zorder=2)
    ax.plot(hip[:, 0], hip[:, 1], color="0.5", lw=0.8, ls="--", alpha=0.6, zorder=2)
    pts = gait.points[k]
    for leg, z in (("B", 3), ("A", 4)):
        chain = _leg(pts, leg)
        ax.plot(chain[:, 0], chain[:, 1], color=COLOURS[leg], lw=2.4, solid_capstyle="round",
                solid_joinstyle="round", zorder=z)
        ax.plot(chain[1:3, 0], chain[1:3, 1], "o", color=COLOURS[leg], ms=3.5, zorder=z)
    torso = np.array([pts["torso"], pts["shoulder"]])
    ax.plot(torso[:, 0], torso[:, 1], color=COLOURS["torso"], lw=3.2, solid_capstyle="round",
            zorder=5)
    ax.plot(*pts["torso"], "o", color=COLOURS["torso"], ms=5, zorder=6)
    head = plt.Circle(pts["shoulder"] + 0.07 * (pts["shoulder"] - pts["torso"])
                      / np.linalg.norm(pts["shoulder"] - pts["torso"]), 0.06,
                      fc="white", ec=COLOURS["torso"], lw=1.6, zorder=5)
    ax.add_patch(head)
    ax.plot(*gait.com[k], marker="P", color="tab:green", ms=6, mec="k", mew=0.5, zorder=7)
    for c, loaded in gait.loaded.items():
        if loaded[k]:
            leg = c.split("_", 1)[0]
            ax.plot(*pts[c], "o", ms=6, mfc=COLOURS.get(leg, "k"), mec="k", mew=0.8, zorder=8)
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


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.tiles --run runs/<sweep> --out <dir>``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", required=True, type=Path, help="run directory runs/<sweep>")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default <run>/analysis)")
    ap.add_argument("--terrains", nargs="*", default=None, help="terrains (default: all)")
    ap.add_argument("--snapshots", type=int, default=N_SNAPSHOTS, help="tiles per terrain")
    args = ap.parse_args(argv)
    records = load_records(args.run)
    if records.empty:
        print(f"error: no stored records under {args.run}", file=sys.stderr)
        return 2
    path = plot_tiles(args.run, args.out or args.run / "analysis", records, args.terrains,
                      args.snapshots)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
