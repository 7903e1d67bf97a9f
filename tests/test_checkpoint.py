"""The checkpoint schema: one writer and one reader per file, versioned; files of the previous
version still load, an unknown version is refused in one line."""

import io
import math

import pytest
import torch
from conftest import tiny_checkpoint

from clpr.errors import ClprError
from clpr.run import Checkpoint, RunFolder
from clpr.run.checkpoint import VERSION, framed


def _same(a: Checkpoint, b: Checkpoint) -> None:
    assert (a.next_step, a.epoch, a.backbone, a.place_kind) == (
        b.next_step, b.epoch, b.backbone, b.place_kind)  # fmt: skip
    assert torch.equal(a.model["w"], b.model["w"])
    assert a.global_epoch == b.global_epoch and a.batch_size == b.batch_size
    assert [[v if not math.isnan(v) else None for v in r] for r in a.recall] == [
        [v if not math.isnan(v) else None for v in r] for r in b.recall]  # fmt: skip


def test_a_checkpoint_round_trips_through_both_kinds_of_file(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    folder = RunFolder(tmp_path)
    mid = tiny_checkpoint(next_step=1, epoch=2, batch_size=11, global_epoch=5,
                          recall=[[61.5, float("nan")], [float("nan")] * 2])  # fmt: skip
    folder.save_last(mid)
    _same(folder.load_last(), mid)
    assert folder.load_last().mid_step
    folder.save_step(1, mid)
    _same(folder.load_step(1), mid)
    raw = torch.load(folder.step_path(1), weights_only=True)  # a plain torch file outside clpr
    assert raw["format"] == "clpr.checkpoint" and raw["version"] == VERSION


def _write_step(folder: RunFolder, payload: dict) -> None:
    folder.step_path(1).parent.mkdir(parents=True, exist_ok=True)
    torch.save(payload, folder.step_path(1))


def test_an_unknown_version_or_a_foreign_file_is_refused_in_one_line(tmp_path):
    folder = RunFolder(tmp_path)
    payload = tiny_checkpoint().payload()
    _write_step(folder, {**payload, "version": VERSION + 1})
    with pytest.raises(ClprError) as err:
        folder.load_step(1)
    message = str(err.value)
    assert "step_1.pt: checkpoint version 3" in message and "upgrade clpr" in message
    assert "\n" not in message
    _write_step(folder, {**payload, "format": "someone.else"})
    with pytest.raises(ClprError, match="step_1.pt: not a clpr checkpoint"):
        folder.load_step(1)
    _write_step(folder, {k: v for k, v in payload.items() if k != "memory"})
    with pytest.raises(ClprError, match="step_1.pt: checkpoint has no 'memory'"):
        folder.load_step(1)
    _write_step(folder, [1, 2, 3])
    with pytest.raises(ClprError, match="no mapping inside"):
        folder.load_step(1)


def _version_1(**extra) -> dict:
    """A state as clpr wrote it before the schema had a name (format 1)."""
    return {
        "format": 1, "next_step": 1, "epoch": 0, "backbone_name": "minkloc3d",
        "model": {"w": torch.ones(2)}, "teacher": None, "method": {}, "memory": {"pairs": []},
        "rng": {}, "recall_all": [[50.0, float("nan")], [float("nan")] * 2],
        "recall_pct_all": [[70.0, float("nan")], [float("nan")] * 2], "global_epoch": 3,
        "optimizer": None, "scheduler": None, "batch_size": None, **extra,
    }  # fmt: skip


def test_checkpoints_of_the_previous_version_still_load(tmp_path):
    folder = RunFolder(tmp_path)
    (tmp_path / "checkpoints").mkdir()
    buf = io.BytesIO()
    torch.save(_version_1(), buf)  # last.pt: the backbone by name only
    folder.last_path.write_bytes(framed(buf.getvalue()))
    last = folder.load_last()
    assert last.backbone_name == "minkloc3d" and last.place_kind == "triplet"
    assert last.recall[0][0] == 50.0 and last.recall_at_1pct[0][0] == 70.0
    # a step file: the backbone's whole config, the place loss, the matrices cut to the step
    step = _version_1(step=0, backbone={"name": "minkloc3d", "params": {"planes": [8]}},
                      place_kind="contrastive", teacher={"w": torch.zeros(2)},
                      recall=[[50.0, None]], recall_at_1pct=[[70.0, None]])  # fmt: skip
    _write_step(folder, step)
    loaded = folder.load_step(1)
    assert loaded.backbone == {"name": "minkloc3d", "params": {"planes": [8]}}
    assert loaded.place_kind == "contrastive" and torch.equal(loaded.teacher["w"], torch.zeros(2))
    assert len(loaded.recall) == 2 and loaded.global_epoch == 3  # the full matrix
