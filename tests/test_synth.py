"""The embedded benchmark: format, determinism, revisit variation, split hygiene, round trip."""

import json

import numpy as np
import pytest

from clpr.data import pointnetvlad as pnv
from clpr.data.artifacts import load_eval_set, load_training_set
from clpr.data.layout import read_layout
from clpr.errors import ClprError
from clpr.synth.environments import ENVIRONMENTS, get_environment
from clpr.synth.generate import build_environment, generate, simulate_job
from clpr.synth.plan import TEST, TRAIN
from clpr.synth.presets import get_preset


def test_every_environment_is_written_in_pointnetvlad_format(tiny_root):
    manifest = json.loads((tiny_root / "benchmark.json").read_text())
    assert manifest["environments"] == list(ENVIRONMENTS)
    for env in ENVIRONMENTS:
        layout = read_layout(tiny_root / env)
        for run in layout.test_runs:
            scans = pnv.list_run(tiny_root, env, run, layout.test_folder, layout.test_csv)
            cloud = pnv.read_cloud(tiny_root / scans.rel_paths[0])
            assert cloud.shape == (4096, 3) and np.abs(cloud).max() <= 1.0
            assert np.all(np.diff(scans.timestamps) > 0)
        assert (tiny_root / "previews" / f"{env}.png").stat().st_size > 10_000


def test_layouts_mirror_the_real_protocols(tiny_root):
    urban, campus, unseen = (read_layout(tiny_root / e) for e in ("urban", "campus", "unseen"))
    assert urban.eval_style == "multi_session" and urban.thresholds.test_m == 25.0
    assert urban.thresholds.train_negative_m == 50.0
    assert campus.eval_style == "single_session" and campus.thresholds.time_window_s == 90.0
    assert campus.train_runs == ("run_01",) and campus.test_runs == ("run_02", "run_03")
    assert unseen.train_runs == () and unseen.thresholds.test_m == 3.0


def test_generation_is_deterministic_and_independent_of_workers(tmp_path):
    a = generate(tmp_path / "a", "tiny", seed=5, envs=["suburb"], workers=1, progress=False)
    b = generate(tmp_path / "b", "tiny", seed=5, envs=["suburb"], workers=2, progress=False)
    assert a["scans"] == b["scans"]
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*.bin"))
    assert files and all(
        (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes() for f in files
    )


def test_seed_changes_the_world():
    preset = get_preset("tiny")
    spec = get_environment("urban")
    ctx0, jobs0, _ = build_environment(spec, preset, 0)
    ctx1, _, _ = build_environment(spec, preset, 1)
    assert not np.array_equal(ctx0.base.static.boxes.cx[:5], ctx1.base.static.boxes.cx[:5])


def test_revisits_differ_like_real_runs():
    """Two runs at the same place see moved cars and different foliage, yet stay similar."""
    preset = get_preset("tiny")
    spec = get_environment("suburb")
    ctx, jobs, _ = build_environment(spec, preset, 0)
    cars = [ctx.runs[k].world.boxes.kind == 7 for k in (0, 1)]
    cx = [ctx.runs[k].world.boxes.cx[c] for k, c in zip((0, 1), cars)]
    shared = np.isin(np.round(cx[0], 6), np.round(cx[1], 6)).mean()
    assert 0.3 < shared < 0.95  # persistent cars are kept, the rest change
    assert ctx.runs[0].lane.offset != ctx.runs[1].lane.offset
    test = [j for j in jobs if j.split == TEST]
    first = [j for j in test if j.run_index == 0][0]
    other = min((j for j in test if j.run_index == 1), key=lambda j: abs(j.s - first.s))
    a, b = simulate_job(ctx, first, 0), simulate_job(ctx, other, 0)
    assert not np.allclose(a, b)


def test_training_never_sees_test_regions(tiny_prepared, tiny_root):
    for env in ("urban", "campus"):
        ts = load_training_set(tiny_prepared / f"{env}.train.npz", tiny_root)
        es = load_eval_set(tiny_prepared / f"{env}.eval.npz", tiny_root)
        test_xy = np.concatenate([r.positions for r in es.runs])
        gap = np.min(np.linalg.norm(ts.positions[:, None] - test_xy[None], axis=2))
        margin = 2 * get_environment(env).preprocess.crop_radius_m
        assert gap > margin - 10  # margin of two crop radii (minus along-track jitter)


def test_prepared_artifacts_load_back_and_have_positives(tiny_prepared, tiny_root):
    index = json.loads((tiny_prepared / "prepared.json").read_text())
    assert set(index["environments"]) == set(ENVIRONMENTS)
    for env, entry in index["environments"].items():
        es = load_eval_set(tiny_prepared / entry["eval"], tiny_root)
        assert es.num_queries() > 0
        if env != "unseen":
            ts = load_training_set(tiny_prepared / entry["train"], tiny_root)
            assert (ts.positives.counts() > 0).mean() > 0.9
    assert "train" not in index["environments"]["unseen"]


def test_unknown_preset_and_environment(tmp_path):
    with pytest.raises(ClprError, match="unknown preset 'huge'; valid: tiny, small, regime, full"):
        generate(tmp_path / "x", "huge")
    with pytest.raises(ClprError, match="unknown environment 'mars'"):
        generate(tmp_path / "x", "tiny", envs=["mars"])
    assert not (tmp_path / "x").exists()


def test_existing_output_is_never_overwritten(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("precious")
    with pytest.raises(ClprError, match="already exists; pass --force"):
        generate(out, "tiny", envs=["unseen"], progress=False)
    assert (out / "notes.txt").read_text() == "precious"
    assert [p.name for p in tmp_path.iterdir()] == ["mine"]  # no partial folder left


def test_full_preset_is_large_enough_to_separate_methods():
    """>= 300 database places and >= 300 queries per environment (binomial SE < 3 points)."""
    from clpr.synth.plan import in_segments  # noqa: F401  (plan only: no scan is simulated)

    preset = get_preset("full")
    for name, spec in ENVIRONMENTS.items():
        _, jobs, _ = build_environment(spec, preset, 0)
        test = [j for j in jobs if j.split == TEST]
        per_run = {}
        for j in test:
            per_run.setdefault(j.run, []).append(j)
        if spec.eval_style == "multi_session":
            assert min(len(v) for v in per_run.values()) >= 300, name
        else:
            length = preset.route_m[name]
            for run_jobs in per_run.values():
                first_lap = sum(j.s < length for j in run_jobs)
                assert first_lap >= 300 and len(run_jobs) - first_lap >= 300, name
        assert any(j.split == TRAIN for j in jobs) == spec.trainable
