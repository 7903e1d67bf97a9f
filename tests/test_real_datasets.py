"""Real-dataset preparation (Oxford, In-house, MulRan, KITTI) on small fixtures written in the
real on-disk formats with hand-placed poses, the bad cases of each reader, and the paper's
KITTI-generalization protocol run end to end on them."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from real_fixtures import (
    KITTI_PATH,
    KITTI_TR,
    MULRAN_TEST,
    MULRAN_TRAIN,
    P1,
    write_inhouse,
    write_kitti,
    write_mulran,
    write_oxford,
)

from clpr.cli import main
from clpr.data import pointnetvlad as pnv
from clpr.data.artifacts import environment_root, load_eval_set, load_training_set, read_index
from clpr.errors import ClprError
from clpr.protocol import check_prepared, load_protocol


def _clpr(monkeypatch, capsys, argv) -> tuple[int, str, str]:
    monkeypatch.setattr("sys.argv", ["clpr", *map(str, argv)])
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = exc.code or 0
    out, err = capsys.readouterr()
    return code, out, err.strip()


def _run_once(argv) -> None:
    """A clpr command for a module-scoped fixture (no function-scoped monkeypatch there)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("sys.argv", ["clpr", *map(str, argv)])
        try:
            main()
        except SystemExit as exc:
            assert not exc.code


def _ok(monkeypatch, capsys, argv) -> str:
    code, out, err = _clpr(monkeypatch, capsys, argv)
    assert code == 0, err
    return out


def _fails(monkeypatch, capsys, argv) -> str:
    code, _, err = _clpr(monkeypatch, capsys, argv)
    last = err.splitlines()[-1] if err else ""  # after any progress bar the scans had drawn
    assert code == 2 and last.startswith("error: "), err
    return last


def _sets(out, env):
    index = read_index(out)
    entry, root = index["environments"][env], environment_root(index, env)
    ts = load_training_set(out / entry["train"], root) if "train" in entry else None
    es = load_eval_set(out / entry["eval"], root) if "eval" in entry else None
    return ts, es, root


# -- MulRan ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def mulran_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("mulran") / "MulRan"
    write_mulran(root, "DCC", global_pose_run="03")
    write_mulran(root, "RiverSide")  # InCloud's case mismatch: any case is accepted
    return root


@pytest.fixture(scope="module")
def mulran_prepared(mulran_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("mulran-out") / "prepared"
    _run_once(["prepare", "mulran", mulran_root, "--env", "DCC", "Riverside", "--out", out])
    return out


def test_mulran_converts_scans_into_normalised_clouds_and_known_tuples(mulran_prepared):
    ts, es, root = _sets(mulran_prepared, "dcc")
    assert root == (mulran_prepared / "scans").resolve()
    assert len(ts) == len(MULRAN_TRAIN) and ts.run_names == ["run_01"]
    # hand-placed: 3 m apart along x; positives within 10 m, non-negatives within 20 m
    assert ts.positives[0].tolist() == [1, 2] and ts.positives[3].tolist() == [4, 5]
    assert ts.positives[6].tolist() == [7] and ts.non_negatives[0].tolist() == [0, 1, 2]
    assert np.allclose(ts.positions, MULRAN_TRAIN)
    cloud = pnv.read_cloud(root / ts.rel_paths[0])
    assert cloud.shape == (4096, 3) and np.abs(cloud).max() == pytest.approx(1.0, abs=1e-6)
    raw = np.fromfile(root / ts.rel_paths[0], "<f8")
    assert raw.size == 4096 * 3  # float64, the PointNetVLAD format
    assert es.style == "single_session" and [r.name for r in es.runs] == ["run_02", "run_03"]
    # nanosecond file names -> microsecond timestamps, 25 s apart
    assert np.diff(es.runs[0].timestamps).tolist() == [25_000_000] * (len(MULRAN_TEST) - 1)
    # run 03's poses come from global_pose.csv, interpolated at the scan times: exact here
    assert np.allclose(es.runs[1].positions, MULRAN_TEST)
    riverside, _, _ = _sets(mulran_prepared, "riverside")
    assert len(riverside) == len(MULRAN_TRAIN)


def test_mulran_output_does_not_depend_on_the_number_of_workers(
    mulran_root, mulran_prepared, tmp_path, monkeypatch, capsys
):  # noqa: E501
    out = tmp_path / "one-worker"
    _ok(monkeypatch, capsys, ["prepare", "mulran", mulran_root, "--env", "DCC", "--out", out,
                              "--workers", "1"])  # fmt: skip
    ts, _, root = _sets(out, "dcc")
    ts2, _, root2 = _sets(mulran_prepared, "dcc")
    for rel in ts.rel_paths:
        assert (root / rel).read_bytes() == (root2 / rel).read_bytes()


def _mulran_copy(mulran_root, tmp_path):
    root = tmp_path / "MulRan"
    shutil.copytree(mulran_root / "DCC", root / "DCC")
    return root


def test_mulran_bad_inputs(mulran_root, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    argv = ["prepare", "mulran", None, "--env", "DCC", "--out", out]

    def fails(root):
        return _fails(monkeypatch, capsys, [root if a is None else a for a in argv])

    # a truncated scan (not whole float32 x4 rows)
    root = _mulran_copy(mulran_root, tmp_path / "a")
    scan = sorted((root / "DCC/DCC01/Ouster").glob("*.bin"))[2]
    scan.write_bytes(scan.read_bytes()[:-6])
    assert scan.name in fails(root) and "float32" in fails(root)
    # a pose row missing for one scan
    root = _mulran_copy(mulran_root, tmp_path / "b")
    poses = root / "DCC/DCC02/scan_poses.csv"
    lines = poses.read_text().splitlines()
    poses.write_text("\n".join(lines[:3] + lines[4:]) + "\n")
    err = fails(root)
    assert "scan_poses.csv" in err and "no pose row for scan" in err
    # a pose file longer than the scan list
    root = _mulran_copy(mulran_root, tmp_path / "c")
    poses = root / "DCC/DCC02/scan_poses.csv"
    poses.write_text(poses.read_text() + "1999999999999999999," + ",".join(["0"] * 12) + "\n")
    assert "7 scans" in fails(root) and "8 pose rows" in fails(root)
    # a NaN pose
    root = _mulran_copy(mulran_root, tmp_path / "d")
    poses = root / "DCC/DCC01/scan_poses.csv"
    lines = poses.read_text().splitlines()
    lines[1] = lines[1].rsplit(",", 1)[0] + ",nan"
    poses.write_text("\n".join(lines) + "\n")
    assert "row 2: non-finite" in fails(root)
    # a missing run folder, and a missing environment
    root = _mulran_copy(mulran_root, tmp_path / "e")
    shutil.rmtree(root / "DCC/DCC03")
    assert "no folder for run 03" in fails(root)
    assert "Riverside: not found" in _fails(
        monkeypatch, capsys, ["prepare", "mulran", root, "--env", "Riverside", "--out", out]
    )
    assert "unknown MulRan environment 'kaist'" in _fails(
        monkeypatch, capsys, ["prepare", "mulran", root, "--env", "KAIST", "--out", out]
    )
    assert not out.exists()  # no partial output from any failure


def test_raw_scans_with_nan_rows_keep_their_finite_points(
    mulran_root, tmp_path, monkeypatch, capsys
):  # noqa: E501
    root = _mulran_copy(mulran_root, tmp_path)
    scan = sorted((root / "DCC/DCC01/Ouster").glob("*.bin"))[0]
    points = np.fromfile(scan, "<f4").reshape(-1, 4)
    points[::3] = np.nan  # invalid returns, as sensors write them
    points.tofile(scan)
    out = tmp_path / "out"
    _ok(monkeypatch, capsys, ["prepare", "mulran", root, "--env", "DCC", "--out", out])
    ts, _, prepared_root = _sets(out, "dcc")
    assert np.isfinite(pnv.read_cloud(prepared_root / ts.rel_paths[0])).all()
    points[:] = np.nan  # nothing left at all
    points.tofile(scan)
    err = _fails(monkeypatch, capsys, ["prepare", "mulran", root, "--env", "DCC", "--out",
                                       tmp_path / "out2"])  # fmt: skip
    assert scan.name in err and "points left" in err and not (tmp_path / "out2").exists()


# -- KITTI -------------------------------------------------------------------------------------
def test_kitti_positions_are_camera_positions_by_default_and_revisits_are_found(
    tmp_path, monkeypatch, capsys
):
    root = write_kitti(tmp_path / "dataset", "00")
    write_kitti(root, "02", calib=False)
    out = tmp_path / "out"
    log = _ok(monkeypatch, capsys, ["prepare", "kitti", root, "--seq", "00", "2", "--out", out])
    assert "odometry poses/<seq>.txt, camera position" in log
    _, es, root_scans = _sets(out, "kitti_00")
    assert np.allclose(es.runs[0].positions, KITTI_PATH)  # LoGG3D-Net: the camera position
    assert es.runs[0].timestamps.tolist() == [10_000_000 * k for k in range(len(KITTI_PATH))]
    assert es.thresholds.test_m == 3.0 and es.thresholds.time_window_s == 30.0
    assert es.thresholds.test_inclusive  # <= 3 m, as LoGG3D-Net
    from clpr.eval.retrieval import revisit_recall

    run = es.runs[0]
    embeddings = np.asarray(run.positions, np.float32)  # oracle descriptors: positions
    result = revisit_recall(embeddings, run.positions, run.timestamps / 1e6, 3.0, 30.0)
    assert result.num_revisits == 2 and result.recall_at_1 == 100.0  # scans 5 and 7 revisit 0
    out2 = tmp_path / "out2"
    _ok(monkeypatch, capsys, ["prepare", "kitti", root, "--seq", "00", "--out", out2,
                              "--position", "velodyne"])  # fmt: skip
    _, es_v, _ = _sets(out2, "kitti_00")
    tr = np.vstack([np.reshape(KITTI_TR, (3, 4)), [0, 0, 0, 1]])
    expected = np.array([[z + tr[2, 3], x + tr[0, 3]] for z, x in KITTI_PATH])
    assert np.allclose(es_v.runs[0].positions, expected)
    err = _fails(monkeypatch, capsys, ["prepare", "kitti", root, "--seq", "02", "--out",
                                       tmp_path / "o3", "--position", "velodyne"])  # fmt: skip
    assert "calib.txt: no Tr line" in err
    assert "--position must be camera or velodyne" in _fails(
        monkeypatch,
        capsys,
        ["prepare", "kitti", root, "--out", tmp_path / "o4", "--position", "gps"],
    )
    assert "dataset 'kitti' takes no --preprocess" in _fails(
        monkeypatch, capsys, ["prepare", "kitti", root, "--out", tmp_path / "o5",
                              "--preprocess", "incloud"]
    )  # fmt: skip


def test_kitti_semantickitti_poses_and_a_reverse_loop_at_3_m(tmp_path, monkeypatch, capsys):
    """SemanticKITTI's sequences/<seq>/poses.txt wins over poses/<seq>.txt; a reverse-direction
    pass exactly 3 m from the outbound one is a revisit (<= 3 m), 3.01 m is not."""
    path = [(0, 0), (10, 0), (20, 0), (30, 0), (30, 3.0), (20, 3.0), (10, 3.01), (0, 3.0)]
    root = write_kitti(tmp_path / "dataset", "08", path=path)
    rows = [[1, 0, 0, x, 0, 1, 0, 0.25, 0, 0, 1, z] for z, x in path]  # refined: x as given
    (root / "sequences/08/poses.txt").write_text(
        "".join(" ".join(f"{v:.6e}" for v in r) + "\n" for r in rows)
    )
    (root / "poses/08.txt").write_text(  # the odometry file: 1 m off, must not be used
        "".join(" ".join(f"{v:.6e}" for v in r[:3] + [r[3] + 1.0] + r[4:]) + "\n" for r in rows)
    )
    out = tmp_path / "out"
    log = _ok(monkeypatch, capsys, ["prepare", "kitti", root, "--seq", "08", "--out", out])
    assert "SemanticKITTI sequences/<seq>/poses.txt" in log
    _, es, _ = _sets(out, "kitti_08")
    run = es.runs[0]
    assert np.allclose(run.positions, path)
    from clpr.eval.retrieval import revisit_recall

    emb = np.asarray(run.positions, np.float32)
    r = revisit_recall(emb, run.positions, run.timestamps / 1e6, 3.0, 30.0, inclusive=True)
    # scans 10 s apart, window 30 s: scan 5 (20, 3) is 3 m from scan 2 (20, 0) -> revisit;
    # scan 6 (10, 3.01) is 3.01 m from scan 1 -> not; scan 7 (0, 3) is 3 m from scan 0 -> revisit
    assert r.num_revisits == 2
    strict = revisit_recall(emb, run.positions, run.timestamps / 1e6, 3.0, 30.0)
    assert strict.num_revisits == 0  # with < 3 m, neither


def test_kitti_bad_inputs(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    root = write_kitti(tmp_path / "a", "00")
    poses = root / "poses/00.txt"
    poses.write_text(poses.read_text() + poses.read_text().splitlines()[0] + "\n")
    err = _fails(monkeypatch, capsys, ["prepare", "kitti", root, "--seq", "00", "--out", out])
    assert "poses/00.txt" in err and "9 poses rows for 8 scans" in err
    root = write_kitti(tmp_path / "b", "00")
    (root / "sequences/00/times.txt").write_text("0.0\n1.0\n")
    assert "2 times rows for 8 scans" in _fails(
        monkeypatch, capsys, ["prepare", "kitti", root, "--out", out, "--seq", "00"]
    )
    root = write_kitti(tmp_path / "c", "00")
    (root / "sequences/00/velodyne/000003.bin").write_bytes(b"\0" * 20)
    assert "000003.bin" in _fails(
        monkeypatch, capsys, ["prepare", "kitti", root, "--out", out, "--seq", "00"]
    )
    assert "sequences/07/velodyne: not found" in _fails(
        monkeypatch, capsys, ["prepare", "kitti", root, "--out", out, "--seq", "07"]
    )
    assert not out.exists()


# -- Oxford and In-house ------------------------------------------------------------------------
def test_oxford_split_excludes_test_regions_from_training_and_queries_come_from_them(
    tmp_path, monkeypatch, capsys
):
    root = write_oxford(tmp_path / "benchmark_datasets")
    out = tmp_path / "out"
    printed = _ok(monkeypatch, capsys, ["prepare", "oxford", root, "--out", out])
    assert "evaluating all 2 test runs" in printed
    ts, es, env_root = _sets(out, "oxford")
    assert env_root == root.resolve()
    assert len(ts) == 2 * 8  # the 4 submaps per run inside P1 are not trained on
    assert (np.abs(ts.positions[:, 0] - P1[0]) >= 150).all()
    assert es.style == "multi_session" and [len(r) for r in es.runs] == [5, 5]
    # database = every test submap; queries = the 3 inside P1 (with a match in the other run)
    match = es.matches[(0, 1)]
    assert match.counts().tolist()[:3] != [0, 0, 0] and match.counts().tolist()[3:] == [0, 0]
    assert es.num_queries() == 2 * 3


def test_inhouse_environments_regions_and_training_pool(tmp_path, monkeypatch, capsys):
    root = write_inhouse(tmp_path / "benchmark_datasets")
    out = tmp_path / "out"
    _ok(monkeypatch, capsys, ["prepare", "inhouse", root, "--out", out])
    index = read_index(out)
    assert set(index["environments"]) == {"inhouse", "business", "residential", "university"}
    ts, es, _ = _sets(out, "inhouse")
    assert es is None and len(ts) == 2 * 2 * 6  # residential + university, outside the regions
    assert sorted(set(ts.run_names)) == sorted(
        f"{a}_run{r}" for a in ("residential", "university") for r in (1, 2)
    )
    _, business, _ = _sets(out, "business")
    assert business.num_queries() == 2 * 3  # the whole business district is test
    _, residential, _ = _sets(out, "residential")
    assert residential.num_queries() == 2 * 3  # the scan 400 m away is database only


def test_an_unknown_inhouse_environment_and_a_missing_tree_are_named(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    assert "valid: inhouse, business" in _fails(
        monkeypatch, capsys, ["prepare", "inhouse", tmp_path, "--env", "campus", "--out", out]
    )
    err = _fails(monkeypatch, capsys, ["prepare", "oxford", tmp_path, "--out", out])
    assert "oxford: not found" in err and "pointcloud_20m" in err


# -- one folder, several datasets; the paper's protocols ------------------------------------------
def _kitti_sequences(root):
    for seq in ("00", "02", "07", "08"):
        write_kitti(root, seq)
    return root


@pytest.fixture(scope="module")
def real_prepared(mulran_prepared, tmp_path_factory):
    """Oxford, In-house, MulRan and KITTI fixtures in one prepared folder (``--add``)."""
    base = tmp_path_factory.mktemp("real")
    out = base / "real-prepared"
    shutil.copytree(mulran_prepared, out)
    for argv in (
        ["oxford", write_oxford(base / "bd")],
        ["inhouse", write_inhouse(base / "bd")],
        ["kitti", _kitti_sequences(base / "kitti"), "--seq", "00", "02", "07", "08"],
    ):
        _run_once(["prepare", *argv, "--out", out, "--add"])
    return out


def test_add_keeps_each_environment_with_its_own_root(real_prepared):
    index = read_index(real_prepared)
    assert set(index["environments"]) >= {"oxford", "dcc", "riverside", "inhouse", "kitti_00"}
    assert environment_root(index, "oxford").name == "bd"
    assert environment_root(index, "kitti_00") == (real_prepared / "scans").resolve()
    assert not list(real_prepared.glob(".add-*"))  # the staging folders are gone


def test_add_refuses_an_existing_environment_and_a_failed_add_changes_nothing(
    real_prepared, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "copy"
    shutil.copytree(real_prepared, out)
    before = (out / "prepared.json").read_text()
    root = write_kitti(tmp_path / "kitti", "00")
    err = _fails(monkeypatch, capsys, ["prepare", "kitti", root, "--seq", "00", "--out", out,
                                       "--add"])  # fmt: skip
    assert "already has environment 'kitti_00'" in err
    (root / "sequences/00/velodyne/000001.bin").write_bytes(b"\0" * 20)
    write_kitti(root, "05")
    (root / "sequences/05/velodyne/000004.bin").write_bytes(b"\0" * 20)
    _fails(monkeypatch, capsys, ["prepare", "kitti", root, "--seq", "05", "--out", out, "--add"])
    assert (out / "prepared.json").read_text() == before
    assert not (out / "scans" / "kitti_05").exists() and not list(out.glob(".add-*"))


def test_missing_artifacts_are_named_with_the_command_that_makes_them(mulran_prepared):
    protocol = load_protocol("4step")
    from clpr.errors import ClprError

    with pytest.raises(ClprError) as info:
        check_prepared(protocol, mulran_prepared)
    assert "oxford" in str(info.value) and "clpr prepare oxford BENCHMARK_DATASETS" in str(
        info.value
    )


def test_kitti_generalization_protocol_runs_end_to_end_on_the_fixtures(
    real_prepared, tmp_path, monkeypatch, capsys
):
    run = tmp_path / "run"
    _ok(monkeypatch, capsys, [
        "train", "--protocol", "kitti-generalization", "--prepared", real_prepared, "--out", run,
        "method.name=kdf", "optim.epochs=1", "optim.initial_epochs=1", "batch.initial=4",
        "memory.pairs=4", "eval.batch=8",
    ])  # fmt: skip
    recall = json.loads((run / "recall_matrix.json").read_text())
    names = recall["environments"]
    assert names == ["oxford", "dcc", "riverside", "inhouse"] + [
        f"kitti_{s}" for s in ("00", "02", "07", "08")
    ]
    final = np.array(recall["recall_at_1"], dtype=float)[-1]
    assert np.isfinite(final).all() and ((final >= 0) & (final <= 100)).all()


def test_mulran_pose_stream_never_extrapolates(mulran_root, tmp_path, monkeypatch, capsys):
    root = _mulran_copy(mulran_root, tmp_path)
    stream = root / "DCC/DCC03/global_pose.csv"
    lines = stream.read_text().splitlines()
    stream.write_text("\n".join(lines[:-2]) + "\n")  # ends half-way before the last scan
    out = tmp_path / "out"
    printed = _ok(monkeypatch, capsys, ["prepare", "mulran", root, "--env", "DCC", "--out", out])
    assert "1 scans outside its time span dropped" in printed
    _, es, _ = _sets(out, "dcc")
    assert len(es.runs[1]) == len(MULRAN_TEST) - 1
    assert np.allclose(es.runs[1].positions, MULRAN_TEST[:-1])


# -- MulRan pose files as the reference scripts write them ---------------------------------------
BAD_SCAN = "1567496784952532897"  # the corrupted DCC capture InCloud drops


def _logg3d_style_run(tmp_path, shift_ns=7_000_000):
    """A run whose scan_poses.csv is LoGG3D-Net's: per scan (the bad one included, sorted) the
    nearest global_pose.csv row, i.e. the *pose's* timestamp, ``shift_ns`` after the scan."""
    from real_fixtures import pose_row, raw_scan, write_mulran_run

    run_dir = tmp_path / "DCC" / "DCC02"
    stamps = write_mulran_run(tmp_path / "DCC", "DCC02", MULRAN_TEST)
    raw_scan((0, 0), 99).tofile(run_dir / "Ouster" / f"{BAD_SCAN}.bin")
    rows = [(t + shift_ns, p) for t, p in zip(stamps, MULRAN_TEST)]
    rows.append((int(BAD_SCAN) + shift_ns, (500.0, 500.0)))
    lines = [",".join([str(t), *map(str, pose_row(*p))]) for t, p in rows]
    (run_dir / "scan_poses.csv").write_text("\n".join(lines) + "\n")
    return run_dir, stamps


def test_mulran_logg3d_scan_poses_match_by_order_and_drop_the_bad_scan(tmp_path):
    from clpr.datasets.mulran import list_raw_run

    run_dir, stamps = _logg3d_style_run(tmp_path)
    scans, how = list_raw_run(run_dir)
    assert how == "scan_poses.csv"
    assert [s.source.stem for s in scans] == [str(t) for t in stamps]  # the bad scan is gone
    assert np.allclose([s.position for s in scans], MULRAN_TEST)


def test_mulran_scan_stamped_poses_with_a_row_for_the_bad_scan_are_accepted(tmp_path):
    from clpr.datasets.mulran import list_raw_run

    run_dir, stamps = _logg3d_style_run(tmp_path, shift_ns=0)  # clpr/InCloud: scan stamps
    scans, _ = list_raw_run(run_dir)
    assert len(scans) == len(stamps) and np.allclose([s.position for s in scans], MULRAN_TEST)


def test_mulran_order_matched_rows_must_be_nearest_to_their_scan(tmp_path):
    from clpr.datasets.mulran import list_raw_run

    run_dir, _ = _logg3d_style_run(tmp_path)
    poses = run_dir / "scan_poses.csv"
    lines = poses.read_text().splitlines()
    lines[1], lines[2] = lines[2], lines[1]  # rows out of scan order
    poses.write_text("\n".join(lines) + "\n")
    with pytest.raises(ClprError, match=r"scan_poses.csv: row 2 .* is not the pose of scan"):
        list_raw_run(run_dir)
    run_dir, _ = _logg3d_style_run(tmp_path / "far", shift_ns=3_000_000_000)  # 3 s off
    with pytest.raises(ClprError, match="within 1 s of its scan"):
        list_raw_run(run_dir)


def test_dataset_options_are_recorded_and_decide_reuse(mulran_root, mulran_prepared, tmp_path,
                                                        monkeypatch, capsys):  # fmt: skip
    from clpr.data.prepare import is_fresh

    index = read_index(mulran_prepared)
    assert index["environments"]["dcc"]["options"] == {"preprocess": "clpr"}
    assert is_fresh(mulran_prepared, mulran_root, ["dcc"], {"preprocess": "clpr"})
    assert not is_fresh(mulran_prepared, mulran_root, ["dcc"], {"preprocess": "incloud"})
    err = _fails(monkeypatch, capsys, ["prepare", "mulran", mulran_root, "--out",
                                       tmp_path / "o", "--preprocess", "pnv"])  # fmt: skip
    assert "--preprocess must be clpr or incloud, got 'pnv'" in err
    err = _fails(monkeypatch, capsys, ["prepare", "mulran", mulran_root, "--out",
                                       tmp_path / "o", "--position", "camera"])  # fmt: skip
    assert "dataset 'mulran' takes no --position" in err
    assert not (tmp_path / "o").exists()
