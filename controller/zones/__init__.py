"""Unsafe zones: the grid points of each strain map above a threshold, clustered and enclosed by ellipses.

Modules:
    ellipse    Ellipse: one zone on one map (inside: (p - c)^T A (p - c) < 1), closest boundary point
    mvee       mvee: the minimum-volume enclosing ellipse of a point set (Khachiyan)
    zone_set   ZoneSet: the zones of every map for one threshold, with a versioned JSON form; thresholds
    compute    compute_zones: DBSCAN clusters of unsafe grid points -> ellipses; unsafe_mask, zone_metrics

Import the public names from here (controller.zones), not from the modules.
"""

from controller.zones.compute import ZoneMetrics, compute_zones, unsafe_mask, zone_metrics
from controller.zones.ellipse import Ellipse, closest_point_local, local_closest_beta
from controller.zones.mvee import MVEE, mvee
from controller.zones.zone_set import ZONE_METHODS, Threshold, ZoneMethod, ZoneSet, check_threshold

__all__ = [
    "MVEE",
    "ZONE_METHODS",
    "Ellipse",
    "Threshold",
    "ZoneMethod",
    "ZoneMetrics",
    "ZoneSet",
    "check_threshold",
    "closest_point_local",
    "compute_zones",
    "local_closest_beta",
    "mvee",
    "unsafe_mask",
    "zone_metrics",
]
