"""Shared pieces of the command line: input errors, argument types, where the shipped profiles are."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]


def profiles_dir() -> Path:
    """Where the shipped profiles live: $CUFFGUARD_PROFILES, or profiles/ beside the code."""
    return Path(os.environ.get("CUFFGUARD_PROFILES", REPO_ROOT / "profiles"))


def web_dir() -> Path:
    """Where the browser pages live: $CUFFGUARD_WEB, or web/ beside the code."""
    return Path(os.environ.get("CUFFGUARD_WEB", REPO_ROOT / "web"))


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
