"""ZoneSet: the unsafe zones of a strain-map set for one threshold, per map, with a versioned JSON form.

zones[i] is the tuple of Ellipse of the map at zones.ar[i] (degrees). The grid axes (ar, pe, se, degrees)
and the threshold the zones were computed for travel with them, so a zone file says what it means.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from controller.atomic_file import atomic_write
from controller.errors import ZoneError
from controller.zones.ellipse import Ellipse

FORMAT = "cuffguard-zones"
VERSION = 1
ZoneMethod = Literal["mvee", "tight"]  # controller.zones.compute: one ellipse per cluster, or split until tight
ZONE_METHODS: tuple[ZoneMethod, ...] = get_args(ZoneMethod)

Threshold = float | Mapping[str, float]


def check_threshold(threshold: Threshold, tendons: tuple[str, ...]) -> float | dict[str, float]:
    """A validated copy of a threshold (percent strain): one number, or one per tendon (a subset)."""
    if isinstance(threshold, Mapping):
        if not threshold:
            raise ZoneError(f"a per-tendon threshold needs at least one tendon of {list(tendons)}")
        unknown = sorted(set(threshold) - set(tendons))
        if unknown:
            raise ZoneError(f"unknown tendons {unknown} in the threshold; available: {list(tendons)}")
        return {name: _check_one(value, f"threshold[{name!r}]") for name, value in threshold.items()}
    return _check_one(threshold, "threshold")


def _check_one(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ZoneError(f"{name} must be a number (percent strain), got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value < 0.0 or value > 100.0:
        raise ZoneError(f"{name} must be a finite strain in percent in [0, 100], got {value}")
    return value


@dataclass(frozen=True, eq=False)
class ZoneSet:
    """Per-map unsafe zones. ar, pe, se: grid axes in degrees; zones: one tuple of Ellipse per map."""

    ar: np.ndarray
    pe: np.ndarray
    se: np.ndarray
    threshold: float | dict[str, float]
    method: str
    zones: tuple[tuple[Ellipse, ...], ...]
    tendons: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        for name in ("ar", "pe", "se"):
            axis = np.array(getattr(self, name), dtype=float).reshape(-1)
            if len(axis) < 2 or not np.all(np.isfinite(axis)) or np.any(np.diff(axis) <= 0):
                raise ZoneError(f"zone set axis {name} must be >= 2 finite increasing degrees, got {axis}")
            axis.flags.writeable = False
            object.__setattr__(self, name, axis)
        if len(self.zones) != len(self.ar):
            raise ZoneError(f"zone set has {len(self.zones)} maps of zones for {len(self.ar)} AR values")
        if self.method not in ZONE_METHODS:
            raise ZoneError(f"unknown zone method {self.method!r}; available: {list(ZONE_METHODS)}")
        object.__setattr__(self, "zones", tuple(tuple(z) for z in self.zones))
        object.__setattr__(self, "tendons", tuple(self.tendons))

    def __getitem__(self, i: int) -> tuple[Ellipse, ...]:
        return self.zones[i]

    def __len__(self) -> int:
        return len(self.zones)

    def __iter__(self) -> Iterator[tuple[Ellipse, ...]]:
        return iter(self.zones)

    @property
    def count(self) -> int:
        """Total number of ellipses over all maps."""
        return sum(len(z) for z in self.zones)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "method": self.method,
            "threshold": self.threshold,
            "tendons": list(self.tendons),
            "ar": self.ar.tolist(),
            "pe": self.pe.tolist(),
            "se": self.se.tolist(),
            "zones": [[e.to_dict() for e in z] for z in self.zones],
        }

    def to_json(self) -> str:
        """Versioned JSON; floats are written exactly (repr), so from_json(to_json()) is exact."""
        return json.dumps(self.to_dict(), allow_nan=False)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ZoneSet:
        if not isinstance(data, Mapping) or data.get("format") != FORMAT:
            raise ZoneError(f"not a cuffguard zone set (expected format {FORMAT!r})")
        version = data.get("version")
        if not isinstance(version, int) or version > VERSION or version < 1:
            raise ZoneError(f"zone set version {version!r} is not supported (this cuffguard reads 1..{VERSION})")
        try:
            tendons = tuple(str(t) for t in data.get("tendons", ()))
            threshold = check_threshold(data["threshold"], tendons or tuple(data["threshold"]))
            zones = tuple(tuple(Ellipse.from_dict(e) for e in z) for z in data["zones"])
            return cls(
                ar=np.asarray(data["ar"], dtype=float),
                pe=np.asarray(data["pe"], dtype=float),
                se=np.asarray(data["se"], dtype=float),
                threshold=threshold,
                method=str(data["method"]),
                zones=zones,
                tendons=tendons,
            )
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, ZoneError):
                raise
            raise ZoneError(f"malformed zone set: {exc!r}") from exc

    @classmethod
    def from_json(cls, text: str) -> ZoneSet:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ZoneError(f"zone set is not valid JSON: {exc}") from exc
        return cls.from_dict(data)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write atomically: a crash leaves the old file or the new one, never part of one."""
        data = self.to_json().encode("utf-8")
        atomic_write(path, lambda f: f.write(data))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ZoneSet:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise ZoneError(f"cannot read zone file {path}: {exc.strerror}") from exc
        return cls.from_json(text)

    def __repr__(self) -> str:
        return (
            f"ZoneSet({len(self)} maps, AR {self.ar[0]:g}..{self.ar[-1]:g} deg, {self.count} ellipses, "
            f"threshold={self.threshold}, method={self.method!r})"
        )
