"""The command line end to end, through the real entry point (subprocess): exit codes, one-line
errors, no partial output."""

import subprocess
import sys

import pytest


def clpr(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "clpr.cli", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_list_shows_every_registered_name_under_its_kind():
    from clpr import registry

    res = clpr("list")
    assert res.returncode == 0
    lines = {line.split(":")[0].strip(): line for line in res.stdout.splitlines() if ":" in line}
    for kind in registry.KINDS:
        listed = [n.strip() for n in lines[kind].split(":", 1)[1].split(",")]
        assert listed == registry.names(kind), kind
    assert "kdf" in registry.names("methods") and "synth" in registry.names("datasets")


@pytest.mark.parametrize(
    "args, message",
    [
        (("synth", "--preset", "huge"), "unknown preset 'huge'; valid: tiny, small, regime, full"),
        (("synth", "--preset", "tiny", "--env", "mars"), "unknown environment 'mars'"),
        (
            ("prepare", "oxfordx", "/nonexistent"),
            "unknown dataset 'oxfordx'; valid: helipr, inhouse, kitti, mulran, oxford, scans, "
            "synth, wildplaces",
        ),
        (("prepare", "synth", "/nonexistent"), "/nonexistent: dataset root not found"),
        (("list", "widgets"), "unknown kind 'widgets'"),
    ],
)
def test_user_errors_are_one_line_with_exit_code_2(tmp_path, args, message):
    res = clpr(*args, cwd=tmp_path)
    assert res.returncode == 2
    assert res.stderr.strip().startswith("error: ") and message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # nothing left behind


def test_synth_prepare_baseline_and_reuse(tmp_path):
    out = tmp_path / "bench"
    res = clpr("synth", "--preset", "tiny", "--out", out, "--env", "urban", "--env", "unseen")
    assert res.returncode == 0, res.stderr
    again = clpr("synth", "--preset", "tiny", "--out", out, "--env", "urban", "--env", "unseen")
    assert again.returncode == 0 and "reusing" in again.stdout
    other = clpr("synth", "--preset", "tiny", "--seed", "3", "--out", out, "--env", "urban")
    assert other.returncode == 2 and "pass --force" in other.stderr
    prep = tmp_path / "prep"
    res = clpr("prepare", "synth", out, "--out", prep)
    assert res.returncode == 0, res.stderr
    assert (prep / "urban.train.npz").is_file() and (prep / "unseen.eval.npz").is_file()
    assert clpr("prepare", "synth", out, "--out", prep, "--reuse").stdout.count("reusing") == 1
    res = clpr("baseline", prep)
    assert res.returncode == 0, res.stderr
    from clpr.eval.baselines import evaluate_baseline

    expected = {r.env: r for r in evaluate_baseline(prep, "ring_height")}
    printed = {}
    for line in res.stdout.splitlines():
        cells = [c.strip() for c in line.replace("│", "|").split("|") if c.strip()]
        if cells and cells[0] in expected:
            printed[cells[0]] = cells
    assert set(printed) == {"urban", "unseen"}  # only the generated environments
    for env, row in expected.items():  # the table shows what the baseline computes
        assert printed[env][2] == f"{row.recall_at_1:.1f}" and printed[env][4] == str(
            row.num_queries
        )
    # recorded, it is the floor `clpr results` holds the records of runs on this data to
    from clpr.data.artifacts import read_index
    from clpr.results.floor import floors_under
    from clpr.results.record import prepared_identity

    results = tmp_path / "results"
    res = clpr("baseline", prep, "--record", results)
    assert res.returncode == 0 and "floor recorded" in res.stdout, res.stderr
    floors = floors_under(results)
    assert list(floors) == [prepared_identity(read_index(prep))]
    assert floors[prepared_identity(read_index(prep))] == pytest.approx(
        {env: row.recall_at_1 for env, row in expected.items()}, abs=1e-4)  # fmt: skip
    assert clpr("baseline", prep, "--record", results).returncode == 0  # the same: kept


def test_corrupt_scan_fails_prepare_without_output(tmp_path, tiny_root):
    import shutil

    root = tmp_path / "copy"
    shutil.copytree(tiny_root / "urban", root / "urban")
    victim = next((root / "urban" / "run_00" / "pointcloud_20m").glob("*.bin"))
    victim.write_bytes(victim.read_bytes()[:1000])
    res = clpr("prepare", "synth", root, "--out", tmp_path / "prep")
    # prepare stats every scan for the input hash: a wrong size is refused there, naming the file
    assert not (tmp_path / "prep").exists()
    assert len(res.stderr.strip().splitlines()) == 1
    assert "expected 98304 bytes, got 1000" in res.stderr
    assert res.returncode == 2 and victim.name in res.stderr and "truncated" in res.stderr


def test_train_validates_config_and_never_overwrites_a_run(tmp_path, tiny_prepared):
    res = clpr(
        "train",
        "--protocol",
        "synth-2step",
        "--prepared",
        tiny_prepared,
        "--out",
        tmp_path / "run",
        "optim.nope=1",
    )
    assert res.returncode == 2 and "unknown config key 'optim.nope'" in res.stderr
    assert not (tmp_path / "run").exists()
    (tmp_path / "run").mkdir()
    res = clpr(
        "train",
        "--protocol",
        "synth-2step",
        "--prepared",
        tiny_prepared,
        "--out",
        tmp_path / "run",
        "optim.epochs=1",
    )
    assert res.returncode == 2 and "already exists; pass --force" in res.stderr
    res = clpr("train", "--protocol", "nine-step", "--out", tmp_path / "other")
    assert res.returncode == 2 and "unknown protocol 'nine-step'" in res.stderr
