"""Guidance figures from per-tick arrays (controller/control/guidance_metrics.py), on arrays made by hand."""

from __future__ import annotations

import numpy as np
import pytest

from controller.control.guidance_metrics import depth_deg, describe, guidance_figures


def test_entries_exits_episodes_and_time_guided() -> None:
    t = np.arange(10) * 0.5  # s
    unsafe = np.array([0, 1, 1, 0, 0, 1, 1, 1, 0, 1], dtype=bool)  # two closed episodes, one open at the end
    alpha = np.tile([0.0, 90.0, 30.0], (10, 1))
    ref = alpha.copy()
    ref[6, 2] = 34.0  # 4 deg of SE on an unsafe tick
    ref[3, 2] = 80.0  # a safe tick does not count
    tau = np.zeros((10, 3))
    tau[5:8, 1] = [1.0, 3.0, 2.0]
    g = guidance_figures(t, unsafe, alpha, ref, tau)
    assert (g.entries, g.exits) == (3, 2)
    assert g.episodes_s == (1.0, 1.5) and g.first_entry_s == 0.5 and g.first_exit_s == 1.5
    assert g.time_guided_s == pytest.approx(6 * 0.5)
    assert g.deepest_deg == pytest.approx(4.0) and g.deepest_map_deg == pytest.approx(4.0)
    assert g.peak_torque_nm == 3.0 and g.max_torque_step_nm == 2.0
    assert g.as_dict()["max_return_s"] == 1.5
    assert "3 zone entries, 2 guided exits" in describe(g.as_dict())


def test_depth_is_the_arm_direction_angle_not_the_map_distance_near_se_0() -> None:
    deep, deep_map = depth_deg(np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 90.0, 2.0]]))
    assert deep_map[0] == pytest.approx(90.0)  # on the map, far apart
    assert deep[0] == pytest.approx(2.0 * np.sqrt(2.0), rel=1e-3)  # the arm barely turns (2 deg from straight down)


def test_no_zone_no_figures() -> None:
    g = guidance_figures(np.arange(3.0), np.zeros(3, bool), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)))
    assert g.entries == 0 and g.first_entry_s is None and describe(g.as_dict()) == "guidance: no zone entered"


def test_time_guided_splits_into_zones_and_range_limits() -> None:
    t = np.arange(8) * 0.25  # s
    unsafe = np.array([0, 1, 1, 1, 0, 1, 1, 0], dtype=bool)
    outside = np.array([0, 0, 0, 1, 0, 1, 1, 0], dtype=bool)  # ticks 3, 5, 6 beyond the range of motion
    alpha = np.tile([0.0, 90.0, 30.0], (8, 1))
    g = guidance_figures(t, unsafe, alpha, alpha, np.zeros((8, 3)), outside_rom=outside)
    assert g.time_in_zones_s == pytest.approx(2 * 0.25) and g.time_at_range_limits_s == pytest.approx(3 * 0.25)
    assert g.time_in_zones_s + g.time_at_range_limits_s == pytest.approx(g.time_guided_s)
    assert "0.50 s by strain zones, 0.75 s at range limits" in describe(g.as_dict())
    old = guidance_figures(t, unsafe, alpha, alpha, np.zeros((8, 3)))  # a log that does not say: no split
    assert old.time_in_zones_s is None and "by strain zones" not in describe(old.as_dict())
