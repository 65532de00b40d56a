"""The session's backend options: a tagged union (MujocoOptions | FriOptions) validated at the boundary, the FRI
period tied to the control rate, and configs stored before the union still read."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from pydantic import ValidationError

from controller.control.backend_options import FriOptions, MujocoOptions
from controller.control.config import PatientPlacement, SessionConfig

REPO = Path(__file__).resolve().parents[1]
PROFILE = json.loads((REPO / "profiles" / "demo" / "patient.json").read_text())


def config(**fields: Any) -> SessionConfig:
    base = {"patient": PatientPlacement.from_profile(PROFILE), "maps_path": "m.npz", "log_path": "s.mcap"}
    return SessionConfig.model_validate(base | fields)


def test_the_default_is_the_stand_in_and_the_kind_selects_the_model() -> None:
    assert config().backend == MujocoOptions(scenario="exp3", seed=0)
    fri = config(backend={"kind": "fri", "port": 30201, "robot_host": "192.170.10.2"}).backend
    assert isinstance(fri, FriOptions) and fri.port == 30201 and fri.send_period_ms == 2
    assert fri.timeout_s == pytest.approx(0.010) and fri.period_s == pytest.approx(0.002)


def test_a_config_round_trips_through_json() -> None:
    cfg = config(backend=FriOptions(port=30210, send_period_ms=1), rate_hz=1000.0)
    assert SessionConfig.model_validate_json(cfg.model_dump_json()) == cfg


@pytest.mark.parametrize(
    ("backend", "match"),
    [
        ({"kind": "ros"}, "does not match any of the expected tags"),
        ({"kind": "fri", "port": 0}, "greater than or equal to 1"),
        ({"kind": "fri", "scenario": "exp3"}, "Extra inputs are not permitted"),
        ({"kind": "mujoco", "port": 30200}, "Extra inputs are not permitted"),
        ({"kind": "fri", "robot_host": "a b"}, "should match pattern"),
        ({"kind": "fri", "send_period_ms": 0}, "greater than or equal to 1"),
        ({"kind": "fri", "connect_timeout_s": float("nan")}, "finite number"),
        ({"kind": "mujoco", "scenario": "dance"}, "Input should be"),
    ],
)
def test_bad_backend_options_are_refused(backend: dict[str, Any], match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        config(backend=backend)


def test_the_fri_period_sets_the_control_rate_and_runs_in_real_time() -> None:
    with pytest.raises(ValidationError, match=r"rate_hz 1000 must be .* = 500 Hz"):
        config(backend={"kind": "fri"}, rate_hz=1000.0)
    with pytest.raises(ValidationError, match="realtime must be true"):
        config(backend={"kind": "fri"}, realtime=False)
    assert config(backend={"kind": "fri", "send_period_ms": 4}, rate_hz=250.0).dt == pytest.approx(0.004)


def test_a_config_stored_before_the_union_is_read_as_the_stand_in() -> None:
    old = config().model_dump(mode="json")
    del old["backend"]
    old |= {"backend": "mujoco", "scenario": "explore", "seed": 7}
    assert SessionConfig.model_validate(old).backend == MujocoOptions(scenario="explore", seed=7)
    assert config(scenario="exp1").backend == MujocoOptions(scenario="exp1")


def test_towards_a_real_robot_the_friction_term_is_off_unless_the_config_sets_it() -> None:
    # the stand-in's joint friction is cancelled by default; a real iiwa's is unidentified (config.py says why)
    sim = config().null_space
    assert sim.enabled and sim.friction_viscous_nm_s_rad > 0 and sim.friction_coulomb_nm > 0
    for backend in ({"kind": "fri"}, FriOptions()):
        ns = config(backend=backend).null_space
        assert ns.enabled and ns.friction_viscous_nm_s_rad == 0.0 and ns.friction_coulomb_nm == 0.0
        assert ns.stiffness_nm_rad == sim.stiffness_nm_rad  # the rest of the law as on the stand-in
    kept = config(backend={"kind": "fri"}, null_space={"stiffness_nm_rad": 2.0}).null_space
    assert kept.stiffness_nm_rad == 2.0 and kept.friction_coulomb_nm == 0.0
    identified = config(backend={"kind": "fri"}, null_space={"friction_viscous_nm_s_rad": 1.5}).null_space
    assert identified.friction_viscous_nm_s_rad == 1.5  # identified on the robot: set explicitly, kept


def test_session_run_flags_for_a_real_robot() -> None:
    from app.cli import build_parser
    from app.cli.common import UsageError
    from app.cli.session import config_from_args

    def cfg(*flags: str) -> SessionConfig:
        return config_from_args(build_parser().parse_args(["session", "run", "--log", "s.mcap", *flags]))

    plain = cfg("--backend", "fri")  # the port as --help says: FRI's 30200 (found: 'port: Input should be ...')
    assert isinstance(plain.backend, FriOptions) and plain.backend.port == 30200
    assert plain.null_space.friction_viscous_nm_s_rad == 0.0
    identified = cfg("--backend", "fri", "--joint-friction", "0.8,0.3").null_space
    assert (identified.friction_viscous_nm_s_rad, identified.friction_coulomb_nm) == (0.8, 0.3)
    for bad in ("1", "nan,0", "30,0", "a,b"):
        with pytest.raises(UsageError, match="--joint-friction"):
            cfg("--backend", "fri", "--joint-friction", bad)
