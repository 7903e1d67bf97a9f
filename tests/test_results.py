"""Result records and the ledger: a record written from a tiny run, its round trip and stable
definition; ``clpr results`` on hand-made records with known means, spreads, paired
differences and claim outcomes; records that do not pair refused; a sweep that finds its
cells in the ledger runs only the missing ones; the generated docs block and its check."""

import json
from pathlib import Path

import pytest
import torch
import yaml
from pydantic import ValidationError

from clpr.errors import ClprError
from clpr.results import claims
from clpr.results.collect import definition_of, record_of_run
from clpr.results.ledger import Ledger, read_record
from clpr.results.record import Cell, ResultRecord, weights_sha256
from clpr.results.render import render
from clpr.results.spec import SweepSpec
from clpr.results.summary import summary_of


def test_a_record_of_a_tiny_run_round_trips_with_a_stable_definition(trained_run, tmp_path):
    source = trained_run("method.name=kdf")
    shared = trained_run("method.name=kdf", f"initial_from={source}")  # the same run, step 1 reused
    cell = Cell("t", "minkloc3d", "KDF", "triplet", 0)
    record, again = record_of_run(source, cell), record_of_run(shared, cell)
    assert record.definition_sha256 == again.definition_sha256  # initial_from is not a definition
    assert record.step_one["sha256"] == again.step_one["sha256"]  # and pairs on the same step 1
    step1 = torch.load(source / "checkpoints" / "step_1.pt")
    assert record.step_one["sha256"] == weights_sha256(step1["model"])
    metrics = json.loads((source / "metrics.json").read_text())
    assert record.produced["mean_recall_at_1"] == pytest.approx(metrics["mean_recall_at_1"], 1e-4)
    assert set(record.produced["loss_terms"]["2"]["mean"]) >= {"place", "rkd", "dkd"}
    assert 0 < record.produced["loss_terms"]["2"]["nonzero"]["rkd"] <= 1
    assert record.produced["unseen_recall_at_1"].keys() == {"unseen"}
    assert record.steps[0]["train_s"] > 0 and record.steps[1]["eval_s"] > 0
    assert record.steps[1]["cpu"] and record.steps[1]["threads"] == 1
    assert record.steps[1]["kernels"] == torch.backends.cpu.get_cpu_capability()
    assert record.steps[1]["precision"] == "fp32"  # the default; `auto` is bf16 where native
    assert set(record.versions) >= {"clpr", "git_commit", "git_dirty", "torch"}
    # each step names the code it ran on (a run resumed on newer code is not one commit)
    assert record.steps[1]["git_commit"] == record.versions["git_commit"]
    assert record.definition["method"]["name"] == "kdf"
    assert "learning_curve" not in record.produced  # no curves asked for
    assert record.produced["batch_sizes"] == {"1": [8, 8], "2": [8, 8]}  # batch.initial=8
    # the regime's evidence: scans, replayed clouds (memory.pairs=8) and updates per step
    data, train = record.produced["data"], _train_sizes(source)
    assert data["1"] == {"train_scans": train["urban"], "memory_clouds": 0, "updates": -(
        -train["urban"] // 8)}  # one epoch of batches of 8  # fmt: skip
    assert data["2"]["memory_clouds"] == 16 and data["2"]["train_scans"] == train["campus"]
    assert data["2"]["updates"] == -(-(train["campus"] + 16) // 8)
    assert again.produced["data"] == data  # a shared step 1's sizes are its trainer's
    plain = record_of_run(trained_run("method.name=finetune"), cell).produced["data"]
    assert plain["2"]["memory_clouds"] == 0  # fine-tuning replays nothing
    curved = record_of_run(trained_run("eval.curve_every=1"), cell).produced["learning_curve"]
    assert sorted(curved) == ["1", "2"] and curved["1"][0][:2] == [1, "urban"]
    assert record.definition["method"]["params"]["tau"] > 0  # resolved, not {}
    # the definition of a cell before it runs is the record's
    cfg = yaml.safe_load((source / "config.yaml").read_text())
    protocol = yaml.safe_load((source / "protocol.yaml").read_text())
    assert definition_of(cfg, protocol, source.parent.parent / "prep" / "synth-tiny-prepared")[
        "sha256"] == record.definition_sha256  # fmt: skip
    assert definition_of({**cfg, "seed": 1}, protocol, cfg["prepared"])["row_sha256"] == (
        record.row_sha256
    )  # another seed: another run of the same row
    ledger = Ledger(tmp_path / "results")
    path = ledger.put(record)
    assert path == tmp_path / "results" / "t" / "minkloc3d" / "kdf" / "seed0.json"
    assert path.stat().st_size < 16_000
    assert read_record(path) == record
    ledger.write_spec("t", {"name": "t"})  # a sweep file is not a record
    assert list(ledger.records()) == [(path, record)]
    path.write_text(path.read_text().replace('"version": 1', '"version": 9'))
    with pytest.raises(ClprError, match="result record version 9; this clpr reads version 1"):
        read_record(path)
    path.write_text("{")
    with pytest.raises(ClprError, match="seed0.json: not a result record"):
        read_record(path)


def _train_sizes(run) -> dict[str, int]:
    from clpr.engine.environments import load_environments
    from clpr.protocol import load_protocol

    cfg = yaml.safe_load((run / "config.yaml").read_text())
    envs = load_environments(load_protocol(run / "protocol.yaml"), Path(cfg["prepared"]))
    return {name: len(env.train) for name, env in envs.items() if env.train is not None}


# -- hand-made records ---------------------------------------------------------------------------
def matrix_with(mr1: float, forgetting: float) -> list[list]:
    """A 2-step, 2-environment recall matrix with the given mR@1 and F (over both)."""
    # final row (a, b): mR@1 = (a + b) / 2; F = max(first) - final of env 0 = forgetting
    a, b = mr1 - forgetting / 2, mr1 + forgetting / 2
    return [[a + forgetting, None], [a, b]]


def record(row: str, seed: int, mr1: float, f: float, step_one="s1", group="triplet"):
    definition = {"sha256": f"{row}-{seed}", "row_sha256": f"{row}", "step_one_sha256": "cfg",
                  "method": {"name": row.lower(), "params": {}}}  # fmt: skip
    produced = {
        "environments": ["a", "b"],
        "trained": ["a", "b"],
        "steps": ["step 1", "step 2"],
        "recall_at_1": matrix_with(mr1, f),
        "recall_at_1pct": None,
    }
    return ResultRecord(
        cell=Cell("t", "minkloc3d", row, group, seed),
        definition=definition,
        produced=produced,
        step_one={"sha256": f"{step_one}-{seed}", "place_kind": group, "trained_here": True},
        steps=[],
        versions={},
    )


def spec(claim_list=()):
    return SweepSpec(
        name="t",
        protocol="synth-2step",
        methods=[{"name": "finetune", "label": "Fine-tuning"}, {"name": "kdf", "label": "KDF"}],
        backbones=[{"name": "minkloc3d"}],
        seeds=[0, 1, 2],
        claims=list(claim_list),
    )


VALUES = {"Fine-tuning": [(40, 20), (42, 18), (44, 10)], "KDF": [(50, 2), (51, 3), (55, 1)]}


def hand_made():
    return [(f"{row}/{s}", record(row, s, mr, f)) for row, v in VALUES.items()
            for s, (mr, f) in enumerate(v)]  # fmt: skip


def test_tables_give_mean_std_and_paired_differences_of_hand_made_records():
    out = render(spec(), hand_made())
    assert "| Fine-tuning | 42.00 ± 2.00 / 16.00 ± 5.29 |" in out.markdown
    assert "| KDF | **52.00 ± 2.65** / **2.00 ± 1.00** |" in out.markdown
    # Fine-tuning − KDF seed by seed: mR@1 -10, -9, -11; F +18, +15, +9
    assert "| Fine-tuning | -10.00 ± 1.00 (3/3) / +14.00 ± 4.58 (3/3) |" in out.markdown
    assert len(out.means) == 2 and out.means[1].recall_at_1[1, 1] == pytest.approx(53.0)


def test_claims_hold_fail_or_are_within_noise_seed_by_seed():
    out = render(
        spec(
            [
                "F[KDF] <= 0.15 * F[Fine-tuning]",
                "mR@1[KDF] >= mR@1[Fine-tuning] + 12",
                "mR@1[KDF] > 2 * mR@1[Fine-tuning]",
            ]
        ),
        hand_made(),
    )
    outcomes = [v.text() for _, v in out.verdicts]
    # F: 2 <= 3, 3 > 2.7, 1 <= 1.5 -> 2 of 3; mR@1 margins -2, -3, -1 -> none; never twice
    assert outcomes == ["within noise (2/3 seeds)", "does not hold (0/3 seeds)",
                        "does not hold (0/3 seeds)"]  # fmt: skip
    assert "| `F[KDF] <= 0.15 * F[Fine-tuning]` | minkloc3d | -0.40 | within noise" in out.markdown
    one = render(spec(["mR@1[KDF] >= mR@1[Fine-tuning] + 5"]), hand_made())
    assert one.verdicts[0][1].outcome == "holds"
    with pytest.raises(ClprError, match="claim 'F\\[KDF\\] ~ 1': no comparison"):
        claims.parse_claim("F[KDF] ~ 1")
    with pytest.raises(ClprError, match="'R@5\\[KDF\\]' is not"):
        claims.parse_claim("R@5[KDF] <= F[Fine-tuning]")
    with pytest.raises(ValidationError, match="no row 'Joint'"):  # refused with the sweep file
        spec(["mR@1[KDF] <= mR@1[Joint]"])


def test_records_that_do_not_pair_or_average_are_refused_in_one_line():
    records = hand_made()
    where, odd = records[4]  # KDF seed 1 continued from other step-1 weights
    odd.step_one["sha256"] = "elsewhere"
    with pytest.raises(ClprError) as exc:
        render(spec(), records)
    assert "KDF/1: does not pair with Fine-tuning/1" in str(exc.value)
    assert "\n" not in str(exc.value)
    records = hand_made()
    records[5][1].definition["row_sha256"] = "another schedule"
    with pytest.raises(ClprError, match="KDF/2: does not average with KDF/0"):
        render(spec(), records)
    # the contrastive group's step 1 is another step 1 by design: it pairs by seed alone
    records = hand_made()
    for _, r in records[3:]:
        r.step_one = {**r.step_one, "sha256": "contrastive", "place_kind": "contrastive"}
    render(spec(), records)


def _on(machine: str, r, kernels="AVX2"):
    r.steps = [{"step": 2, "cpu": machine, "cpu_flags": ["avx2"], "kernels": kernels}]
    return r


def test_a_claim_counts_only_seeds_whose_cells_ran_on_one_machine_from_one_step_1():
    from clpr.results.pairing import pair_problem

    records = [(w, _on("EPYC", r)) for w, r in hand_made()]
    claim = "mR@1[KDF] >= mR@1[Fine-tuning] + 9"  # margins +10, +9, +11: holds on each seed
    assert render(spec([claim]), records).verdicts[0][1].text() == "holds (3/3 seeds)"
    _on("Xeon", records[4][1])  # KDF seed 1 ran on another CPU
    _on("EPYC", records[5][1], kernels="DEFAULT")  # KDF seed 2 with other kernels
    verdict = render(spec([claim]), records).verdicts[0][1]
    assert verdict.seeds == (0,) and verdict.outcome == "holds"
    assert verdict.text() == "holds (1/1 seeds); seed 1 other machine, seed 2 other machine"
    # the paired table sets seed 0 alone side by side and names the two it leaves out
    table = render(spec([claim]), records).markdown
    assert "| Fine-tuning | -10.00 (1/1) / +18.00 (1/1) |" in table
    assert "(not counted): Fine-tuning (minkloc3d) seed 1: other machine; Fine-tuning" in table
    failing = "mR@1[KDF] >= mR@1[Fine-tuning] + 10.5"  # would fail on seeds 0 and 1, hold on 2
    assert render(spec([failing]), records).verdicts[0][1].outcome == "does not hold"
    # a seed on bf16 is another machine too (precision: auto resolves per CPU)
    half = _on("EPYC", record("KDF", 0, 50, 2))
    half.steps[0]["precision"] = "bf16"
    assert pair_problem(half, records[0][1]) == "other machine"
    # two cells of one step-1 definition continued from other weights do not pair
    a, b = _on("EPYC", record("KDF", 0, 50, 2)), _on("EPYC", record("Fine-tuning", 0, 40, 20))
    assert pair_problem(a, b) is None
    b.step_one["sha256"] = "retrained"
    assert pair_problem(a, b) == "other step 1"
    b.definition["step_one_sha256"] = "joint"  # another step 1 by definition (joint training)
    assert pair_problem(a, b) is None


def test_a_claim_resting_on_a_rising_cell_reads_not_levelled():
    flat = {"2": [[e, "b", 50.0] for e in range(1, 13)]}
    rising = {"2": [[e, "b", 30.0 + e] for e in range(1, 13)]}  # +4 over the last third
    records = hand_made()
    for _, r in records:
        r.produced["learning_curve"] = flat
    claim = "mR@1[KDF] >= mR@1[Fine-tuning] + 9"
    out = render(spec([claim]), records)
    assert out.verdicts[0][1].outcome == "holds" and out.verdicts[0][1].levelling == "yes"
    assert "| holds (3/3 seeds) | yes |" in out.claims
    records[1][1].produced["learning_curve"] = rising  # Fine-tuning seed 1
    verdict = render(spec([claim]), records).verdicts[0][1]
    assert verdict.outcome == "not levelled" and verdict.levelling == "no"
    assert "Fine-tuning seed 1 step 2 +4.0" in verdict.text()
    records[1][1].produced["learning_curve"] = {"2": [[12, "b", 50.0]]}  # one point: unmeasured
    verdict = render(spec([claim]), records).verdicts[0][1]
    assert verdict.outcome == "holds" and verdict.levelling == "unmeasured"


def test_a_step_at_or_below_the_training_free_floor_has_not_levelled_off():
    flat = {"2": [[e, "b", 50.0] for e in range(1, 13)]}  # levels off at 50 on b
    records = hand_made()
    for _, r in records:
        r.produced["learning_curve"] = flat
        r.definition["prepared_sha256"] = "data"
    claim = "mR@1[KDF] >= mR@1[Fine-tuning] + 9"
    above = render(spec([claim]), records, floors={"data": {"a": 70.0, "b": 49.9}})
    assert above.verdicts[0][1].outcome == "holds" and above.verdicts[0][1].levelling == "yes"
    at = render(spec([claim]), records, floors={"data": {"a": 70.0, "b": 50.0}})
    verdict = at.verdicts[0][1]
    assert verdict.outcome == "not levelled" and verdict.levelling == "no"
    assert "KDF seed 0 step 2 50.0 at or below the floor 50.0" in verdict.text()
    assert "| 50.0 (+0.0) @12 ≤ floor 50.0 | no: step 2 50.0 at or below the floor 50.0 |" in (
        at.markdown)  # fmt: skip
    other_data = render(spec([claim]), records, floors={"elsewhere": {"b": 99.0}})
    assert other_data.verdicts[0][1].levelling == "yes"  # a floor counts for its own data only
    assert "training-free floor" not in other_data.markdown


def test_a_cell_that_took_its_step_1_is_judged_on_that_step_1_too():
    from clpr.results.plateau import levelling, step_one_trends

    records = hand_made()
    for _, r in records:
        r.produced["learning_curve"] = {"2": [[e, "b", 50.0] for e in range(1, 13)]}
    trainer = records[0][1]  # Fine-tuning seed 0 trained the step 1 KDF seed 0 took
    trainer.produced["learning_curve"]["1"] = [[e, "a", 30.0 + e] for e in range(1, 13)]
    taker = records[3][1]
    taker.step_one["trained_here"] = False
    firsts = step_one_trends(records)
    assert set(firsts) == {"s1-0"} and firsts["s1-0"].gain == pytest.approx(4.0)
    assert levelling(taker) == ("yes", "")
    assert levelling(taker, step_one=firsts["s1-0"]) == ("no", "step 1 +4.0")
    verdict = render(spec(["mR@1[KDF] >= mR@1[Fine-tuning] + 9"]), records).verdicts[0][1]
    assert verdict.outcome == "not levelled" and "KDF seed 0 step 1 +4.0" in verdict.text()
    # the taker's own curve has step 1's last evaluation only: the trainer's curve judges it
    taker.produced["learning_curve"]["1"] = [[12, "a", 42.0]]
    assert levelling(taker) == ("unmeasured", "step 1 unmeasured")
    assert levelling(taker, step_one=firsts["s1-0"]) == ("no", "step 1 +4.0")
    # trained in another sweep of the ledger: passed in by weights (``collect`` does)
    alone = [(w, r) for w, r in records if r.cell.row == "KDF"]
    assert "| KDF | " in render(spec(), alone).markdown  # its trainer unknown: unmeasured
    assert "| KDF † | " in render(spec(), alone, step_ones=firsts).markdown  # a rising step 1


def test_a_floor_record_round_trips_refuses_bad_files_and_is_not_overwritten(tmp_path):
    from clpr.results import floor

    found = floor.FloorRecord("ab" * 32, "ring_height", {"urban": 69.72, "suburb": 40.8})
    path = floor.put(found, tmp_path)
    assert path == tmp_path / "floors" / "ring_height-abababababab.json"
    assert floor.read(path) == found and floor.put(found, tmp_path) == path  # same: kept
    other = floor.FloorRecord("ab" * 32, "ring_height", {"urban": 70.0, "suburb": 40.8})
    with pytest.raises(ClprError, match="already records other numbers"):
        floor.put(other, tmp_path)
    assert floor.read(path) == found  # untouched
    more = floor.FloorRecord("ab" * 32, "untrained:minkloc3d", {"urban": 75.0, "suburb": 1.0})
    floor.put(more, tmp_path)
    assert floor.floors_under(tmp_path) == {"ab" * 32: {"urban": 75.0, "suburb": 40.8}}
    for text, message in [
        ("{", "not a floor record"),
        ('{"format": "clpr-record"}', "not a floor record"),
        ('{"format": "clpr-floor", "version": 1, "descriptor": "x"}', "missing or bad key"),
        ('{"format": "clpr-floor", "version": 1, "descriptor": "x", "prepared_sha256": "s", '
         '"recall_at_1": {"urban": NaN}}', "finite Recall@1 for urban"),
    ]:  # fmt: skip
        bad = tmp_path / "floors" / "bad.json"
        bad.write_text(text)
        with pytest.raises(ClprError, match=f"{bad}: .*{message}"):
            floor.floors_under(tmp_path)
        bad.unlink()


def test_the_same_cell_on_two_machines_is_shown_with_its_difference_and_the_seed_spread():
    from clpr.results.machines import across_machines

    def on(machine, kernels, r):
        r.steps = [{"step": 2, "cpu": machine, "cpu_flags": ["avx2"], "kernels": kernels}]
        return r

    records = [on("EPYC", "AVX2", r) for _, r in hand_made()]
    assert across_machines(records) == ""  # every definition from one machine
    again = on("EPYC", "DEFAULT", record("KDF", 0, 51.5, 2.5))  # KDF seed 0 is (50, 2) on AVX2
    table = across_machines([again] + records)  # the machine with most records comes first
    assert "| t / KDF / seed 0 | EPYC [avx2], AVX2 kernels | 50.00 / 2.00 | – | " \
           "2.65 / 1.00 (3 seeds) |" in table  # fmt: skip
    assert "| t / KDF / seed 0 | EPYC [avx2], DEFAULT kernels | 51.50 / 2.50 | +1.50 / +0.50 |" \
           in table  # fmt: skip
    assert table.count("| t / ") == 2  # only the definition measured twice
    again.step_one["sha256"] = "another step 1"  # the same definition from other weights
    assert across_machines([again] + records) == ""  # is another experiment
    # `precision: auto` is one definition that computes in bf16 where the CPU has it natively
    half = on("EPYC", "AVX512", record("KDF", 0, 49.0, 2.0))
    half.steps[0]["precision"] = "bf16"
    assert "| t / KDF / seed 0 | EPYC [avx2], AVX512 kernels, bf16 | 49.00 / 2.00 | -1.00 /" \
        in across_machines([half] + records)  # fmt: skip


def _ledger_of_hand_made(root):
    from clpr.results.ledger import Ledger

    ledger = Ledger(root)
    ledger.write_spec("t", spec(["F[KDF] <= 0.15 * F[Fine-tuning]"]).model_dump(
        mode="json", exclude={"base_dir"}))  # fmt: skip
    for _, r in hand_made():
        ledger.put(r)
    return ledger


def test_the_docs_block_is_generated_from_records_and_its_check_fails_on_an_edit(tmp_path):
    from typer.testing import CliRunner

    from clpr.cli import app
    from clpr.results.runner import BEGIN, END, check_docs, collect, update_docs

    ledger = _ledger_of_hand_made(tmp_path / "results")
    page = tmp_path / "docs" / "results.md"
    page.parent.mkdir()
    page.write_text(f"# Results\n\nhand-written notes stay\n\n{BEGIN}\n{END}\n\nmore notes\n")
    found = collect([ledger.root])
    update_docs(found, page, tmp_path / "docs" / "img")
    text = page.read_text()
    assert "hand-written notes stay" in text and text.endswith("more notes\n")
    assert "| KDF | **52.00 ± 2.65** / **2.00 ± 1.00** |" in text
    assert "within noise (2/3 seeds)" in text and "](img/results-t.png)" in text
    assert (tmp_path / "docs" / "img" / "results-t.png").stat().st_size > 1000
    assert check_docs(found, page, tmp_path / "docs" / "img") == []
    page.write_text(text.replace("52.00 ± 2.65", "52.10 ± 2.65"))  # one number edited by hand
    assert check_docs(found, page, tmp_path / "docs" / "img")
    result = CliRunner().invoke(app, ["results", str(ledger.root), "--check", str(page)])
    assert result.exit_code == 1 and "52.10" in result.output


def test_the_committed_results_page_is_current_with_the_ledger():
    """docs/results.md's generated block is what `clpr results results --check` expects."""
    from pathlib import Path

    from clpr.results.runner import check_docs, collect

    repo = Path(__file__).resolve().parents[1]
    found = collect([repo / "results"])
    diff = check_docs(found, repo / "docs" / "results.md", repo / "docs" / "img")
    again = "\nregenerate: clpr results results --docs docs/results.md"
    assert diff == [], "\n".join(diff[:20]) + again


def test_learning_curves_say_which_steps_levelled_off():
    from clpr.results.plateau import plateau_table, trends

    rising = [[e, "a", 10.0 + e] for e in range(1, 13)]  # +1 per epoch: +4 over the last third
    flat = [[e, env, 50.0 + (0.5 if e % 4 else -0.5)] for e in range(1, 13) for env in "ab"]
    curve = {"1": rising, "2": [[e, "a", 30.0] for e in range(1, 13)] + flat[1::2]}
    first, second = trends(curve)
    assert first.environments == ("a",) and first.gain == pytest.approx(4.0)
    assert not first.levelled() and first.final == pytest.approx(22.0) and first.epochs == 12
    assert second.environments == ("b",)  # a step's own environment, not the ones before it
    assert abs(second.gain) <= 1.0 and second.levelled()
    r = record("KDF", 0, 50, 2)
    r.produced["learning_curve"] = curve
    table = plateau_table([("KDF/0", r)])
    assert "| KDF / 0 | 22.0 (+4.0) @12 | 49.5 (" in table and table.splitlines()[2].endswith(
        "| yes |")  # fmt: skip
    curve["2"] = [[e, "b", 40.0 + e] for e in range(1, 13)]
    assert "| no: step 2 +4.0 |" in plateau_table([("KDF/0", r)])
    curve["2"] = [[e, "b", 40.0 + (0.26 * e if e >= 8 else 0.0)] for e in range(1, 13)]  # +1.04
    assert "| no: step 2 +1.04 |" in plateau_table([("KDF/0", r)])  # not "+1.0"
    curve["2"] = [[e, "b", 40.0 + e] for e in range(2, 13, 2)]  # 3 points in the last third
    assert plateau_table([("KDF/0", r)]).splitlines()[2].endswith("| – |")  # 5 points or none
    curve["2"] = [[12, "b", 40.0]]  # one point per step (a fused twin's): no verdict
    assert plateau_table([("KDF/0", r)]).splitlines()[2].endswith("@12 | – |")
    curve["3"] = [[e, "c", 60.0] for e in range(1, 13)]
    assert "| yes; step 2 unmeasured |" in plateau_table([("KDF/0", r)])
    assert plateau_table(hand_made()) == ""  # no record with a curve: no table


def test_the_cost_table_counts_a_shared_step_1_at_what_its_training_took():
    from clpr.results.cost import cost_table

    records = [r for _, r in hand_made()]
    for r in records:
        shared = r.cell.row == "KDF"  # continued from fine-tuning's step 1 of its seed
        r.step_one["trained_here"] = not shared
        r.steps = [
            {"step": 1, "cpu": "EPYC", "train_s": None if shared else 600.0 + 60 * r.cell.seed,
             "eval_s": None if shared else 30.0},
            {"step": 2, "cpu": "EPYC", "train_s": 120.0 * (2 if shared else 1), "eval_s": 30.0},
        ]  # fmt: skip
    md, text = cost_table(records, ["Fine-tuning", "KDF"])
    # step 1 R@1: environment a after step 1, mR@1 + F / 2 in matrix_with; mean over seeds
    step_one = sum(mr + f / 2 for mr, f in VALUES["Fine-tuning"]) / 3
    line = f"| Fine-tuning | minkloc3d | 3 | {step_one:.1f} | 42.0 / 16.0 | 11.0 | 2.0 | 1.0 |"
    assert line in md
    # KDF paid no step 1 of its own: its 11.0 minutes are fine-tuning's, seed by seed
    assert "| KDF | minkloc3d | 3 |" in md and "| 52.0 / 2.0 | 11.0 | 4.0 | 0.5 |" in md
    assert text.splitlines()[0].startswith("method,backbone,seeds,step 1 R@1")
    records[3].step_one["sha256"] = "from another sweep"  # its trainer is not recorded here
    md, _ = cost_table(records, ["Fine-tuning", "KDF"])
    assert "| 52.0 / 2.0 | 11.5 | 4.0 | 0.5 |" in md  # seeds 1 and 2 alone: 660 and 720 s


def test_a_claim_stated_by_two_sweeps_shows_both_verdicts_side_by_side():
    from clpr.results.claims_across import claims_across_sweeps

    text = "mR@1[KDF] >= mR@1[Fine-tuning] + 9"  # margins per seed: +1, 0, +2
    demo = render(spec([text, "F[KDF] <= F[Fine-tuning]"]), hand_made())
    later = [(n, r) for n, r in hand_made()]
    later[3][1].produced["recall_at_1"] = matrix_with(45, 2)  # KDF seed 0: margin -4
    plateau = render(spec([text]), later)
    table = claims_across_sweeps([("demo", demo.verdicts), ("plateau", plateau.verdicts)])
    assert "| claim | backbone | demo | plateau |" in table
    both = "holds (3/3 seeds), +1.00 | within noise (2/3 seeds), -0.67"
    assert f"| `{text}` | minkloc3d | {both} |" in table
    assert "F[KDF] <= F[Fine-tuning]" not in table  # stated by one sweep only
    assert claims_across_sweeps([("demo", demo.verdicts)]) == ""


def test_the_environments_table_gives_each_seeds_final_recall_per_environment():
    from clpr.results.environments import environment_table

    kdf, base = record("KDF", 1, 70.0, 5.0), record("Base", 0, 60.0, 9.0)
    kdf.produced.update(environments=["a", "b", "kitti"], trained=["a", "b"],
                        recall_at_1=[[80.0, None, 50.0], [75.0, 64.96, 41.04]])  # fmt: skip
    kdf.produced["recall_at_1"][-1][1] = float("nan")  # a NaN cell reads as missing, not 'nan'
    md, table = environment_table([("k", kdf), ("b", base)])
    lines = md.splitlines()
    assert lines[0] == "| row / seed | a | b | kitti (unseen) |"
    assert lines[2].startswith("| Base / 0 | ") and lines[2].endswith(" | – |")  # no kitti
    assert lines[3] == "| KDF / 1 | 75.0 | – | 41.0 |"  # the last step's row, not the first
    assert table.splitlines()[0] == "row,seed,a,b,kitti"
    assert environment_table([]) == ("", "")


def test_the_data_table_gives_each_steps_shares_from_the_records():
    from clpr.results.data_table import data_table

    r = record("KDF", 0, 50, 2)
    r.produced["data"] = {"1": {"train_scans": 700, "memory_clouds": 0, "updates": 900},
                          "2": {"train_scans": 760, "memory_clouds": 64, "updates": 700}}
    r.produced["batch_sizes"] = {"2": [16, 32]}  # step 1 shared: its batches are its trainer's
    md, text = data_table([("KDF/0", r)])
    assert "| KDF / 0 | 1 | 700 | 0 | 0.0% | – | – | – | 900 |" in md
    # 64 of 824 items, 64 of the 700 scans of the old environment, 32 of 760
    assert "| KDF / 0 | 2 | 760 | 64 | 7.8% | 9.1% | 32 | 4.2% | 700 |" in md
    assert text.splitlines()[2] == "KDF,0,2,760,64,0.0777,0.0914,32,0.0421,700"
    assert data_table(hand_made()) == ("", "")  # records without data: no table


def test_a_cell_run_again_on_another_machine_keeps_the_earlier_record_and_shows_it(tmp_path):
    from clpr.results.runner import collect, markdown

    ledger = Ledger(tmp_path / "results")
    ledger.write_spec("t", spec(["mR@1[KDF] >= mR@1[Fine-tuning]"]).model_dump(
        mode="json", exclude={"base_dir"}))  # fmt: skip
    for _, r in hand_made():
        ledger.put(_on("EPYC 9004", r, kernels="AVX512"))
    again = _on("EPYC 7003", record("KDF", 0, 30.0, 9.0))  # the new machine, from its step 1
    place = ledger.put(again)
    assert read_record(place).cell.seed == 0 and summary_of(read_record(place)).mean_recall == 30
    (kept,) = ledger.earlier()
    old = kept.get("t", "minkloc3d", "KDF", 0)
    assert old is not None and summary_of(old).mean_recall == 50  # the earlier machine's, kept
    assert (kept.root / "t" / "sweep.yaml").is_file()  # with its sweep file, a ledger of its own
    assert len(list(ledger.records())) == 6  # the current ledger holds one record per cell
    ledger.put(_on("EPYC 7003", record("KDF", 0, 31.0, 9.0)))  # the same machine: replaced
    assert len(list(kept.records())) == 1
    assert summary_of(ledger.get("t", "minkloc3d", "KDF", 0)).mean_recall == 31
    found = collect([ledger.root])
    assert [r.earlier for r in found] == [None, "EPYC 9004 [avx2], AVX512 kernels"]
    page = markdown(found, "img")
    assert "### t, on an earlier machine" in page and "EPYC 9004 [avx2], AVX512 kernels" in page
    earlier_part = page.split("### t, on an earlier machine")[1]
    # that machine's whole table: the kept cell, and the cells not run again on the new one
    assert "| KDF | **52.00 ± 2.65** / **2.00 ± 1.00** |" in earlier_part
    assert "holds (3/3 seeds)" in earlier_part and "6 of its 6 cells" in earlier_part
    # the current table pairs seed 0's KDF (new machine) with no Fine-tuning: other machine
    current_part = page.split("### t, on an earlier machine")[0]
    assert "seed 0 other machine" in current_part
