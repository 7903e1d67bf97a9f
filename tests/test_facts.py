"""Numbers of a results page's prose with their sources in the records: rewritten by
`clpr results --docs`, checked by `--check`, on hand-made records with known values."""

from __future__ import annotations

import dataclasses

import pytest
from test_results import _ledger_of_hand_made, hand_made

from clpr.errors import ClprError
from clpr.results.facts import STRICT, Fact, evaluate, formatted, render_facts

RECORDS = {"t": [r for _, r in hand_made()]}  # Fine-tuning mR@1 40, 42, 44; KDF 50, 51, 55


def test_a_fact_is_the_mean_over_seeds_or_one_seed_and_terms_add():
    assert evaluate(Fact.parse("t: mR@1[KDF]"), RECORDS) == pytest.approx(52.0)
    assert evaluate(Fact.parse("t: F[Fine-tuning], seed 2"), RECORDS) == pytest.approx(10.0)
    assert evaluate(Fact.parse("t: mR@1[KDF] - mR@1[Fine-tuning]"), RECORDS) == pytest.approx(10)
    assert evaluate(Fact.parse("t: 0.5 * F[Fine-tuning]"), RECORDS) == pytest.approx(8.0)
    # the tables' ±: sample std over seeds, of one row or of the paired difference (10, 9, 11)
    assert evaluate(Fact.parse("t: sd(mR@1[Fine-tuning])"), RECORDS) == pytest.approx(2.0)
    assert evaluate(Fact.parse("t: sd(mR@1[KDF] - mR@1[Fine-tuning])"), RECORDS) == pytest.approx(1)
    # R@1 on one environment after step 1: env a = mR@1 - F/2 + F (matrix_with)
    assert evaluate(Fact.parse("t: R@1[KDF; a; step 1], seed 0"), RECORDS) == pytest.approx(51)


def test_a_loss_term_is_its_mean_over_a_step_and_an_unknown_term_is_named():
    record = RECORDS["t"][0]
    terms = {"2": {"epochs": 3, "mean": {"ewc": 0.25, "place": 0.5}}}
    with_terms = dataclasses.replace(record, produced={**record.produced, "loss_terms": terms})
    records = {"t": [with_terms]}
    row, seed = with_terms.cell.row, with_terms.cell.seed
    fact = Fact.parse(f"t: loss[{row}; ewc; step 2] - loss[{row}; place; step 2], seed {seed}")
    assert evaluate(fact, records) == pytest.approx(-0.25)
    with pytest.raises(ClprError, match=r"loss\[.*name a step and a term of \['ewc', 'place'\]"):
        evaluate(Fact.parse(f"t: loss[{row}; lwf; step 2], seed {seed}"), records)
    with pytest.raises(ClprError, match="steps with loss terms: \\['2'\\]"):
        evaluate(Fact.parse(f"t: loss[{row}; ewc; step 3], seed {seed}"), records)


@pytest.mark.parametrize("source, message", [
    ("mR@1[KDF]", "write 'SWEEP: METRIC[ROW]'"),
    ("u: mR@1[KDF]", "no such sweep"),
    ("t: mR@1[LwF]", "no record of row 'LwF'"),
    ("t: mR@1[KDF], seed 7", "no record of row 'KDF', seed 7"),
    ("t: R@1[KDF; moon]", "name an environment"),
    ("t: speed[KDF]", "is not METRIC[ROW"),
])  # fmt: skip
def test_a_source_that_names_nothing_recorded_is_refused(source, message):
    with pytest.raises(ClprError, match=message.replace("[", r"\[")):
        evaluate(Fact.parse(source), RECORDS)


def test_a_number_keeps_its_decimals_sign_and_minus():
    assert formatted(52.0, "51.9") == "52.0"
    assert formatted(-0.184, "−0.20") == "−0.18"
    assert formatted(0.53, "+0.5") == "+0.5"
    assert formatted(-0.004, "+0.00") == "+0.00"  # no negative zero


def test_prose_numbers_are_rewritten_and_an_edit_or_a_bare_number_is_named():
    text = (
        "KDF ends at 51.0<!--= t: mR@1[KDF] --> (fine-tuning 42<!--= t: mR@1[Fine-tuning] -->),\n"
        "`0.25` in code is not prose, nor is a table:\n\n| a | 3.14 |\n\n"
        "<!--numbers: cited--> the paper reports 97.2 here\n\n"
        "but 12.5 here has no source.\n"
    )
    out, problems = render_facts(text, RECORDS)
    assert out.startswith("KDF ends at 52.0<!--= t: mR@1[KDF] --> (fine-tuning 42<!--=")
    assert problems == ["line 1: 51.0 is 52.0 in the records (t: mR@1[KDF])",
                        "line 8: 12.5 has no source (<!--= SWEEP: METRIC[ROW] -->)"]  # fmt: skip
    assert render_facts(out, RECORDS, strict=False)[1] == []  # current, bare numbers allowed


def test_the_page_check_fails_on_an_edited_prose_number(tmp_path):
    from clpr.results.runner import BEGIN, END, check_docs, collect, update_docs

    ledger = _ledger_of_hand_made(tmp_path / "results")
    page = tmp_path / "results.md"
    page.write_text(f"{STRICT}\n# Results\n\nKDF: 0.0<!--= t: mR@1[KDF] -->.\n\n{BEGIN}\n{END}\n"
                    "\nAfter: F 0<!--= t: F[KDF], seed 1 -->.\n")  # fmt: skip
    found = collect([ledger.root])
    update_docs(found, page, tmp_path / "img")
    text = page.read_text()
    assert "KDF: 52.0<!--=" in text and "After: F 3<!--=" in text
    assert check_docs(found, page, tmp_path / "img") == []
    page.write_text(text.replace("KDF: 52.0", "KDF: 52.1"))
    assert check_docs(found, page, tmp_path / "img")[-1].endswith(
        "line 4: 52.1 is 52.0 in the records (t: mR@1[KDF])")  # fmt: skip
    page.write_text(text.replace("After: F 3", "After: F 3, and 4.2 more"))
    problems = check_docs(found, page, tmp_path / "img")
    assert problems and "4.2 has no source" in problems[-1] and "line 1" not in problems[-1]


def test_a_sweeps_own_block_opens_the_page_with_its_table_claims_and_cost(tmp_path):
    from clpr.results.runner import BEGIN, END, check_docs, collect, update_docs

    ledger = _ledger_of_hand_made(tmp_path / "results")
    page = tmp_path / "results.md"
    lead = "<!-- generated by `clpr results` for t -->\n<!-- end of t -->\n"
    page.write_text(f"# Results\n\n{lead}\nprose\n\n{BEGIN}\n{END}\n")
    found = collect([ledger.root])
    update_docs(found, page, tmp_path / "img")
    text = page.read_text()
    opening = text[: text.index("<!-- end of t -->")]
    assert "| KDF | **52.00 ± 2.65** / **2.00 ± 1.00** |" in opening  # the methods table
    assert "**1 claim:** 1 within noise" in opening  # its claims, counted (no cost table asked)
    assert "### t" in text[text.index(BEGIN) :]  # the whole section stays in the block
    assert check_docs(found, page, tmp_path / "img") == []
    page.write_text(text.replace("**52.00 ± 2.65**", "**52.10 ± 2.65**", 1))
    assert any("52.10" in line for line in check_docs(found, page, tmp_path / "img"))


def test_a_strict_line_checks_its_part_of_the_page_up_to_the_next_top_level_heading():
    text = (f"# Results\n\n{STRICT}\n\nKDF ends at 12.5 here.\n\n## A section\n\nAnd 3.25 there."
            "\n\n# Another part\n\nFree: 7.75.\n")  # fmt: skip
    problems = render_facts(text, RECORDS, strict=False)[1]
    assert [p.split(":")[0] for p in problems] == ["line 5", "line 9"]
    assert all("has no source" in p for p in problems)


def test_a_fact_over_two_rows_counts_only_seeds_whose_records_pair():
    from test_results import _on

    records = [_on("EPYC", r) for _, r in hand_made()]  # KDF - Fine-tuning: 10, 9, 11
    _on("Xeon", records[4])  # KDF seed 1 ran on another CPU: its difference is not counted
    paired = {"t": records}
    assert evaluate(Fact.parse("t: mR@1[KDF] - mR@1[Fine-tuning]"), paired) == pytest.approx(10.5)
    assert evaluate(Fact.parse("t: mR@1[KDF]"), paired) == pytest.approx(52.0)  # one row: all
    for r in records[3:]:
        r.step_one = {**r.step_one, "sha256": "elsewhere"}  # every KDF seed: another step 1
    with pytest.raises(ClprError, match=r"no seed whose records pair \(seed 0: KDF and "
                                        r"Fine-tuning, other step 1\)"):  # fmt: skip
        evaluate(Fact.parse("t: mR@1[KDF] - mR@1[Fine-tuning]"), paired)
