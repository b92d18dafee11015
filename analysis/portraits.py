"""Phase portraits (the paper's Fig. 9), contact forces and joint torques of the best gaits.

    python -m analysis.portraits --run runs/table2 --out runs/table2/analysis

For every terrain of a stored sweep, the verified solve of lowest COT (the one Table II
reports and the walking tiles draw):

``phase_portraits.{png,pdf}``: joint angle (rad) against joint velocity (rad/s) of the hip,
knee and ankle (one panel per joint, one row per terrain), for the stance leg (A) and the
non-stance leg (B) over one step. Curves follow the Hermite-Simpson interpolant of the
solution (the cubic in q that the collocation defects of eq. 3 impose; it passes through
every node), markers show the start of every contact domain and the end of the step, and a
dotted segment joins the two sides of an impact (q is continuous, q̇ jumps). With the leg
relabelling at the end of the step (R in eq. 8), the end of A's curve is the start of B's,
so the two curves together are one leg's closed orbit over a stride of two steps.

``forces_torques.{png,pdf}``: over the step time (s), the normal and tangential contact
forces of each contact point (N, in the contact frame of the solve: normal and tangential
to a ramp with the default ``friction_frame: terrain``, vertical and horizontal otherwise)
and the six joint torques (N m), at the collocation nodes; domain boundaries are marked
(dashed: an impact, whose impulse is not drawn; dotted: a smooth transition) and domains
shaded alternately and numbered.

Only stored trajectories are read (``pipeline.store.load_trajectories`` through
:class:`analysis.gaits.Gait`); nothing is re-solved.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from analysis.common import (load_run, run_parser,   # noqa: E402
    best_record,
    best_solves,
    terrain_label,
    terrain_order,
    verified_mask,
)
from analysis.drawing import COLOURS, note_no_verified_gait  # noqa: E402
from analysis.gaits import Gait  # noqa: E402
from pipeline.collocation import hermite  # noqa: E402
from pipeline.robot import JOINTS  # noqa: E402
from pipeline.schedule import ContactSchedule  # noqa: E402
from pipeline.store import load_records  # noqa: E402

N_POINTS = 12  # interpolant points per Hermite-Simpson interval
DOMAIN_MARKERS = ("o", "s", "^", "D", "v", "P", "*")
JOINT_COLOURS = {"hip": "tab:purple", "knee": "tab:green", "ankle": "tab:brown"}
ROLE_COLOURS = {"stance": COLOURS["A"], "swing": COLOURS["B"]}  # as in the walking tiles
POINT_STYLES = {"heel": "-", "toe": "--"}


# --------------------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------------------
def schedule_of(gait: Gait) -> ContactSchedule:
    """The contact schedule of a stored gait (from its record's configuration)."""
    return ContactSchedule.from_config(gait.cfg.schedule, gait.cfg.robot, gait.cfg.nodes)


def stance_and_swing(gait: Gait) -> Tuple[str, str]:
    """(stance leg, non-stance leg) labels: the stance leg owns the toe active all step."""
    sched = schedule_of(gait)
    stance = sched.leg_of(sched.stance_toe())
    swing = next(leg for leg in gait.geom.legs if leg != stance)
    return stance, swing


def state_curves(arrays: Dict[str, np.ndarray],
                 n_points: int = N_POINTS) -> List[Dict[str, np.ndarray]]:
    """The Hermite-Simpson state interpolant of a trajectory, one piece per domain.

    On each interval (nodes k-1, k, k+1, duration Δt_n) q is the cubic Hermite
    interpolant of (q, q̇) at its end nodes (:func:`pipeline.collocation.hermite`) and q̇
    its derivative; both pass through the interval's midpoint node on a solution that
    satisfies the collocation defects.

    Parameters
    ----------
    arrays : dict of str to numpy.ndarray
        ``pipeline.store.trajectory_arrays`` of one solve (``q``, ``dq`` [nodes x nq],
        ``dt`` [1 x domains] (s), ``t`` (s), ``domain``, ``node``).
    n_points : int
        Points per interval (>= 2), ends included.

    Returns
    -------
    list of dict
        Per domain in order: ``t`` [n] (s), ``q`` and ``dq`` [n x nq] (m or rad, and per
        second).
    """
    q, dq, t = arrays["q"], arrays["dq"], arrays["t"]
    domain, dt = arrays["domain"], np.asarray(arrays["dt"]).ravel()
    tau = np.linspace(0.0, 1.0, max(int(n_points), 2))
    pieces = []
    for d in np.unique(domain):
        idx = np.flatnonzero(domain == d)
        idx = idx[np.argsort(arrays["node"][idx], kind="stable")]
        ts, qs, dqs = [], [], []
        for i in range((len(idx) - 1) // 2):
            k0, k1 = idx[2 * i], idx[2 * i + 2]
            qt, dqt = hermite(q[k0], q[k1], dq[k0], dq[k1], dt[d], tau)
            skip = 1 if i else 0  # the shared end of two intervals once
            ts.append(t[k0] + tau[skip:] * dt[d])
            qs.append(qt[skip:])
            dqs.append(dqt[skip:])
        if not ts:  # a single-node domain: nothing to interpolate
            ts, qs, dqs = [t[idx]], [q[idx]], [dq[idx]]
        pieces.append({"t": np.concatenate(ts), "q": np.vstack(qs), "dq": np.vstack(dqs)})
    return pieces


def domain_spans(arrays: Dict[str, np.ndarray]) -> List[Tuple[float, float]]:
    """(start, end) time (s) of every domain, in domain order."""
    t, domain = arrays["t"], arrays["domain"]
    return [(float(t[domain == d].min()), float(t[domain == d].max()))
            for d in np.unique(domain)]


def _frame_words(gait: Gait) -> Tuple[str, str]:
    frame = getattr(gait.cfg.terrain_formulation.friction_frame, "value",
                    gait.cfg.terrain_formulation.friction_frame)
    if str(frame) == "terrain" and gait.cfg.terrain.slope != 0.0:
        return "normal to the terrain", "along the terrain"
    return "vertical", "horizontal"


def _title(gait: Gait, records: pd.DataFrame) -> str:
    rec, terrain = gait.record, gait.terrain
    sel = records["terrain"] == terrain
    return (f"{terrain_label(terrain)}: seed {int(rec['seed'])}, COT {rec['cot']:.3f}, step time "
            f"{rec['step_time']:.2f} s, step length {rec['step_length']:.2f} m (best of "
            f"{int(verified_mask(records[sel]).sum())} verified / {int(sel.sum())} solves)")


# --------------------------------------------------------------------------------------
# Drawing
# --------------------------------------------------------------------------------------
def _portrait_row(axes, gait: Gait, n_points: int) -> None:
    stance, swing = stance_and_swing(gait)
    coords = list(gait.geom.coord_names)
    pieces = state_curves(gait.arrays, n_points)
    for ax, joint in zip(axes, JOINTS, strict=True):
        for leg, role in ((stance, "stance"), (swing, "swing")):
            j = coords.index(f"{joint}_{leg}")
            colour = ROLE_COLOURS[role]
            for d, piece in enumerate(pieces):
                ax.plot(piece["q"][:, j], piece["dq"][:, j], color=colour, lw=1.5, zorder=3)
                ax.plot(piece["q"][0, j], piece["dq"][0, j], ls="",
                        marker=DOMAIN_MARKERS[d % len(DOMAIN_MARKERS)], ms=9 if d == 0 else 6,
                        mfc="white",
                        mec=colour, mew=1.3, zorder=5)
                if d + 1 < len(pieces):  # an impact: q continuous, q̇ jumps
                    nxt = pieces[d + 1]
                    ax.plot([piece["q"][-1, j], nxt["q"][0, j]],
                            [piece["dq"][-1, j], nxt["dq"][0, j]], color=colour, lw=1.0,
                            ls=":", zorder=2)
            last = pieces[-1]
            ax.plot(last["q"][-1, j], last["dq"][-1, j], ls="", marker="X", ms=5,
                    color=colour, mec="k", mew=0.5, zorder=6)
        ax.axhline(0.0, color="0.6", lw=0.6, zorder=1)
        ax.set_xlabel(f"{joint} angle q (rad)", fontsize=8)
        ax.set_ylabel(f"{joint} velocity q̇ (rad/s)", fontsize=8)
        ax.set_title(joint, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3, lw=0.5)


def _mark_domains(ax, gait: Gait, sched: ContactSchedule, label: bool) -> None:
    for d, (t0, t1) in enumerate(domain_spans(gait.arrays)):
        if d % 2 == 1:
            ax.axvspan(t0, t1, color="0.93", lw=0, zorder=0)
        if d > 0:
            impact = sched.is_impact(d)
            ax.axvline(t0, color="0.35", lw=0.9, ls="--" if impact else ":", zorder=1)
        if label:
            ax.text((t0 + t1) / 2, 1.01, str(d + 1), transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=7, color="0.3")


def _forces_row(axes, gait: Gait) -> None:
    sched = schedule_of(gait)
    stance, swing = stance_and_swing(gait)
    role = {stance: "stance", swing: "swing"}
    t = gait.t
    frame = gait.frame
    normal, tangential = _frame_words(gait)
    contacts = [cp.name for cp in gait.geom.contacts]
    for ax, group, what in ((axes[0], "lam_n", f"normal force λ_n (N), {normal}"),
                            (axes[1], "lam_t", f"tangential force λ_t (N), {tangential}")):
        for c in contacts:
            col = f"{group}_{c}"
            if col not in frame:
                continue
            leg, point = sched.leg_of(c), sched.point_of(c)
            ax.plot(t, frame[col].to_numpy(dtype=float), color=ROLE_COLOURS[role[leg]],
                    ls=POINT_STYLES.get(point, "-"), lw=1.3, marker=".", ms=3, zorder=3)
        ax.set_ylabel(what, fontsize=8)
    coords = list(gait.geom.coord_names)
    joint_names = [coords[i] for i in gait.geom.actuated]
    for k, name in enumerate(joint_names):
        joint, leg = name.rsplit("_", 1)
        ax = axes[2]
        ax.plot(t, gait.arrays["u"][:, k], color=JOINT_COLOURS.get(joint, "k"),
                ls="-" if role.get(leg) == "stance" else "--", lw=1.3, marker=".", ms=3,
                zorder=3)
    axes[2].set_ylabel("joint torque u (N m)", fontsize=8)
    for ax in axes:
        _mark_domains(ax, gait, sched, label=True)
        ax.axhline(0.0, color="0.6", lw=0.6, zorder=1)
        ax.set_xlim(t[0], t[-1])
        ax.set_xlabel("time in the step (s)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3, lw=0.5)


def _terrain_rows(fig, heights, rows, records: pd.DataFrame, draw) -> None:
    """One subfigure per (terrain, gait) row of ``fig``: ``draw(subfigure, gait)`` and the
    gait's title, or the note that the terrain has no verified gait."""
    subfigs = np.atleast_1d(fig.subfigures(len(heights), 1, height_ratios=heights))
    for sf, (terrain, gait) in zip(subfigs, rows, strict=False):
        if gait is None:
            note_no_verified_gait(sf, records, terrain)
            continue
        draw(sf, gait)
        sf.suptitle(_title(gait, records), fontsize=9)


def _rows(run_dir: Path, records: pd.DataFrame, terrains: Sequence[str]):
    """(terrain, Gait or None) in order; None for a terrain without a verified solve."""
    best = best_solves(records)
    for terrain in terrains:
        yield terrain, (Gait(run_dir, best_record(best, terrain)) if terrain in best.index
                        else None)


def _first_domain_names(rows) -> List[str]:
    """Domain names of the first drawn gait (for the legends); [] when none is drawn."""
    for g in (g for _, g in rows if g is not None):
        return [d.name for d in schedule_of(g).domains]
    return []


def _save(fig, out: Path, stem: str, key: str, dpi: int) -> Dict[str, Path]:
    """Save ``fig`` as ``<stem>.png`` and ``<stem>.pdf``; keys ``<key>_png``, ``<key>_pdf``."""
    paths = {f"{key}_png": out / f"{stem}.png", f"{key}_pdf": out / f"{stem}.pdf"}
    fig.savefig(paths[f"{key}_png"], dpi=dpi)
    fig.savefig(paths[f"{key}_pdf"])
    plt.close(fig)
    return paths


def _portraits_figure(rows, heights, records: pd.DataFrame, domain_names: Sequence[str],
                      sweep: str, n_points: int):
    """The phase-portrait figure: one row per terrain, one panel per joint, and its legend."""
    fig = plt.figure(figsize=(11.5, 3.4 * sum(heights) + 1.0), constrained_layout=True)
    _terrain_rows(fig, heights, rows, records,
                  lambda sf, gait: _portrait_row(np.atleast_1d(sf.subplots(1, len(JOINTS))),
                                                 gait, n_points))
    if not rows:
        fig.text(0.5, 0.5, "no stored solves", ha="center")
    handles = [Line2D([], [], color=ROLE_COLOURS["stance"], lw=1.5, label="stance leg (A)"),
               Line2D([], [], color=ROLE_COLOURS["swing"], lw=1.5,
                      label="non-stance leg (B)"),
               Line2D([], [], color="0.3", lw=1.0, ls=":", label="impact: q̇ jumps")]
    handles += [Line2D([], [], ls="", marker=DOMAIN_MARKERS[d % len(DOMAIN_MARKERS)],
                       mfc="white", mec="0.2", ms=6, label=f"start of {name}")
                for d, name in enumerate(domain_names)]
    handles.append(Line2D([], [], ls="", marker="X", color="0.3", mec="k", ms=5,
                          label="end of step"))
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=8, frameon=False)
    fig.suptitle(f"Phase portraits of the best verified gait per terrain, sweep '{sweep}' "
                 "(Hermite-Simpson interpolant)", fontsize=11)
    return fig


def _forces_figure(rows, heights, records: pd.DataFrame, domain_names: Sequence[str],
                   sweep: str):
    """The forces-and-torques figure: one row per terrain, three panels, and its legend."""
    fig = plt.figure(figsize=(13.0, 3.3 * sum(heights) + 1.2), constrained_layout=True)
    _terrain_rows(fig, heights, rows, records,
                  lambda sf, gait: _forces_row(np.atleast_1d(sf.subplots(1, 3, sharex=True)),
                                               gait))
    if not rows:
        fig.text(0.5, 0.5, "no stored solves", ha="center")
    handles = [Line2D([], [], color=ROLE_COLOURS["stance"], lw=1.3, label="stance leg (A)"),
               Line2D([], [], color=ROLE_COLOURS["swing"], lw=1.3, label="non-stance leg (B)"),
               Line2D([], [], color="0.2", ls=POINT_STYLES["heel"], lw=1.3, label="heel"),
               Line2D([], [], color="0.2", ls=POINT_STYLES["toe"], lw=1.3, label="toe")]
    handles += [Line2D([], [], color=c, lw=1.3, label=f"{j} torque (solid: stance leg, "
                       f"dashed: non-stance leg)") for j, c in JOINT_COLOURS.items()]
    handles += [Line2D([], [], color="0.35", ls="--", lw=0.9,
                       label="impact (impulse not drawn)"),
                Line2D([], [], color="0.35", ls=":", lw=0.9, label="smooth domain change"),
                Patch(color="0.93", label="domains: " + ", ".join(
                    f"{d + 1} {n}" for d, n in enumerate(domain_names)))]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    fig.suptitle(f"Contact forces and joint torques of the best verified gait per terrain, "
                 f"sweep '{sweep}' (values at the collocation nodes)", fontsize=11)
    return fig


def plot_portraits(run_dir, out_dir, records: Optional[pd.DataFrame] = None,
                   terrains: Optional[Sequence[str]] = None, n_points: int = N_POINTS,
                   dpi: int = 150) -> Dict[str, Path]:
    """Phase portraits and force/torque histories of the best verified gait per terrain.

    Parameters
    ----------
    run_dir : path-like
        The run directory ``runs/<sweep>`` (trajectories are read from it).
    out_dir : path-like
        Output folder (created if needed).
    records : pandas.DataFrame, optional
        The run's records (default: ``load_records(run_dir)``); they decide which solves
        are verified and hence which gait is drawn.
    terrains : sequence of str, optional
        Terrains to draw (default: all of the records, Table II order). A terrain without a
        verified solve gets a short row saying so.
    n_points : int
        Interpolant points per Hermite-Simpson interval in the phase portraits.
    dpi : int
        Resolution of the PNGs.

    Returns
    -------
    dict of str to pathlib.Path
        ``portraits_png, portraits_pdf, forces_png, forces_pdf``.

    Raises
    ------
    FileNotFoundError
        If a terrain's best verified solve has no stored trajectory.
    """
    run_dir = Path(run_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    records = load_records(run_dir) if records is None else records
    terrains = terrain_order(records["terrain"]) if terrains is None else list(terrains)
    sweep = str(records["sweep"].iloc[0]) if "sweep" in records and len(records) else run_dir.name
    rows = list(_rows(run_dir, records, terrains))
    heights = [1.0 if g is not None else 0.22 for _, g in rows] or [1.0]
    domain_names = _first_domain_names(rows)
    paths: Dict[str, Path] = {}
    fig = _portraits_figure(rows, heights, records, domain_names, sweep, n_points)
    paths.update(_save(fig, out, "phase_portraits", "portraits", dpi))
    fig = _forces_figure(rows, heights, records, domain_names, sweep)
    paths.update(_save(fig, out, "forces_torques", "forces", dpi))
    return paths


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.portraits --run runs/<sweep> --out <dir>``."""
    ap = run_parser(__doc__, "analysis")
    ap.add_argument("--terrains", nargs="*", default=None, help="terrains (default: all)")
    args = ap.parse_args(argv)
    records = load_run(args.run, args.seeds)
    if records is None:
        return 2
    paths = plot_portraits(args.run, args.out or args.run / "analysis", records, args.terrains)
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
