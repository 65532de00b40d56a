"""Run the thesis's three experiments in the MuJoCo stand-in and write their figures and summaries.

    .venv/bin/python scripts/experiments.py [--maps FILE] [--out docs/figures] [--duration 20]

exp1: AR held at -90 (fixed_ar), PE and SE free; exp2: PE, SE held at [60, 40] (fixed_position), AR free from 22;
exp3: all free. Default maps: the reference (BATON) maps when ../shared is there (their zones lie where the
scenarios go), else the demo maps. Threshold 2.4 %.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from app.log_figure import plot_session
from controller.control.backend_options import MujocoOptions
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.log_reader import read_log, summarize
from controller.control.session import run_session
from controller.maps import StrainMapSet

REPO = Path(__file__).resolve().parents[1]
BATON = REPO.parent / "shared" / "reference" / "baton" / "strain_maps"
EXPERIMENTS = {
    "exp1": {"mode": "fixed_ar", "mode_ar_deg": -90.0},
    "exp2": {"mode": "fixed_position", "mode_pe_deg": 60.0, "mode_se_deg": 40.0},
    "exp3": {"mode": "free"},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--maps", type=Path, help="strain-map file (default: reference maps, else demo)")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "figures")
    parser.add_argument("--duration", type=float, default=20.0, help="seconds per experiment")
    args = parser.parse_args()
    profile = json.loads((REPO / "profiles" / "demo" / "patient.json").read_text())
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        maps_path = args.maps
        if maps_path is None and BATON.is_dir():
            maps_path = Path(tmp) / "baton.npz"
            StrainMapSet.from_baton(BATON).save(maps_path)
        maps_path = maps_path or REPO / "profiles" / "demo" / "strainmaps.npz"
        for name, mode in EXPERIMENTS.items():
            log_path = Path(tmp) / f"{name}.mcap"
            config = SessionConfig(
                patient=PatientPlacement.from_profile(profile, name="demo"),
                maps_path=maps_path,
                backend=MujocoOptions(scenario=name),
                duration_s=args.duration,
                realtime=False,
                log_path=log_path,
                **mode,
            )
            run_session(config)
            log = read_log(log_path)
            plot_session(log, args.out / f"{name}.png")
            s = summarize(log)
            actual = log.field("/shoulder/angles", "actual")
            error = log.field("/shoulder/angles", "reference") - actual
            raw = log.field("/shoulder/angles", "reference_raw") - actual
            depth = np.linalg.norm(raw[:, 1:], axis=1)  # on the map (PE, SE)
            tau = log.field("/shoulder/torques", "tau")
            guided = np.linalg.norm(error, axis=1) > 0.5
            toward = float(np.mean(np.sum(tau[guided] * error[guided], axis=1) > 0)) if guided.any() else float("nan")
            print(
                f"{name}: unsafe {100 * s['fraction_unsafe']:.1f} % of {s['duration_s']:.0f} s; deepest "
                f"{depth.max():.2f} deg (PE, SE) past the safe reference, AR {np.abs(raw[:, 0]).max():.2f} deg; "
                "torques toward the reference on "
                f"{100 * toward:.1f} % of guided ticks; largest shoulder-torque change "
                f"{np.abs(np.diff(tau, axis=0)).max():.3f} Nm per tick; max |tau| "
                f"{', '.join(f'{k} {v:.2f}' for k, v in s['max_shoulder_torque_nm'].items())} Nm; "
                f"max strain {s['max_strain_percent']:.2f} %"
            )


if __name__ == "__main__":
    main()
