"""Walking tiles (the paper's Fig. 4 and 5): the best verified gait per terrain as stick figures.

    python -m analysis.tiles --run runs/table2 --out runs/table2/analysis
    python -m analysis.tiles --run runs/table2 --out runs/table2/analysis --gif  # animation

For every terrain of a stored sweep, the verified solve of lowest COT (the one Table II
reports) is drawn at several instants of its step, side by side, over the terrain profile
(ramps and stair edges visible), in world coordinates (m, equal aspect). Leg A is the stance
leg of the step and leg B the swing leg (it lands at heel strike), in different colours; contact
points that carry load (normal force > 1 % of the robot's weight) are marked, and the paths
of the swing toe and of the hip over the whole step are drawn faintly in every tile.

With ``--gif``, :func:`analysis.animation.walking_gif` animates several consecutive steps of
one such gait (the stored periodic step repeated, shifted along the terrain, legs coloured
by physical leg) as a GIF played at real speed.

Only stored trajectories are read (:class:`analysis.gaits.Gait`); nothing is re-solved.
The geometry is rebuilt from the record's configuration.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from analysis.animation import GIF_FPS, GIF_STEPS, walking_gif  # noqa: E402
from analysis.common import (best_record, best_solves, load_run, run_parser, study_name,  # noqa: E402
                             terrain_label, terrain_order, verified_mask)
from analysis.drawing import (COLOURS, draw_ground, draw_stick_figure,  # noqa: E402
                              note_no_verified_gait)
from analysis.gaits import LOAD_FRACTION, Gait  # noqa: E402
from pipeline.store import load_records  # noqa: E402
from pipeline.terrain import ground_height  # noqa: E402

N_SNAPSHOTS = 6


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


def _tiles_row(sf, gait: Gait, records: pd.DataFrame, n_snapshots: int) -> None:
    """One terrain's row of tiles in subfigure ``sf``, with its title."""
    terrain, rec = gait.terrain, gait.record
    n_all = int((records["terrain"] == terrain).sum())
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


def _tiles_legend(fig) -> None:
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
    sweep = study_name(records, run_dir.name)
    # a terrain without a verified gait gets a short row with a note
    heights = [1.0 if t in best.index else 0.22 for t in terrains] or [1.0]
    fig = plt.figure(figsize=(2.3 * n_snapshots + 0.6, 3.5 * sum(heights) + 0.9),
                     constrained_layout=True)
    subfigs = np.atleast_1d(fig.subfigures(len(heights), 1, height_ratios=heights))
    for sf, terrain in zip(subfigs, terrains, strict=False):
        if terrain not in best.index:
            note_no_verified_gait(sf, records, terrain)
            continue
        _tiles_row(sf, Gait(run_dir, best_record(best, terrain)), records, n_snapshots)
    if not terrains:
        fig.text(0.5, 0.5, "no stored solves", ha="center")
    _tiles_legend(fig)
    fig.suptitle(f"Walking tiles of the best verified gait per terrain, sweep '{sweep}'",
                 fontsize=12)
    path = out / filename
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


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
    records = load_run(args.run, args.seeds)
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
