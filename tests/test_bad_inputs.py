"""The bad-input catalogue (docs/bad-inputs.md): each case gives a one-line error naming the file
or key, exit status 2 from the CLI, and leaves no partial output."""

import json
import pickle
import shutil

import numpy as np
import pytest
from conftest import write_run

from clpr.cli import main
from clpr.data import pointnetvlad as pnv
from clpr.data.layout import OXFORD_THRESHOLDS
from clpr.data.records import Neighbours, TrainingSet
from clpr.errors import ClprError
from clpr.training.batches import PairBatchSampler

TRAIN = [
    "train",
    "--protocol",
    "synth-2step",
    "optim.epochs=1",
    "batch.initial=8",
    "memory.pairs=8",
]


def _cli(monkeypatch, capsys, argv):
    monkeypatch.setattr("sys.argv", ["clpr", *map(str, argv)])
    with pytest.raises(SystemExit) as exit_info:
        main()
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2, err
    assert err.startswith("error: ") and len(err.splitlines()) == 1, err
    return err


# -- scans and location files (readers) -------------------------------------------------------
def _bin(tmp_path, cloud):
    path = tmp_path / "1000000.bin"
    np.asarray(cloud, "<f8").tofile(path)
    return path


def _cloud():
    return np.random.default_rng(0).uniform(-1, 1, (4096, 3))


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda c: c.reshape(-1)[:-5], "1000000.bin: .*bytes"),  # truncated
        (
            lambda c: c[:2048],
            "1000000.bin: expected 98304 bytes .*got 49152 \\(2048.0 points\\)",
        ),  # wrong point count
        (lambda c: np.where(np.arange(4096)[:, None] == 7, np.nan, c), "non-finite .* point 7"),
        (lambda c: np.zeros_like(c), "1000000.bin: all points are zero"),
    ],
    ids=["truncated", "wrong-count", "nan", "all-zero"],
)
def test_bad_scans(tmp_path, make, message):
    with pytest.raises(ClprError, match=message):
        pnv.read_cloud(_bin(tmp_path, make(_cloud())))


@pytest.mark.parametrize(
    "text, message",
    [
        ("timestamp,northing\n1,2\n", "missing column.*easting"),
        ("timestamp,northing,easting\n1,x,3\n", "row 2: non-numeric northing 'x'"),
        ("timestamp,northing,easting\n1,2,3\n1,4,5\n", "duplicated timestamp 1"),
    ],
    ids=["missing-column", "non-numeric", "duplicated-timestamp"],
)
def test_bad_location_files(tmp_path, text, message):
    path = tmp_path / "locations.csv"
    path.write_text(text)
    with pytest.raises(ClprError, match=f"locations.csv: .*{message}"):
        pnv.read_locations(path)


def test_pickle_with_absolute_paths_that_do_not_resolve(tmp_path, monkeypatch, capsys):
    root = tmp_path / "root"
    write_run(root, "DCC", "02", [[0, 0], [1, 0]])
    seq = {
        0: {
            "query": "/data/elsewhere/DCC/02/pointcloud_20m/999.bin",
            "northing": 0.0,
            "easting": 0.0,
            "timestamp": 1.0,
        }
    }
    (tmp_path / "seq.pickle").write_bytes(pickle.dumps(seq))
    out = tmp_path / "out"
    err = _cli(
        monkeypatch,
        capsys,
        [
            "import-pickles",
            root,
            "--env",
            "DCC",
            "--family",
            "mulran",
            "--out",
            out,
            "--database",
            tmp_path / "seq.pickle",
        ],
    )
    assert "999.bin" in err and "not found under" in err and not out.exists()


# -- prepared artifacts, configs, names ------------------------------------------------------
def test_stale_prepared_artifact(tiny_root, tiny_prepared, tmp_path, monkeypatch, capsys):
    root, prepared = tmp_path / "root", tmp_path / "prepared"
    shutil.copytree(tiny_root, root)
    shutil.copytree(tiny_prepared, prepared)
    index = json.loads((prepared / "prepared.json").read_text())
    index["root"] = str(root)
    for entry in index["environments"].values():
        entry["root"] = str(root)
    (prepared / "prepared.json").write_text(json.dumps(index))
    csv = next((root / "urban").glob("*/*.csv"))
    csv.write_text(csv.read_text() + "\n")  # the input changed after preparation
    run = tmp_path / "run"
    err = _cli(monkeypatch, capsys, [*TRAIN, "--prepared", prepared, "--out", run])
    assert "urban" in err and "stale" in err and not run.exists()


@pytest.mark.parametrize(
    "override, message",
    [
        ("method.name=kdff", "unknown method 'kdff'; valid: .*incloud.*kdf"),
        ("backbone.name=minkloc4d", "unknown backbone 'minkloc4d'; valid: .*minkloc3d"),
        ("optim.lrr=0.1", "unknown config key 'optim.lrr'; valid here: lr"),
        ("optim.epochs=abc", "config key 'optim.epochs': .*integer.*'abc'"),
        ("method.params.taux=1", "method 'finetune': unknown parameter\\(s\\) taux"),
        ("memory.pairs=-1", "config key 'memory.pairs'"),
    ],
    ids=["method", "backbone", "config-key", "config-type", "method-param", "negative-memory"],
)
def test_bad_names_and_config_values(
    override, message, tiny_prepared, tmp_path, monkeypatch, capsys
):
    run = tmp_path / "run"
    err = _cli(monkeypatch, capsys, [*TRAIN, override, "--prepared", tiny_prepared, "--out", run])
    assert __import__("re").search(message, err), err
    assert not run.exists()


def test_unknown_protocol_lists_the_valid_ones(tmp_path, monkeypatch, capsys):
    err = _cli(monkeypatch, capsys, ["train", "--protocol", "5step", "--out", tmp_path / "r"])
    assert "unknown protocol '5step'" in err and "synth-4step" in err
    assert not (tmp_path / "r").exists()


def test_method_that_needs_memory_with_an_empty_memory(
    tiny_prepared, tmp_path, monkeypatch, capsys
):
    run = tmp_path / "run"
    err = _cli(
        monkeypatch,
        capsys,
        [*TRAIN, "memory.pairs=0", "method.name=ccl", "--prepared", tiny_prepared, "--out", run],
    )
    assert "'memory.pairs': method 'ccl' needs the replay memory" in err and not run.exists()


def test_joint_on_a_multi_step_protocol_is_refused_before_anything_is_written(
    tiny_prepared, tmp_path, monkeypatch, capsys
):
    run = tmp_path / "run"
    err = _cli(monkeypatch, capsys, [*TRAIN, "method.name=joint", "--prepared", tiny_prepared,
                                     "--out", run])  # fmt: skip
    assert "method 'joint' needs a one-step protocol" in err and "2 steps" in err
    assert not run.exists()  # no checkpoints/, config.yaml, tensorboard/ left behind


def test_environment_without_positives():
    n = 4
    empty = Neighbours.from_lists([np.array([], int)] * n)
    ts = TrainingSet(
        "lonely",
        OXFORD_THRESHOLDS,
        [f"{i}.bin" for i in range(n)],
        np.arange(n),
        np.zeros((n, 2)),
        empty,
        empty,
        np.zeros(n, int),
        ["run"],
    )
    with pytest.raises(ClprError, match="environment 'lonely' has no scan with a positive"):
        PairBatchSampler(ts, 8, np.random.default_rng(0))


def test_existing_run_folder_is_never_overwritten(tiny_prepared, tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "mine.txt").write_text("keep")
    err = _cli(monkeypatch, capsys, [*TRAIN, "--prepared", tiny_prepared, "--out", run])
    assert "already exists; pass --force" in err and (run / "mine.txt").read_text() == "keep"


def test_checkpoint_of_another_backbone_for_initial_from(
    tiny_prepared, tmp_path, monkeypatch, capsys
):
    source = tmp_path / "src"
    source.mkdir()
    (source / "checkpoints").mkdir()
    (source / "checkpoints" / "step_1.pt").write_bytes(b"")
    (source / "config.yaml").write_text(
        "seed: 0\nprotocol: synth-2step\nbackbone: {name: pointnetvlad, params: {}}\n"
    )
    run = tmp_path / "run"
    err = _cli(
        monkeypatch,
        capsys,
        [*TRAIN, f"initial_from={source}", "--prepared", tiny_prepared, "--out", run],
    )
    assert "different 'backbone'" in err and not run.exists()
