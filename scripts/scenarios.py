"""Run the simulated patient's scenarios in the MuJoCo stand-in; write their figures and the guidance table.

    .venv/bin/python scripts/scenarios.py [--maps demo|reference|FILE ...] [--scenario NAME ...] [--duration S]
                                          [--out docs/figures/scenarios] [--json FILE]

Each scenario runs for the whole of its plan (or --duration s) at 500 Hz, simulated as fast as possible, on the demo
patient's placement; exp1 in fixed_ar at -90, exp2 in fixed_position at [60, 40], the others free. Maps: `demo`
(profiles/demo, threshold 2.4 %) and `reference` (the published BATON maps in ../shared, imported as
`cuffguard maps import-baton` does, threshold 2.4 %). Prints one markdown row per run (docs/control.md's table).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
BATON = REPO.parent / "shared" / "reference" / "baton" / "strain_maps"
MODES: dict[str, dict[str, Any]] = {
    "exp1": {"mode": "fixed_ar", "mode_ar_deg": -90.0},
    "exp2": {"mode": "fixed_position", "mode_pe_deg": 60.0, "mode_se_deg": 40.0},
}
PLACEMENT_FIELDS = ("R_base_shoulder", "p_base_shoulder_m", "upper_arm_length_m", "body_mass_kg")


def run(name: str, maps_path: Path, threshold: float, duration_s: float | None, log_path: Path) -> dict[str, Any]:
    """One session of scenario `name`; its summary (controller.control.log_reader.summarize)."""
    from controller.backends import get_scenario
    from controller.control.backend_options import MujocoOptions
    from controller.control.config import PatientPlacement, SessionConfig
    from controller.control.log_reader import read_log, summarize
    from controller.control.session import run_session

    profile = json.loads((REPO / "profiles" / "demo" / "patient.json").read_text())
    duration = duration_s or get_scenario(name).duration_s + 1.0
    config = SessionConfig(
        patient=PatientPlacement(name="demo", **{k: profile[k] for k in PLACEMENT_FIELDS}),
        maps_path=maps_path,
        threshold=threshold,
        backend=MujocoOptions(scenario=name),  # type: ignore[arg-type]
        duration_s=duration,
        realtime=False,
        log_path=log_path,
        **MODES.get(name, {}),
    )
    run_session(config)
    return summarize(read_log(log_path))


def row(maps: str, s: dict[str, Any]) -> str:
    g = s["guidance"]
    ret = f"{max(g['episodes_s']):.2f}" if g["episodes_s"] else "-"
    safe = "; safe state: " + "; ".join(s["safe_state_entries"]) if s["safe_state_entries"] else ""
    return (
        f"| {s['scenario']} | {maps} | {s['duration_s']:.0f} | {g['time_guided_s']:.1f} "
        f"| {g['entries']} / {g['exits']} "
        f"| {g['first_entry_s'] if g['first_entry_s'] is None else round(g['first_entry_s'], 2)} "
        f"| {g['deepest_deg']:.2f} ({g['deepest_map_deg']:.2f}) | {g['peak_torque_nm']:.2f} "
        f"| {g['max_torque_step_nm']:.3f} | {ret} |{safe}"
    )


def main() -> None:
    from controller.backends import SCENARIOS
    from controller.maps import StrainMapSet

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--maps", nargs="+", default=["demo", "reference"], help="demo, reference or files")
    parser.add_argument("--scenario", nargs="+", default=[n for n in SCENARIOS if n not in ("explore", "passive")])
    parser.add_argument("--duration", type=float, help="seconds per session (default: the scenario's plan + 1 s)")
    parser.add_argument("--threshold", type=float, default=2.4, help="percent strain (default 2.4)")
    parser.add_argument("--out", type=Path, help="write each session's figure here (<maps>-<scenario>.png)")
    parser.add_argument("--json", type=Path, help="write the summaries here")
    args = parser.parse_args()
    summaries: list[dict[str, Any]] = []
    print("| scenario | maps | s | guided s | entries / exits | first entry s | deepest deg (map deg) "
          "| peak torque Nm | max step Nm | longest return s |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for maps in args.maps:
            if maps == "demo":
                path = REPO / "profiles" / "demo" / "strainmaps.npz"
            elif maps == "reference":
                path = Path(tmp) / "reference.npz"
                StrainMapSet.from_baton(BATON).save(path)
            else:
                path = Path(maps)
            for name in args.scenario:
                log_path = Path(tmp) / f"{maps.replace('/', '_')}-{name}.mcap"
                s = run(name, path, args.threshold, args.duration, log_path)
                s["maps"] = maps
                summaries.append(s)
                print(row(maps, s), flush=True)
                if args.out:
                    from app.log_figure import plot_session
                    from controller.control.log_reader import read_log

                    args.out.mkdir(parents=True, exist_ok=True)
                    plot_session(read_log(log_path), args.out / f"{Path(maps).stem}-{name}.png")
    if args.json:
        args.json.write_text(json.dumps(summaries, indent=2))


if __name__ == "__main__":
    main()
