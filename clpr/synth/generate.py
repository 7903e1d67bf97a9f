"""``clpr synth``: generate the benchmark into a PointNetVLAD-format root, atomically.

Output: ``<out>/<env>/<run>/pointcloud_20m_10overlap/<t>.bin`` (training submaps) and
``pointcloud_20m/<t>.bin`` (test submaps) with their location CSVs, ``<out>/<env>/layout.json``
(evaluation style, thresholds, runs, test regions) and ``<out>/benchmark.json`` (what made it).
Every scan is a pure function of (seed, environment, run, index), so results do not depend on
the number of worker processes.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

import clpr
from clpr.data import pointnetvlad as pnv
from clpr.data.layout import LAYOUT_FILE, EnvironmentLayout
from clpr.data.preprocess import preprocess
from clpr.errors import ClprError
from clpr.io.atomic import staging_dir, write_json
from clpr.io.workers import worker_results
from clpr.synth.environments import ENVIRONMENTS, EnvironmentSpec, get_environment
from clpr.synth.plan import TEST, TRAIN, ScanJob, plan_environment
from clpr.synth.presets import Preset, get_preset
from clpr.synth.preview import render_environment
from clpr.synth.primitives import World
from clpr.synth.sensors import simulate, to_local
from clpr.synth.variation import Lane, draw_lane, run_world
from clpr.synth.worlds import BaseWorld, generate_world

GENERATOR_VERSION = 1  # bump when a change alters generated scans
MANIFEST = "benchmark.json"
FOLDERS = {
    TRAIN: ("pointcloud_20m_10overlap", "pointcloud_locations_20m_10overlap.csv"),
    TEST: ("pointcloud_20m", "pointcloud_locations_20m.csv"),
}


@dataclass
class RunContext:
    world: World
    lane: Lane
    dropout: float


@dataclass
class EnvContext:
    spec: EnvironmentSpec
    base: BaseWorld
    runs: dict[int, RunContext]
    sensor: object


def _env_rng(seed: int, env: str, *extra: int) -> np.random.Generator:
    env_id = list(ENVIRONMENTS).index(env)
    return np.random.default_rng([seed, env_id, *extra])


def build_environment(spec: EnvironmentSpec, preset: Preset, seed: int):
    """World, per-run worlds and the scan plan of one environment (deterministic from seed)."""
    rng = _env_rng(seed, spec.name)
    base = generate_world(spec.world, preset.route_m[spec.name], rng)
    margin = 2.0 * spec.preprocess.crop_radius_m
    jobs, segments = plan_environment(spec, preset, margin, rng)
    runs = {}
    for k in sorted({j.run_index for j in jobs}):
        run_rng = _env_rng(seed, spec.name, k, 1)
        runs[k] = RunContext(
            run_world(base, spec.variation, run_rng),
            draw_lane(spec.variation, run_rng),
            float(run_rng.uniform(*spec.variation.dropout)),
        )
    sensor = spec.sensor.scaled(preset.sensor_scale) if preset.sensor_scale != 1 else spec.sensor
    return EnvContext(spec, base, runs, sensor), jobs, segments


def simulate_job(ctx: EnvContext, job: ScanJob, seed: int) -> np.ndarray:
    """One preprocessed (4096, 3) cloud."""
    local, rng = raw_scan(ctx, job, seed)
    spec = ctx.spec
    return preprocess(local, spec.preprocess, rng, source=f"{spec.name}/{job.run}/{job.index}")


def raw_scan(ctx: EnvContext, job: ScanJob, seed: int) -> tuple[np.ndarray, np.random.Generator]:
    """The sensor-frame points of one scan before preprocessing, and the scan's random stream
    (preprocessing continues it)."""
    spec, run = ctx.spec, ctx.runs[job.run_index]
    rng = _env_rng(seed, spec.name, job.run_index, 2, job.index, 0 if job.split == TRAIN else 1)
    reach = spec.preprocess.crop_radius_m + 2.0
    points, centre, heading = simulate(
        ctx.sensor, run.world, ctx.base.route, job.s, run.lane, reach, rng=rng, dropout=run.dropout
    )
    v = spec.variation
    tilt = np.radians(v.tilt_deg)
    yaw = heading + np.radians(rng.uniform(-v.heading_jitter_deg, v.heading_jitter_deg))
    local = to_local(
        points, centre, ctx.sensor.height_m, yaw, rng.uniform(-tilt, tilt), rng.uniform(-tilt, tilt)
    )
    return local, rng


_WORKER: dict = {}


def _init_worker(contexts: dict, seed: int) -> None:
    # One BLAS thread per process (clpr.io.workers): the caster's matrices are small, more
    # threads only contend with the other workers (measured: 26 -> 56 scans/s on 2 cores).
    _WORKER.update(contexts=contexts, seed=seed)


def _work(job: ScanJob) -> tuple[ScanJob, np.ndarray]:
    return job, simulate_job(_WORKER["contexts"][job.env], job, _WORKER["seed"])


def _layout(
    spec: EnvironmentSpec, jobs: list[ScanJob], segments, base: BaseWorld
) -> EnvironmentLayout:
    train_runs = sorted({j.run for j in jobs if j.split == TRAIN})
    test_runs = sorted({j.run for j in jobs if j.split == TEST})
    boxes = []
    for (
        lo,
        hi,
    ) in segments:  # the bounding box of each test stretch, as (n_min, e_min, n_max, e_max)
        xy, _ = base.route.pose(np.linspace(lo, hi, 50))
        boxes.append((*xy.min(axis=0).round(2).tolist(), *xy.max(axis=0).round(2).tolist()))
    return EnvironmentLayout(
        spec.name,
        spec.eval_style,
        spec.thresholds,
        tuple(train_runs),
        tuple(test_runs),
        *FOLDERS[TRAIN],
        *FOLDERS[TEST],
        tuple(boxes),
    )


def manifest_for(preset: Preset, seed: int, envs: list[str]) -> dict:
    return {
        "generator": "clpr.synth",
        "generator_version": GENERATOR_VERSION,
        "clpr_version": clpr.__version__,
        "preset": preset.name,
        "seed": seed,
        "environments": envs,
        "preset_config": asdict(preset),
    }


def existing_matches(out: Path, manifest: dict) -> bool:
    path = out / MANIFEST
    if not path.is_file():
        return False
    try:
        old = json.loads(path.read_text())
    except json.JSONDecodeError:
        return False
    keys = ("generator_version", "preset", "seed", "environments", "preset_config")
    return all(old.get(k) == manifest.get(k) for k in keys)


def generate(
    out: Path,
    preset_name: str,
    seed: int = 0,
    envs: list[str] | None = None,
    workers: int = 2,
    force: bool = False,
    *,
    progress: bool = True,
) -> dict:
    """Generate the benchmark into ``out``; returns the manifest (with scan counts)."""
    preset = get_preset(preset_name)
    envs = list(envs or ENVIRONMENTS)
    specs = [get_environment(e) for e in envs]
    if workers < 1:
        raise ClprError(f"--workers must be >= 1, got {workers}")
    manifest = manifest_for(preset, seed, envs)
    built = {s.name: build_environment(s, preset, seed) for s in specs}
    contexts = {name: ctx for name, (ctx, _, _) in built.items()}
    jobs = [j for _, (_, js, _) in built.items() for j in js]
    with staging_dir(out, force=force) as tmp:
        rows = _write_scans(tmp, jobs, contexts, seed, workers, progress, label=preset.name)
        _write_csvs(tmp, rows)
        for name, (ctx, js, segments) in built.items():
            write_json(
                tmp / name / LAYOUT_FILE, _layout(ctx.spec, js, segments, ctx.base).to_json()
            )
        manifest["scans"] = {name: len(js) for name, (_, js, _) in built.items()}
        for name in built:
            render_environment(tmp, name, tmp / "previews" / f"{name}.png")
        write_json(tmp / MANIFEST, manifest)
    return manifest


def _write_scans(tmp: Path, jobs, contexts, seed, workers, progress, *, label) -> dict:
    rows: dict[tuple[str, str, str], list] = {}
    bar = tqdm(
        total=len(jobs),
        desc=f"synth {label}",
        unit="scan",
        disable=None if progress else True,  # None: a bar on a terminal only, quiet in logs
        dynamic_ncols=True,
        mininterval=0.5,
    )
    with worker_results(_work, jobs, workers, _init_worker, (contexts, seed), 4) as results:
        try:
            for job, cloud in results:
                folder, _ = FOLDERS[job.split]
                path = tmp / job.env / job.run / folder / f"{job.timestamp_us}.bin"
                path.parent.mkdir(parents=True, exist_ok=True)
                pnv.write_cloud(path, cloud)
                ctx = contexts[job.env]
                at = np.array([job.s])
                xy, _ = ctx.base.route.pose(at, ctx.runs[job.run_index].lane(at))
                rows.setdefault((job.env, job.run, job.split), []).append(
                    (job.index, job.timestamp_us, xy[0])
                )
                bar.update()
        finally:
            bar.close()
    return rows


def _write_csvs(tmp: Path, rows: dict) -> None:
    for (env, run, split), entries in rows.items():
        entries.sort(key=lambda e: e[0])
        _, csv_name = FOLDERS[split]
        stamps = np.array([e[1] for e in entries], np.int64)
        # Positions as [northing, easting] = [y, x] of the world plane, in metres.
        pos = np.array([[e[2][1], e[2][0]] for e in entries])
        pnv.write_locations(tmp / env / run / csv_name, stamps, pos)


def generate_or_reuse(
    out: Path,
    preset_name: str,
    seed: int = 0,
    envs: list[str] | None = None,
    workers: int = 2,
    force: bool = False,
    *,
    progress: bool = True,
) -> tuple[dict, bool]:
    """(manifest, reused): an existing output made with the same preset, seed, environments and
    generator version is reused; a different one is refused unless ``force`` (never silently
    overwritten)."""
    for name in envs or []:
        get_environment(name)  # unknown names fail before anything is touched
    wanted = manifest_for(get_preset(preset_name), seed, list(envs or ENVIRONMENTS))
    out = Path(out)
    if out.exists() and not force:
        if existing_matches(out, wanted):
            return json.loads((out / MANIFEST).read_text()), True
        raise ClprError(
            f"{out} already exists and was not made by this preset/seed; "
            "pass --force to replace it or choose another --out"
        )
    return generate(out, preset_name, seed, envs, workers, force=force, progress=progress), False
