"""The 16 scanline directions (dx, dy) of semi-global matching (Hirschmüller, PAMI 2008): the
paths along which the semi-global methods aggregate and along which ``fill`` looks for valid
neighbours. The first 4 and 8 are the 4- and 8-path sets."""

__all__ = ["DIRECTIONS"]

DIRECTIONS = (
    (1, 0), (-1, 0), (0, 1), (0, -1),
    (1, 1), (-1, 1), (1, -1), (-1, -1),
    (2, 1), (-2, 1), (2, -1), (-2, -1), (1, 2), (-1, 2), (1, -2), (-1, -2),
)  # fmt: skip
