"""Behaviours a planted bug slipped past (issue 13), pinned from hand-worked cases: CAN bit stuffing and
the adaptive refinement's neighbour rule."""
from __future__ import annotations

from trunk_tools.protocol.frame_bits import stuff_bits
from trunk_tools.sweep.adaptive import AdaptiveParams, next_points


def test_a_stuff_bit_starts_the_next_run_of_equal_bits() -> None:
    # 00000 1111: after five 0s the transmitter inserts a 1, which with the next four 1s makes five equal
    # bits, so a second stuff bit (a 0) follows: 00000[1]1111[0].
    assert stuff_bits([0] * 5 + [1] * 4) == 2
    assert stuff_bits([1] * 5 + [0] * 4) == 2
    # Three 1s after the stuff bit make only four: one stuff bit.
    assert stuff_bits([0] * 5 + [1] * 3) == 1
    # 00000[1]1111[0]0000[1]: the chain goes on through the alternating runs.
    assert stuff_bits([0] * 5 + [1] * 4 + [0] * 4) == 3


def test_a_boundary_spreads_refinement_to_the_rows_on_both_sides() -> None:
    # Rows 0, 2 and 3 agree at their run columns 0 and 8; row 1 changes label between columns 0 and 4.
    # Its boundary may cross rows 0 and 2 (the rows next to it, above and below) between their run
    # points, so both get their middle column 4; row 3, two rows away, does not.
    rows = [{0: "f", 8: "f"}, {0: "f", 4: "s", 8: "s"}, {0: "f", 8: "f"}, {0: "f", 8: "f"}]
    todo = set(next_points(rows, AdaptiveParams(neighbours=True)))
    assert (0, 4) in todo
    assert (2, 4) in todo
    assert (1, 2) in todo          # the row's own boundary is split
    assert not any(r == 3 for r, _ in todo)
    assert (1, 6) not in todo      # 4..8 agree in row 1 and no neighbour changes there
    # Without the neighbour rule only the row's own boundary is refined.
    assert set(next_points(rows, AdaptiveParams(neighbours=False))) == {(1, 2)}
