"""Shared pieces of the command line: input errors and argument types."""

from __future__ import annotations

import argparse
import math


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit status 2."""


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from exc
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value
