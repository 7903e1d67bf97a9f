"""Shared fixtures: a tiny synthetic benchmark (generated once per session) and format writers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from clpr.data import pointnetvlad as pnv

# The cheapest continual protocols, for tests that only need "a protocol with two steps".
TINY_2STEP = str(Path(__file__).parent / "protocols" / "tiny-2step.yaml")
TINY_JOINT = str(Path(__file__).parent / "protocols" / "tiny-joint.yaml")
# What the engine's free-memory check sees in tests: an idle CI machine's (24 GB), not whatever
# the host has free at the moment (a sweep beside the suite made a batch.max=256 test warn, and
# the suite turns warnings into errors). tests/test_footprint.py checks the real reading.
TEST_FREE_BYTES = 20 * 2**30


@pytest.fixture(autouse=True)
def _fixed_free_memory(request, monkeypatch):
    if request.module.__name__.rsplit(".", 1)[-1] != "test_footprint":
        monkeypatch.setattr("clpr.engine.footprint.available_bytes", lambda device: TEST_FREE_BYTES)


@pytest.fixture(scope="session")
def tiny_root(tmp_path_factory) -> Path:
    from clpr.synth.generate import generate

    root = tmp_path_factory.mktemp("bench") / "synth-tiny"
    generate(root, "tiny", seed=0, workers=2, progress=False)
    return root


@pytest.fixture(scope="session")
def tiny_prepared(tiny_root, tmp_path_factory) -> Path:
    from clpr.data.prepare import write_prepared
    from clpr.datasets.synth import prepare_synth

    out = tmp_path_factory.mktemp("prep") / "synth-tiny-prepared"
    write_prepared(out, "synth", lambda _: prepare_synth(tiny_root))
    return out


def random_cloud(rng: np.random.Generator, n: int = pnv.NUM_POINTS) -> np.ndarray:
    return rng.uniform(-1, 1, size=(n, 3))


def write_run(
    root: Path,
    env: str,
    run: str,
    positions,
    folder="pointcloud_20m",
    csv="pointcloud_locations_20m.csv",
    seed: int = 0,
    t0: int = 1_000_000,
) -> list[int]:
    """A PointNetVLAD run with hand-placed positions (northing, easting); returns timestamps."""
    rng = np.random.default_rng(seed)
    (root / env / run / folder).mkdir(parents=True, exist_ok=True)
    stamps = [t0 + 1_000_000 * i for i in range(len(positions))]
    for t in stamps:
        pnv.write_cloud(root / env / run / folder / f"{t}.bin", random_cloud(rng))
    pnv.write_locations(root / env / run / csv, np.array(stamps), np.asarray(positions, float))
    return stamps
