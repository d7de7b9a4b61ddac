"""argparse types for the plant's command line: numbers checked where they enter, one-line usage errors."""

from __future__ import annotations

import argparse

SEED_MAX = 2**64 - 1  # one entropy word of numpy's SeedSequence


def ranged(lo: float, hi: float, integer: bool = False):
    """A number in [lo, hi]; text, NaN and values outside are refused with argparse's usage error."""
    def conv(text: str):
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if integer else 'a number'}") from None
        if not lo <= v <= hi:  # also NaN
            raise argparse.ArgumentTypeError(f"{text} outside [{lo}, {hi}]" if integer else f"{text} outside [{lo:g}, {hi:g}]")
        return v
    return conv


SEED = ranged(0, SEED_MAX, integer=True)
