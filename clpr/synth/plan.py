"""Which scans each run takes, where, and when: the benchmark's schedule (pure, no geometry)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clpr.synth.environments import EnvironmentSpec
from clpr.synth.presets import Preset

TRAIN, TEST = "train", "test"
_DAY_US = 86_400 * 1_000_000
_EPOCH_US = 1_700_000_000 * 1_000_000  # Nov 2023, as integer microseconds like Oxford's names


@dataclass(frozen=True)
class ScanJob:
    env: str
    run: str
    run_index: int
    split: str  # "train" or "test"
    index: int  # position in the run's CSV
    s: float  # distance driven since the run started, m (s mod loop length = place)
    timestamp_us: int


def test_segments(length: float, fraction: float) -> list[tuple[float, float]]:
    """Two test stretches of the loop (PointNetVLAD-style test regions)."""
    half = fraction * length / 2
    return [(0.1 * length, 0.1 * length + half), (0.6 * length, 0.6 * length + half)]


def in_segments(s: np.ndarray, segments, length: float, margin: float = 0.0) -> np.ndarray:
    place = np.mod(s, length)
    hit = np.zeros(len(place), bool)
    for lo, hi in segments:
        hit |= (place >= lo - margin) & (place < hi + margin)
    return hit


def _positions(length: float, laps: int, spacing: float, jitter: float, rng) -> np.ndarray:
    s = np.arange(0.0, laps * length, spacing)
    return np.sort(s + rng.uniform(-jitter, jitter, len(s)).clip(-spacing / 3, spacing / 3))


def _jobs(env: str, run: str, k: int, split: str, s: np.ndarray, speed: float) -> list[ScanJob]:
    start = _EPOCH_US + k * _DAY_US
    stamps = start + np.round(np.maximum(s, 0) / speed * 1e6).astype(np.int64)
    stamps += np.arange(len(s))  # strictly increasing even if two positions coincide
    return [
        ScanJob(env, run, k, split, i, float(x), int(t)) for i, (x, t) in enumerate(zip(s, stamps))
    ]


def plan_environment(
    spec: EnvironmentSpec, preset: Preset, margin_m: float, rng: np.random.Generator
) -> tuple[list[ScanJob], list]:
    """Scan jobs of one environment, plus its test segments.

    multi_session: every run gives training submaps outside the test regions (dilated by
    ``margin_m`` so no object seen in training is seen in testing) and test submaps inside them.
    single_session: run_01 (two laps) is for training, run_02 and run_03 (two laps over the test
    regions) are revisit sequences, as MulRan's DCC/Riverside protocol uses 01 vs 02/03.
    unseen: one two-lap sequence, evaluation only (KITTI-style revisits).
    """
    length = preset.route_m[spec.name]
    jitter = spec.variation.along_jitter_m
    if not spec.trainable:
        s = _positions(length, 2, preset.unseen_spacing_m, jitter, rng)
        return _jobs(spec.name, "sequence_00", 0, TEST, s, spec.speed_mps), []
    segments = test_segments(length, preset.test_fraction)
    jobs: list[ScanJob] = []
    if spec.eval_style == "multi_session":
        for k in range(preset.multi_session_runs):
            run = f"run_{k:02d}"
            tr = _positions(length, 1, preset.train_spacing_m, jitter, rng)
            te = _positions(length, 1, preset.test_spacing_m, jitter, rng)
            jobs += _jobs(
                spec.name,
                run,
                k,
                TRAIN,
                tr[~in_segments(tr, segments, length, margin_m)],
                spec.speed_mps,
            )
            jobs += _jobs(
                spec.name, run, k, TEST, te[in_segments(te, segments, length)], spec.speed_mps
            )
        return jobs, segments
    for k, (run, split) in enumerate([("run_01", TRAIN), ("run_02", TEST), ("run_03", TEST)]):
        s = _positions(length, 2, preset.revisit_spacing_m, jitter, rng)
        keep = (
            ~in_segments(s, segments, length, margin_m)
            if split == TRAIN
            else in_segments(s, segments, length)
        )
        jobs += _jobs(spec.name, run, k, split, s[keep], spec.speed_mps)
    return jobs, segments
