"""Drawing primitives shared by the figures: the stick figure, the ground, leg colours, notes.

Used by the walking tiles (:mod:`analysis.tiles`), the animation
(:mod:`analysis.animation`), the phase portraits (:mod:`analysis.portraits`) and the
MuJoCo validation figures (:mod:`analysis.validation`). Lengths are in m, in world
coordinates (x forward, z up).
"""
from __future__ import annotations

from typing import Dict, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.common import terrain_label, verified_mask  # noqa: E402

COLOURS = {"A": "tab:blue", "B": "tab:orange", "torso": "0.1", "ground": "0.55"}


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


def leg_chain(points: Dict[str, np.ndarray], leg: str) -> np.ndarray:
    """[6 x 2] points of one leg: hip, knee, ankle, heel, toe, ankle (the foot closed)."""
    # hip -> knee -> ankle -> heel -> toe -> ankle: the foot as a closed triangle
    names = [f"thigh_{leg}", f"shank_{leg}", f"foot_{leg}", f"{leg}_heel", f"{leg}_toe",
             f"foot_{leg}"]
    return np.array([points[n] for n in names])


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
        chain = leg_chain(pts, leg)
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
