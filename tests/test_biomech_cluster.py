"""Strain-map generation on a Dask cluster: a local cluster of 2 workers gives the same maps as one process, a
worker killed mid-job loses and doubles nothing, no one without the cluster's certificate can use it, and a
cohort CSV becomes one file per patient (resumed, not redone)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest
from distributed import Client, LocalCluster

from app.cli import main
from controller.biomech import GenerationRequest, ModelSpec, generate, parse_axis
from controller.biomech.cluster import open_cluster
from controller.biomech.cohort import read_patients
from controller.errors import BiomechError
from controller.maps import StrainMapSet

AR, PE, SE = parse_axis("ar", "-90:90:10"), parse_axis("pe", "20:60:4"), parse_axis("se", "30:70:4")


def test_a_worker_killed_mid_job_loses_and_doubles_no_slice(tmp_path: Path) -> None:
    request = GenerationRequest(ModelSpec(), AR, PE, SE)
    expected = generate(request, tmp_path / "one.npz", progress=False)[0]  # in this process
    calls: list[int] = []
    with open_cluster(2) as client:
        victim = next(iter(client.run(os.getpid).values()))  # one worker's pid

        def kill_a_worker_after_the_first_slice(done: int, total: int) -> None:
            calls.append(done)
            if len(calls) == 1:
                os.kill(victim, signal.SIGKILL)

        got = generate(
            request,
            tmp_path / "two.npz",
            progress=False,
            on_progress=kill_a_worker_after_the_first_slice,
            client=client,
        )[0]
        assert victim not in client.run(os.getpid).values()  # its nanny started a new one
    assert len(calls) == len(AR) and calls[-1] == len(AR) * len(PE) * len(SE)  # each slice recorded once
    assert np.array_equal(got.valid, expected.valid)
    assert np.allclose(got.strain[got.valid], expected.strain[expected.valid], atol=1e-12)
    assert sorted(os.listdir(tmp_path)) == ["one.npz", "two.npz"]  # no checkpoint left


def test_the_local_cluster_refuses_a_client_without_its_certificate() -> None:
    with open_cluster(1) as client:
        address = client.scheduler.address
        assert address.startswith("tls://127.0.0.1:")
        with pytest.raises((OSError, TimeoutError, TypeError, ValueError)):
            Client(address, timeout=3)


def test_a_scheduler_address_is_checked() -> None:
    with pytest.raises(BiomechError, match="expected an address like tls://host:8786"), open_cluster(1, "localhost"):
        pass


def test_cohort_csv_to_one_file_per_patient_and_a_rerun_redoes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "patients.csv"
    csv.write_text("id,upper_arm_length_m,body_mass_kg,notes\np01,0.28,70,a\np02,0.33,90,b\n")
    out = tmp_path / "cohort"
    out.mkdir()
    argv = ["maps", "cohort", str(csv), "--out", str(out), "--ar", "-10:10:10", "--pe", "20:28:4", "--se", "30:34:4"]
    argv += ["--activation", "0,0.2", "--workers", "2", "--quiet"]
    assert main(argv) == 0
    assert sorted(os.listdir(out)) == ["p01.npz", "p02.npz"]
    levels = StrainMapSet.load_levels(out / "p02.npz")
    assert [s.meta.activation for s in levels] == [0.0, 0.2]
    assert levels[0].meta.details["upper_arm_length_m"] == 0.33 and levels[0].meta.details["body_mass_kg"] == 90.0
    before = {p: p.stat().st_mtime_ns for p in out.iterdir()}
    capsys.readouterr()
    assert main(argv) == 0
    assert {p: p.stat().st_mtime_ns for p in out.iterdir()} == before  # already done: not recomputed
    assert "already done" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("id,body_mass_kg\np1,70\n", r"missing column\(s\) \['upper_arm_length_m'\]"),
        ("id,upper_arm_length_m,body_mass_kg\np1,nan,70\n", "line 2: upper_arm_length_m"),
        ("id,upper_arm_length_m,body_mass_kg\np1,0.3,70\np2,2.0,70\n", "line 3: upper_arm_length_m"),
        ("id,upper_arm_length_m,body_mass_kg\n../x,0.3,70\n", "line 2: id"),
        ("id,upper_arm_length_m,body_mass_kg\np1,0.3,70\np1,0.3,71\n", "'p1' appears twice"),
        ("id,upper_arm_length_m,body_mass_kg\n", "no patients"),
    ],
)
def test_a_bad_cohort_file_names_its_line_and_field(tmp_path: Path, text: str, message: str) -> None:
    csv = tmp_path / "patients.csv"
    csv.write_text(text)
    with pytest.raises(BiomechError, match=message):
        read_patients(csv)


def test_generate_runs_on_the_cluster_at_a_given_scheduler_address(tmp_path: Path) -> None:
    # a cluster of its own (as an operator would run `dask scheduler` and `dask worker`), reached by address
    with LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1", dashboard_address=None) as cluster:
        out = tmp_path / "maps.npz"
        argv = ["maps", "generate", "--model", "built-in", "--out", str(out), "--ar", "-10:10:10"]
        argv += ["--pe", "20:28:4", "--se", "30:34:4", "--scheduler", cluster.scheduler_address, "--quiet"]
        assert main(argv) == 0
    axes = (parse_axis("ar", "-10:10:10"), parse_axis("pe", "20:28:4"), parse_axis("se", "30:34:4"))
    here = generate(GenerationRequest(ModelSpec(), *axes), tmp_path / "here.npz", progress=False)[0]
    assert np.allclose(StrainMapSet.load(out).strain, here.strain, atol=1e-12)
