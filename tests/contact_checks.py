"""Shared check of a converted snapshot against its raw `dump local` rows (text or binary tests)."""

from __future__ import annotations

import numpy as np

from ftmodes.io.convert import PAIR_COLUMNS, WALL_COLUMNS

PAIR_COL = {n: i for i, n in enumerate(PAIR_COLUMNS)}
WALL_COL = {n: i for i, n in enumerate(WALL_COLUMNS)}


def assert_snapshot_matches_rows(part, pair: np.ndarray, wall: np.ndarray) -> None:
    """``part``: the contacts.nc rows of one snapshot (particle-particle first, then particle-wall);
    ``pair``/``wall``: that snapshot's dump rows in LIGGGHTS' column order. Every stored field must equal
    the value the dump holds (branch from the two centres; walls: kind 2, branch particle minus contact)."""
    pp, pw = part.isel(contact=slice(0, len(pair))), part.isel(contact=slice(len(pair), None))
    np.testing.assert_array_equal(pp["id_i"], pair[:, PAIR_COL["id_i"]])
    np.testing.assert_array_equal(pp["id_j"], pair[:, PAIR_COL["id_j"]])
    np.testing.assert_array_equal(pp["overlap"], pair[:, PAIR_COL["delta"]])
    np.testing.assert_array_equal(pp["branch"], pair[:, 3:6] - pair[:, 0:3])
    np.testing.assert_array_equal(pp["contact_point"], pair[:, 19:22])
    np.testing.assert_array_equal(pp["force_normal"], pair[:, 12:15])
    np.testing.assert_array_equal(pp["force_tangential"], pair[:, 15:18])
    np.testing.assert_array_equal(pw["kind"], 2)
    np.testing.assert_array_equal(pw["id_i"], wall[:, WALL_COL["id_p"]])
    np.testing.assert_array_equal(pw["branch"], wall[:, 0:3] - wall[:, 3:6])
    np.testing.assert_array_equal(pw["overlap"], wall[:, WALL_COL["delta"]])
