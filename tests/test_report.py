"""clpr report on run folders with known matrices: numbers, best marks, files, refusal rules."""

import numpy as np
import pytest

from clpr.errors import ClprError
from clpr.protocol import load_protocol
from clpr.report.runner import write_report
from clpr.report.summary import load_run
from clpr.report.tables import results_table, to_markdown
from clpr.run import RunFolder

NAN = np.nan
FT = [
    [60, NAN, NAN, NAN, NAN],
    [40, 80, NAN, NAN, NAN],
    [30, 50, 70, NAN, NAN],
    [20, 40, 50, 90, 33],
]
KDF = [
    [60, NAN, NAN, NAN, NAN],
    [55, 75, NAN, NAN, NAN],
    [50, 70, 65, NAN, NAN],
    [50, 65, 60, 80, 40],
]


def _run(folder, method, matrix, params=None):
    protocol = load_protocol("synth-4step")
    config = {
        "seed": 0,
        "method": {"name": method, "params": params or {}},
        "backbone": {"name": "minkloc3d", "params": {}},
    }
    run = RunFolder.create(folder, config, protocol.model_dump(), force=False)
    names = protocol.evaluated_environments()
    run.write_recall(
        np.array(matrix, float),
        names,
        [f"step {i + 1}" for i in range(4)],
        trained=names[:4],
    )
    return folder


def test_summary_metrics_are_over_the_trained_environments_only(tmp_path):
    run = load_run(_run(tmp_path / "ft", "finetune", FT))
    assert run.mean_recall == pytest.approx((20 + 40 + 50 + 90) / 4)  # unseen (33) not averaged
    assert run.forgetting == pytest.approx(((60 - 20) + (80 - 40) + (70 - 50)) / 3)


def test_table_marks_highest_recall_and_lowest_forgetting(tmp_path):
    runs = [
        load_run(_run(tmp_path / "ft", "finetune", FT)),
        load_run(_run(tmp_path / "kdf", "kdf", KDF, {"tau": 0.5})),
    ]
    table = results_table(runs)
    assert table.rows[1][0] == "kdf (tau=0.5)"
    best = table.best()
    col = table.header.index
    assert (1, col("urban R@1")) in best and (0, col("suburb R@1")) in best
    assert (1, col("F")) in best and (0, col("F")) not in best
    assert (1, col("mR@1")) in best  # 63.75 vs 50.0
    md = to_markdown(table)
    assert "**50.0**" in md and "| finetune | minkloc3d | 20.0 |" in md


def test_report_writes_every_file_and_re_renders_in_place(tmp_path):
    runs = [_run(tmp_path / "ft", "finetune", FT), _run(tmp_path / "kdf", "kdf", KDF)]
    out = tmp_path / "report"
    write_report(runs, out)
    for name in ("results.md", "results.csv", "heatmaps.png", "curves.png"):
        assert (out / name).stat().st_size > 0
    assert (out / "heatmaps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 2 and "<td>kdf</td>" in page
    assert (out / "results.csv").read_text().splitlines()[1].startswith("finetune,minkloc3d,20")
    write_report(runs, out)  # its own report: replaced without --force


def test_a_run_with_learning_curves_gets_their_figure(tmp_path):
    ft, kdf = _run(tmp_path / "ft", "finetune", FT), _run(tmp_path / "kdf", "kdf", KDF)
    log = RunFolder(kdf).curve_log()
    for epoch, value in ((1, 30.0), (2, 60.0)):
        log.write(1, epoch, epoch, {"urban": value})
    log.write(2, 1, 3, {"urban": 55.0, "campus": 75.0})
    out = tmp_path / "report"
    write_report([ft, kdf], out)
    assert (out / "learning-curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "learning-curves.png" in (out / "results.md").read_text()
    assert (out / "report.html").read_text().count("data:image/png;base64,") == 3
    write_report([ft, kdf], out)  # still its own report: re-rendered in place
    write_report([ft], tmp_path / "plain")
    assert not (tmp_path / "plain" / "learning-curves.png").exists()


def test_report_refuses_a_user_folder_and_a_non_run(tmp_path):
    runs = [_run(tmp_path / "ft", "finetune", FT)]
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    with pytest.raises(ClprError, match="already exists; pass --force"):
        write_report(runs, mine)
    assert (mine / "notes.txt").read_text() == "keep me"
    with pytest.raises(ClprError, match=r"mine: not a finished run folder \(config.yaml missing\)"):
        write_report([tmp_path / "mine"], tmp_path / "r2")
    assert not (tmp_path / "r2").exists()
