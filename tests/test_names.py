"""One vocabulary: names.VARIABLES is the NLP's variable layout, the guess's keys, the store's columns."""
from __future__ import annotations

import dataclasses

from pipeline.config import GuessConfig
from pipeline.names import VARIABLES
from pipeline.store import trajectory_frame


def test_variables_are_the_problems_blocks_in_order(small):
    _, prob, _ = small
    assert [v.name for v in VARIABLES] == list(prob.blocks)
    offset = 0
    for v in VARIABLES:  # contiguous, in the order of x
        blk = prob.blocks[v.name]
        assert blk.offset == offset
        offset += blk.size
    assert offset == prob.x.shape[0]


def test_every_guess_key_is_a_guess_config_field():
    fields = {f.name for f in dataclasses.fields(GuessConfig)}
    keys = {v.guess for v in VARIABLES if v.guess is not None}
    assert keys <= fields, keys - fields
    # and every range in GuessConfig is used by a block or by the base position of q (the
    # distribution kind and its parameters aside)
    assert fields - keys - {"name", "kind", "knots", "source", "noise"} <= {"base_x", "base_z"}


def test_stored_columns_carry_the_block_names(small, first_verified):
    cfg, _, _ = small
    res, _ = first_verified
    frame = trajectory_frame(res.trajectory, cfg, cfg.terrain.name, 0)
    for v in VARIABLES:
        if v.name in ("dt", "step"):
            continue  # stored as dt and step_length, one value per row
        if v.name in ("qpow_pos", "qpow_neg"):
            continue  # Gauss-point slacks: not stored, they follow from u and qdot (eq. 9)
        assert any(c.startswith(v.name + "_") for c in frame.columns), v.name
