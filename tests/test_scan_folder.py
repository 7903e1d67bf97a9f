"""``clpr prepare scans``: a folder of scans with a TUM trajectory or KITTI poses, prepared like
every dataset, the bad cases refused in one line naming the file; and such an environment used
to extend a trained run."""

import json
import math
import shutil

import numpy as np
import pytest
from real_fixtures import raw_scan

from clpr.cli import main
from clpr.data.artifacts import load_eval_set, load_training_set, read_index
from clpr.eval.retrieval import revisit_flags

T0 = 1_700_000_000.0  # seconds
RADIUS, LAP, SCANS, SPACING_S = 20.0, 24, 30, 5.0  # a loop and a quarter, a scan every 5 s


def _loop(i: int) -> tuple[float, float]:
    angle = 2 * math.pi * i / LAP
    return RADIUS * math.cos(angle), RADIUS * math.sin(angle)


def write_tum_sequence(seq_dir, scans=SCANS, extra_scan_at=None, far_pose=True, npy=True):
    """Scans named by time (``<s>.<fraction>``) along the loop and a TUM trajectory at 10 Hz
    (so each scan's pose is the one at its own time); ``far_pose``: one more pose 1000 s after
    the last scan, matching none; ``extra_scan_at``: a scan at that time, far from any pose."""
    (seq_dir / "scans").mkdir(parents=True)
    times = [T0 + SPACING_S * i for i in range(scans)]
    for i, t in enumerate(times):
        x, y = _loop(i)
        cloud = raw_scan((x, y), seed=i)
        name = seq_dir / "scans" / f"{t:.6f}"
        np.save(name.with_suffix(".npy"), cloud) if npy else cloud.tofile(name.with_suffix(".bin"))
    if extra_scan_at is not None:
        np.save(seq_dir / "scans" / f"{extra_scan_at:.6f}.npy", raw_scan((0, 0), seed=99))
    rows = []
    for k in range(int(SPACING_S * (scans - 1) * 10) + 1):  # 10 Hz
        t = T0 + k / 10
        x, y = _loop(k / 10 / SPACING_S)
        rows.append(f"{t:.6f} {x:.4f} {y:.4f} 0.5 0 0 0 1")
    if far_pose:
        rows.append(f"{times[-1] + 1000:.6f} 0 0 0 0 0 0 1")
    (seq_dir / "trajectory.txt").write_text("# timestamp tx ty tz qx qy qz qw\n" + "\n".join(rows))
    return times


def _prepare(monkeypatch, root, out, *extra):
    monkeypatch.setattr("sys.argv", ["clpr", "prepare", "scans", str(root), "--out", str(out),
                                     "--workers", "1", *map(str, extra)])  # fmt: skip
    try:
        main()
    except SystemExit as exc:
        if exc.code:
            raise


def _refused(monkeypatch, capsys, root, out) -> str:
    with pytest.raises(SystemExit) as exc:
        _prepare(monkeypatch, root, out)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    assert not out.exists()
    return err


def test_a_tum_loop_prepares_with_its_known_revisits(tmp_path, monkeypatch):
    root, out = tmp_path / "mycity", tmp_path / "prepared"
    write_tum_sequence(root / "loop")
    _prepare(monkeypatch, root, out, "--env", "mycity")
    index = read_index(out)
    entry = index["environments"]["mycity"]
    assert entry["eval_style"] == "single_session" and entry["dataset"] == "scans"
    assert entry["options"]["tolerance_s"] == 0.05  # the settings, recorded
    scans_root = out / "scans"
    es = load_eval_set(out / entry["eval"], scans_root)
    run = es.runs[0]
    assert len(run) == SCANS
    expected = np.array([[_loop(i)[1], _loop(i)[0]] for i in range(SCANS)])  # [y, x]: z up
    np.testing.assert_allclose(run.positions, expected, atol=1e-3)
    flags = revisit_flags(run.positions, run.timestamps / 1e6, 10.0, 90.0)
    # scan q's database ends 85 s before it ([:tt + 1]); the loop closes at scan 24 (120 s):
    # scans 23.. find a neighbour of the first lap (5.2 m apart) among scans 0..q-17
    assert list(np.flatnonzero(flags)) == list(range(23, SCANS))
    ts = load_training_set(out / entry["train"], scans_root)
    assert len(ts) == SCANS and all(len(ts.positives[i]) for i in range(len(ts)))


def test_bad_scan_folders_are_refused_in_one_line_naming_the_file(tmp_path, monkeypatch, capsys):
    root, out = tmp_path / "a", tmp_path / "out"
    times = write_tum_sequence(root / "loop", extra_scan_at=T0 + 500)
    err = _refused(monkeypatch, capsys, root, out)
    assert f"{T0 + 500:.6f}.npy: no pose within 0.05 s" in err and "drop_unmatched" in err
    (root / "environment.yaml").write_text("drop_unmatched: true\n")
    _prepare(monkeypatch, root, out)  # the scan without a pose dropped, the rest kept
    es = load_eval_set(out / "a.eval.npz", out / "scans")
    assert len(es.runs[0]) == len(times)
    shutil.rmtree(out)
    (root / "environment.yaml").write_text("tolerance: 1\n")
    assert "environment.yaml: key 'tolerance'" in _refused(monkeypatch, capsys, root, out)
    (root / "environment.yaml").unlink()
    trajectory = root / "loop" / "trajectory.txt"
    lines = trajectory.read_text().splitlines()
    trajectory.write_text("\n".join([lines[0], lines[2], lines[1], *lines[3:]]))
    assert "trajectory.txt: pose 2: timestamps must increase" in _refused(
        monkeypatch, capsys, root, out
    )
    (root / "loop" / "scans" / "000001.npy").write_bytes(b"")  # named by index, no times.txt
    assert "000001.npy: '000001' looks like an index" in _refused(monkeypatch, capsys, root, out)
    (tmp_path / "empty").mkdir()
    assert "no <sequence>/scans folder" in _refused(monkeypatch, capsys, tmp_path / "empty", out)
    missing = _refused(monkeypatch, capsys, tmp_path / "missing", out)
    assert "missing: not found; expected" in missing


def write_kitti_sequence(seq_dir, scans=SCANS):
    """KITTI-style: 000000.bin.., times.txt (s) and poses.txt (3x4, camera frame: y down, so the
    ground plane is x-z)."""
    (seq_dir / "scans").mkdir(parents=True)
    poses, times = [], []
    for i in range(scans):
        x, z = _loop(i)
        raw_scan((x, z), seed=i).tofile(seq_dir / "scans" / f"{i:06d}.bin")
        poses.append(" ".join(map(str, [1, 0, 0, x, 0, 1, 0, -1.5, 0, 0, 1, z])))
        times.append(f"{SPACING_S * i:.6f}")
    (seq_dir / "poses.txt").write_text("\n".join(poses) + "\n")
    (seq_dir / "times.txt").write_text("\n".join(times) + "\n")


def test_kitti_poses_with_a_times_file_prepare_and_a_count_mismatch_is_refused(
    tmp_path, monkeypatch, capsys
):
    root, out = tmp_path / "k", tmp_path / "out"
    write_kitti_sequence(root / "drive")
    _prepare(monkeypatch, root, out)
    es = load_eval_set(out / "k.eval.npz", out / "scans")
    expected = np.array([[_loop(i)[1], _loop(i)[0]] for i in range(SCANS)])  # [z, x]: y up
    np.testing.assert_allclose(es.runs[0].positions, expected, atol=1e-3)
    flags = revisit_flags(es.runs[0].positions, es.runs[0].timestamps / 1e6, 10.0, 90.0)
    assert list(np.flatnonzero(flags)) == list(range(23, SCANS))
    shutil.rmtree(out)
    poses = root / "drive" / "poses.txt"
    poses.write_text("\n".join(poses.read_text().splitlines()[:-1]) + "\n")
    assert "poses.txt: 29 poses for 30 scans" in _refused(monkeypatch, capsys, root, out)


def test_two_sequences_of_one_area_give_a_multi_session_environment(tmp_path, monkeypatch):
    root, out = tmp_path / "two", tmp_path / "out"
    write_tum_sequence(root / "monday", scans=LAP, far_pose=False)
    write_tum_sequence(root / "tuesday", scans=LAP, far_pose=False, npy=False)
    _prepare(monkeypatch, root, out)
    entry = read_index(out)["environments"]["two"]
    assert entry["eval_style"] == "multi_session"
    es = load_eval_set(out / entry["eval"], out / "scans")
    assert [r.name for r in es.runs] == ["monday", "tuesday"]
    truth = es.matches[(1, 0)]  # every tuesday scan has monday's scan of its place
    assert all(i in truth[i] for i in range(LAP))


def test_a_trained_run_extends_with_a_prepared_scan_folder(
    trained_run, tiny_prepared, tmp_path, monkeypatch
):
    from clpr.engine.train import extend_protocol
    from clpr.run import RunFolder

    prepared = tmp_path / "prepared"
    shutil.copytree(tiny_prepared, prepared)
    write_tum_sequence(tmp_path / "mycity" / "loop")
    _prepare(monkeypatch, tmp_path / "mycity", prepared, "--add")
    parent = trained_run("method.name=kdf")
    extend_protocol(parent, "mycity", tmp_path / "extended", prepared, progress=False)
    matrix = RunFolder(tmp_path / "extended").recall()
    assert matrix["environments"][-1] == "mycity" and len(matrix["steps"]) == 3
    assert all(v is not None for v in matrix["recall_at_1"][-1])  # every environment evaluated
    before = RunFolder(parent).recall()["recall_at_1"]
    assert matrix["recall_at_1"][:2] == [row + [None] for row in before]
    assert json.loads((tmp_path / "extended" / "parent.json").read_text())["steps"] == 2
