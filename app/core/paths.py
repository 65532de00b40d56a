"""Where the shipped files are: the profiles and the browser pages (beside the code, or from the environment)."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def profiles_dir() -> Path:
    """Where the shipped profiles live: $CUFFGUARD_PROFILES, or profiles/ beside the code."""
    return Path(os.environ.get("CUFFGUARD_PROFILES", REPO_ROOT / "profiles"))


def web_dir() -> Path:
    """Where the browser pages live: $CUFFGUARD_WEB, or web/ beside the code."""
    return Path(os.environ.get("CUFFGUARD_WEB", REPO_ROOT / "web"))


def web_libs_dir() -> Path:
    """Where the browser libraries installed from the npm registry live (scripts/web_libs.sh installs them at
    setup, never into the repository): $CUFFGUARD_WEB_LIBS, or .cache/web-libs beside the code."""
    return Path(os.environ.get("CUFFGUARD_WEB_LIBS", REPO_ROOT / ".cache" / "web-libs"))
