"""Using a trained model: PlaceRecognizer, the place database file, scan readers (.bin, .npy,
.pcd) and `clpr index` / `clpr locate`, end to end on the tiny benchmark."""

from __future__ import annotations

import io
import json
import struct

import numpy as np
import pytest
from conftest import TINY_2STEP, TINY_ARGS, cli_refused

from clpr.cli import main
from clpr.data.artifacts import environment_root, load_eval_set, read_index
from clpr.data.pointnetvlad import read_clouds as load_clouds
from clpr.errors import ClprError
from clpr.eval.runner import score_environment
from clpr.place import PlaceDatabase, PlaceRecognizer, load_scan
from clpr.place.pcd import read_pcd


def _clpr(monkeypatch, capsys, argv) -> str:
    monkeypatch.setattr("sys.argv", ["clpr", *map(str, argv)])
    try:
        main()
    except SystemExit as exc:
        assert not exc.code, capsys.readouterr().err
    return capsys.readouterr().out


@pytest.fixture(scope="module")
def kdf_run(trained_run):
    return trained_run("method.name=kdf")  # the session's (read only)


def _eval_set(prepared, env):
    index = read_index(prepared)
    root = environment_root(index, env)
    return load_eval_set(prepared / index["environments"][env]["eval"], root), root


def test_recognizer_reproduces_the_runs_recall_with_fusion(kdf_run, tiny_prepared):
    recognizer = PlaceRecognizer.from_run(kdf_run, device="cpu")
    assert recognizer.teacher is not None  # KDF fuses old and new descriptors
    es, root = _eval_set(tiny_prepared, "campus")
    embeddings = [recognizer.describe(load_clouds(root, run.rel_paths)) for run in es.runs]
    assert embeddings[0].shape[1] == 2 * 256  # old (+) new
    recall = score_environment(es, embeddings).recall_at_1
    matrix = json.loads((kdf_run / "recall_matrix.json").read_text())
    k = matrix["environments"].index("campus")
    assert recall == pytest.approx(matrix["recall_at_1"][-1][k], abs=1e-3)


def test_database_query_is_exact_nearest_neighbour_and_survives_save_load(
    kdf_run, tiny_prepared, tmp_path
):
    recognizer = PlaceRecognizer.from_run(kdf_run, device="cpu")
    es, root = _eval_set(tiny_prepared, "urban")
    database_run, query_run = es.runs[0], es.runs[1]
    db = recognizer.build_database(
        load_clouds(root, database_run.rel_paths), database_run.positions, database_run.rel_paths
    )
    queries = load_clouds(root, query_run.rel_paths[:5])
    q = recognizer.describe(queries)
    brute = np.linalg.norm(q[:, None, :] - db.descriptors[None], axis=2)
    for i, cloud in enumerate(queries):
        matches = recognizer.query(cloud, k=3)
        assert [m.index for m in matches] == np.argsort(brute[i])[:3].tolist()
        assert matches[0].distance == pytest.approx(brute[i].min(), rel=1e-4, abs=1e-4)
        assert matches[0].position == tuple(database_run.positions[matches[0].index])
    path = db.save(tmp_path / "db.npz")
    loaded = PlaceDatabase.load(path)
    assert np.array_equal(loaded.descriptors, db.descriptors) and loaded.names == db.names
    assert (
        loaded.meta["step"] == 2 and loaded.search(q, 3)[1].tolist() == db.search(q, 3)[1].tolist()
    )


def test_an_hnsw_database_finds_the_exact_nearest_place_almost_always_and_survives_save_load(
    tmp_path,
):
    rng = np.random.default_rng(0)
    lift = rng.standard_normal((8, 256))  # descriptors of places along a low-dimensional world

    def descriptors(n):
        x = rng.standard_normal((n, 8)) @ lift
        return (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)

    places, queries = descriptors(5000), descriptors(300)
    exact = PlaceDatabase(places, meta={"run": "r", "step": 1})
    hnsw = PlaceDatabase(places, meta={"run": "r", "step": 1}, search="hnsw")
    _, truth = exact.search(queries, 1)
    dist, found = hnsw.search(queries, 5)
    assert (found[:, 0] == truth[:, 0]).mean() >= 0.95
    assert np.all(np.diff(dist, axis=1) >= 0)  # nearest first
    loaded = PlaceDatabase.load(hnsw.save(tmp_path / "hnsw.npz"))
    assert loaded.search_kind == "hnsw" and exact.search_kind == "exact"
    assert np.array_equal(loaded.search(queries, 5)[1], found)
    with pytest.raises(ClprError, match="search: unknown 'ivf' \\(choose from exact, hnsw\\)"):
        PlaceDatabase(places, search="ivf")


def test_the_hnsw_beam_trades_recall_for_speed_and_is_saved_with_the_file(tmp_path):
    rng = np.random.default_rng(0)
    lift = rng.standard_normal((8, 256))
    x = rng.standard_normal((5300, 8)) @ lift
    x = (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)
    places, queries = x[:5000], x[5000:]
    truth = PlaceDatabase(places).search(queries, 1)[1][:, 0]
    hnsw = PlaceDatabase(places, search="hnsw")
    assert hnsw.ef_search == 64  # the default beam
    recall = {}
    for ef in (1, 256):
        hnsw.ef_search = ef
        recall[ef] = (hnsw.search(queries, 1)[1][:, 0] == truth).mean()
    assert recall[1] < 0.9 <= 0.99 <= recall[256]  # a greedy walk misses; a wide beam does not
    assert PlaceDatabase.load(hnsw.save(tmp_path / "wide.npz")).ef_search == 256
    with pytest.raises(ClprError, match="ef_search: must be >= 1"):
        hnsw.ef_search = 0
    exact = PlaceDatabase(places)
    assert exact.ef_search is None
    with pytest.raises(ClprError, match="ef_search: only an hnsw place database"):
        exact.ef_search = 32


def test_database_file_errors(tmp_path):
    db = PlaceDatabase(np.eye(4, dtype=np.float32), meta={"run": "r", "step": 1})
    path = db.save(tmp_path / "db.npz")
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ClprError, match="unreadable place database"):
        PlaceDatabase.load(path)
    np.savez(tmp_path / "other.npz", meta=np.array(json.dumps({"format": "x"})))
    with pytest.raises(ClprError, match="unreadable place database|not a clpr place"):
        PlaceDatabase.load(tmp_path / "other.npz")
    with pytest.raises(ClprError, match="query descriptors have 3 dims, the database 4"):
        db.search(np.zeros((1, 3)))


def _write_pcd(path, points, kind="binary"):
    header = (
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n"
        f"COUNT 1 1 1 1\nWIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
        f"POINTS {len(points)}\nDATA {kind}\n"
    )
    data = np.column_stack([points, np.ones(len(points))]).astype("<f4")
    if kind == "ascii":
        body = "".join(" ".join(f"{v:.6f}" for v in row) + "\n" for row in data).encode()
    elif kind == "binary":
        body = data.tobytes()
    else:  # binary_compressed with an all-literal LZF stream (valid LZF)
        columns = data.T.copy().tobytes()
        chunks = [columns[i : i + 32] for i in range(0, len(columns), 32)]
        lzf = b"".join(bytes([len(c) - 1]) + c for c in chunks)
        body = struct.pack("<II", len(lzf), len(columns)) + lzf
    path.write_bytes(header.encode() + body)


@pytest.mark.parametrize("kind", ["ascii", "binary", "binary_compressed"])
def test_pcd_reader_variants(tmp_path, kind):
    points = np.random.default_rng(0).uniform(-5, 5, (50, 3))
    _write_pcd(tmp_path / "scan.pcd", points, kind)
    assert np.allclose(read_pcd(tmp_path / "scan.pcd"), points.astype("<f4"), atol=1e-5)


def test_lzf_back_references_decode():
    from clpr.place.pcd import _lzf_decompress

    # "abcabcabc": literal "abc" then a back reference of length 6 at distance 3
    stream = bytes([2]) + b"abc" + bytes([(4 << 5) | 0, 2])
    assert _lzf_decompress(stream, 9) == b"abcabcabc"


def test_scan_formats_give_the_same_cloud(tmp_path):
    from real_fixtures import raw_scan

    raw = raw_scan((0, 0), seed=3)
    raw.tofile(tmp_path / "scan.bin")  # KITTI / MulRan float32 x4
    np.save(tmp_path / "scan.npy", raw)
    _write_pcd(tmp_path / "scan.pcd", raw[:, :3].astype(np.float64))
    clouds = [load_scan(tmp_path / f"scan.{ext}") for ext in ("bin", "npy", "pcd")]
    assert clouds[0].shape == (4096, 3) and np.abs(clouds[0]).max() <= 1.0 + 1e-6
    assert np.allclose(clouds[0], clouds[1]) and np.allclose(clouds[0], clouds[2], atol=1e-5)
    pnv_cloud = clouds[0].astype("<f8")
    pnv_cloud.tofile(tmp_path / "123.bin")  # PointNetVLAD: used as is
    assert np.array_equal(load_scan(tmp_path / "123.bin"), clouds[0])
    (tmp_path / "bad.bin").write_bytes(b"\0" * 10)
    with pytest.raises(ClprError, match="bad.bin"):
        load_scan(tmp_path / "bad.bin")
    with pytest.raises(ClprError, match="unknown scan format '.ply'"):
        load_scan(tmp_path / "x.ply")


def test_index_and_locate_cli(kdf_run, tiny_prepared, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("COLUMNS", "250")  # rich tables: full names
    es, root = _eval_set(tiny_prepared, "urban")
    run0, run1 = es.runs[0], es.runs[1]
    folder = root / run0.rel_paths[0].rsplit("/", 1)[0]
    csv = folder.parent / "pointcloud_locations_20m.csv"  # PointNetVLAD CSV as positions
    db = tmp_path / "map.npz"
    out = _clpr(monkeypatch, capsys, ["index", kdf_run, folder, "--out", db, "--positions", csv,
                                      "--device", "cpu"])  # fmt: skip
    assert f"{len(run0)} places" in out
    loaded = PlaceDatabase.load(db)
    assert np.allclose(loaded.positions, run0.positions)
    query = root / run1.rel_paths[0]
    out = _clpr(monkeypatch, capsys, ["locate", db, query, "--k", "2", "--device", "cpu"])
    recognizer = PlaceRecognizer.from_run(kdf_run, device="cpu")
    recognizer.use_database(loaded)
    best = recognizer.query(query, k=2)
    assert query.name in out and Path_name(best[0].name) in out and f"{best[0].distance:.4f}" in out
    monkeypatch.setattr("sys.argv", ["clpr", "index", str(kdf_run), str(folder), "--out", str(db)])
    with pytest.raises(SystemExit):  # never overwritten without --force
        main()
    assert "already exists" in capsys.readouterr().err
    graph = tmp_path / "map-hnsw.npz"
    _clpr(monkeypatch, capsys, ["index", kdf_run, folder, "--out", graph, "--search", "hnsw",
                                "--device", "cpu"])  # fmt: skip
    out = _clpr(monkeypatch, capsys, ["locate", graph, query, "--k", "2", "--device", "cpu"])
    title = " ".join(out.split())  # rich may wrap the title
    assert "hnsw search, efSearch 64" in title and f"{best[0].distance:.4f}" in out  # exact here
    out = _clpr(monkeypatch, capsys, ["locate", graph, query, "--ef-search", "8",
                                      "--device", "cpu"])  # fmt: skip
    assert "efSearch 8" in " ".join(out.split()) and f"{best[0].distance:.4f}" in out
    monkeypatch.setattr("sys.argv", ["clpr", "locate", str(db), str(query), "--ef-search", "8"])
    with pytest.raises(SystemExit):
        main()
    assert "ef_search: only an hnsw place database" in capsys.readouterr().err
    monkeypatch.setattr("sys.argv", ["clpr", "index", str(kdf_run), str(folder), "--out",
                                     str(tmp_path / "x.npz"), "--search", "ivf"])  # fmt: skip
    with pytest.raises(SystemExit):
        main()
    assert "--search: unknown 'ivf'" in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()


def Path_name(name: str) -> str:  # noqa: N802
    return name.rsplit("/", 1)[-1]


def test_a_database_of_another_model_is_refused(kdf_run):
    recognizer = PlaceRecognizer.from_run(kdf_run, step=1, device="cpu")
    other = PlaceDatabase(np.zeros((2, 256), np.float32), meta={"run": str(kdf_run), "step": 2})
    with pytest.raises(ClprError, match="not comparable"):
        recognizer.use_database(other)
    with pytest.raises(ClprError, match="step must be in 1..2"):
        PlaceRecognizer.from_run(kdf_run, step=3)


def test_a_database_remembers_the_weights_and_width_that_built_it(kdf_run, tmp_path):
    import dataclasses
    import shutil

    from clpr.run import RunFolder

    run = tmp_path / "run"
    shutil.copytree(kdf_run, run)
    recognizer = PlaceRecognizer.from_run(run, device="cpu")
    clouds = np.random.default_rng(0).uniform(-1, 1, (3, 4096, 3)).astype(np.float32)
    db = recognizer.build_database(clouds)
    assert db.meta["weights_sha256"] == recognizer.meta["weights_sha256"]
    db.save(tmp_path / "map.npz")
    saved = PlaceDatabase.load(tmp_path / "map.npz")
    assert saved.meta["descriptor_dim"] == db.dim
    PlaceRecognizer.from_run(run, device="cpu").use_database(saved)  # the same model: fine
    folder = RunFolder(run)  # the same run folder trained again: other weights
    state = folder.load_step(2)
    model = {k: v + 1.0 if v.is_floating_point() else v for k, v in state.model.items()}
    folder.save_step(2, dataclasses.replace(state, model=model))
    with pytest.raises(ClprError, match="other weights of .* step 2 .*clpr index"):
        PlaceRecognizer.from_run(run, device="cpu").use_database(saved)
    narrow = PlaceDatabase(np.zeros((2, 8), np.float32), meta={"run": str(run.resolve()),
                                                               "step": 2})  # fmt: skip
    fresh = PlaceRecognizer.from_run(run, device="cpu")
    fresh.meta.pop("weights_sha256")
    fresh.describe(clouds[:1])  # it knows its width once it has described
    with pytest.raises(ClprError, match="holds 8-d descriptors, this recognizer makes"):
        fresh.use_database(narrow)


def _invoke(*args):
    from typer.testing import CliRunner

    from clpr.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def test_clpr_eval_reproduces_the_runs_recall_on_its_own_data_per_step(
    kdf_run, tiny_prepared, tmp_path
):
    out = tmp_path / "res"
    result = _invoke("eval", kdf_run, "--prepared", tiny_prepared, "--out", out, "--device", "cpu")
    assert result.exit_code == 0, result.output
    data = json.loads(out.with_suffix(".json").read_text())
    matrix = json.loads((kdf_run / "recall_matrix.json").read_text())
    got = {r["env"]: r["recall_at_1"] for r in data["results"]}
    for k, env in enumerate(matrix["environments"]):  # the fused model after the last step
        assert got[env] == pytest.approx(matrix["recall_at_1"][-1][k], abs=1e-3), env
    assert set(got) >= {"urban", "campus", "unseen", "riverside", "suburb"}  # any prepared env
    assert data["step"] == 2 and data["method"] == "kdf"
    assert out.with_suffix(".csv").read_text().startswith("env,style,recall_at_1")
    assert (tmp_path / "res.map-campus.png").stat().st_size > 10_000  # the retrieval maps
    again = _invoke("eval", kdf_run, "--prepared", tiny_prepared, "--out", out)
    assert again.exit_code != 0 and "exists" in str(again.exception or again.output)
    first = _invoke(
        "eval", kdf_run, "--prepared", tiny_prepared, "--env", "urban", "--step", "1",
        "--out", tmp_path / "s1", "--device", "cpu",
    )  # fmt: skip
    assert first.exit_code == 0, first.output
    step1 = json.loads((tmp_path / "s1.json").read_text())["results"]
    assert [r["env"] for r in step1] == ["urban"]
    assert step1[0]["recall_at_1"] == pytest.approx(matrix["recall_at_1"][0][0], abs=1e-3)


def test_clpr_eval_refuses_unknown_and_unevaluable_environments(kdf_run, tiny_prepared, tmp_path):
    import dataclasses
    import shutil

    from clpr.data.artifacts import (
        EVAL_SCHEMA,
        INDEX_FILE,
        _open,
        environment_root,
        load_environment_eval_set,
        load_eval_set,
        read_index,
        save_eval_set,
    )
    from clpr.errors import ClprError
    from clpr.place.trained import evaluate_trained

    with pytest.raises(ClprError, match="--env moon: .* has no evaluation set"):
        evaluate_trained(kdf_run, tiny_prepared, ["moon"], device="cpu")
    with pytest.raises(ClprError, match="--env moon: .* has no evaluation set for it .has: campus"):
        load_environment_eval_set(tiny_prepared, "moon")
    campus, root, _ = load_environment_eval_set(tiny_prepared, "campus")
    assert campus.env == "campus" and root == environment_root(read_index(tiny_prepared), "campus")
    folder = tmp_path / "prepared"
    shutil.copytree(tiny_prepared, folder)
    index = read_index(folder)
    path = folder / index["environments"]["campus"]["eval"]
    meta, _ = _open(path, EVAL_SCHEMA, None)
    es = load_eval_set(path, environment_root(index, "campus"))
    lonely = dataclasses.replace(
        es, thresholds=dataclasses.replace(es.thresholds, test_m=1e-6)
    )  # a sequence that never revisits a place
    save_eval_set(path, lonely, meta["input_csvs"], meta["inputs_sha256"])
    assert (folder / INDEX_FILE).is_file()
    with pytest.raises(ClprError, match=r"campus\.eval\.npz: .*no query has a true revisit"):
        evaluate_trained(kdf_run, folder, ["campus"], device="cpu")


class _Payload:
    """What a malicious checkpoint carries: unpickling it would run a command."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        import os

        return (os.system, (f"touch {self.marker}",))


def test_a_checkpoint_carrying_code_is_refused_everywhere_and_never_run(
    kdf_run, tiny_prepared, tmp_path, monkeypatch, capsys
):
    import shutil

    import torch

    from clpr.run import RunFolder
    from clpr.run.checkpoint import framed

    run = tmp_path / "shared-run"
    shutil.copytree(kdf_run, run)
    es, root = _eval_set(tiny_prepared, "urban")
    folder = root / es.runs[0].rel_paths[0].rsplit("/", 1)[0]
    db = tmp_path / "map.npz"
    _clpr(monkeypatch, capsys, ["index", run, folder, "--out", db, "--device", "cpu"])
    marker = tmp_path / "PWNED"
    clean = torch.load(run / "checkpoints" / "step_1.pt", weights_only=True)
    for step in (1, 2):  # a plain state with one extra pickled object
        path = run / "checkpoints" / f"step_{step}.pt"
        state = torch.load(path, weights_only=True)
        torch.save({**state, "extra": _Payload(marker)}, path)
    scan = root / es.runs[1].rel_paths[0]
    commands = {
        "index": ["index", run, folder, "--out", tmp_path / "x.npz", "--device", "cpu"],
        "locate": ["locate", db, scan, "--device", "cpu"],
        "eval": ["eval", run, "--prepared", tiny_prepared, "--device", "cpu"],
        "initial_from": ["train", "--protocol", TINY_2STEP, "--prepared", tiny_prepared,
                         "--out", tmp_path / "new", "method.name=kdf", f"initial_from={run}",
                         *TINY_ARGS],
    }  # fmt: skip
    for name, argv in commands.items():
        err = cli_refused(monkeypatch, capsys, argv)
        assert "step_2.pt" in err or "step_1.pt" in err, (name, err)
        assert "refused to load" in err, (name, err)
    assert not (tmp_path / "new").exists() and not (tmp_path / "x.npz").exists()
    payload = io.BytesIO()
    torch.save({**clean, "extra": _Payload(marker)}, payload)
    RunFolder(run).last_path.write_bytes(framed(payload.getvalue()))  # a valid checksum
    err = cli_refused(monkeypatch, capsys, ["train", "--resume", run])
    assert "last.pt: refused to load" in err
    assert not marker.exists()  # nothing ran
    # checkpoints clpr writes (before and after this change) are plain and still load
    assert PlaceRecognizer.from_run(kdf_run, device="cpu").teacher is not None


def _rewrite_npz(path, **changes):
    with np.load(path) as f:
        arrays = {k: f[k] for k in f.files}
    arrays.update(changes)
    with open(path, "wb") as handle:
        np.savez(handle, **arrays)


@pytest.mark.parametrize("checksum", [True, False], ids=["checksummed", "older-file"])
def test_a_damaged_faiss_index_is_refused_naming_the_file(tmp_path, checksum):
    rng = np.random.default_rng(0)
    names = [f"s{i}" for i in range(40)]
    db = PlaceDatabase(rng.normal(size=(40, 16)).astype(np.float32), names=names)
    path = db.save(tmp_path / "map.npz")
    with np.load(path) as f:
        index, meta = f["faiss_index"].copy(), json.loads(str(f["meta"]))
    half = len(index) // 2
    index[half:] = rng.integers(0, 255, size=len(index) - half, dtype=np.uint8)  # second half
    if not checksum:
        meta.pop("faiss_sha256")
    _rewrite_npz(path, faiss_index=index, meta=np.array(json.dumps(meta)))
    with pytest.raises(ClprError, match="map.npz: its faiss index (is damaged|does not match)"):
        PlaceDatabase.load(path)


def test_faiss_no_result_is_never_shown_as_a_match(monkeypatch):
    db = PlaceDatabase(np.eye(3, dtype=np.float32), names=["a", "b", "c"])
    monkeypatch.setattr(db.index, "search", lambda q, k: (np.array([[0.0, 1.8e19]]),
                                                          np.array([[1, -1]])))  # fmt: skip
    assert [m.name for m in db.matches(np.eye(3, dtype=np.float32)[1], k=2)] == ["b"]
