"""Seeds in sweep tables: mean ± std per cell, paired differences to the reference row (known
matrices -> known means, standard deviations, differences and sign counts), the time estimate."""

import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from clpr.report.summary import RunSummary
from clpr.results import seeds
from clpr.results.spec import SweepSpec
from clpr.results.tables import methods_table

N = float("nan")
# (step-1 R@1 of env a, final R@1 of a, final R@1 of b) per seed: mR@1 = mean(final a, final b),
# F = step-1 a - final a (b is introduced at the last step: nothing to forget yet)
RUNS = {
    "FT": [(80, 60, 70), (82, 58, 74), (78, 64, 70)],  # mR 65 66 67, F 20 24 14
    "EWC": [(80, 76, 72), (82, 74, 70), (78, 72, 72)],  # mR 74 72 72, F 4 8 6
    "KDF": [(80, 75, 71), (82, 76, 72), (78, 70, 68)],  # mR 73 74 69, F 5 6 8
}


def _run(method, seed, a1, a2, b2):
    return RunSummary(
        path=Path(f"/x/{method}/{seed}"), label=method, method=method.lower(), backbone="bb",
        seed=seed, environments=["a", "b"], trained=["a", "b"], steps=["1", "2"],
        recall_at_1=np.array([[a1, N], [a2, b2]], float), recall_at_1pct=np.full((2, 2), N),
        total_steps=2,
    )  # fmt: skip


def _spec(**extra):
    return SweepSpec(
        name="t", protocol="p", methods=[{"name": m.lower(), "label": m} for m in RUNS],
        backbones=[{"name": "bb"}], seeds=[0, 1, 2], **extra,
    )  # fmt: skip


def _done():
    return {
        (m, "bb"): [_run(m, s, *values) for s, values in enumerate(rows)]
        for m, rows in RUNS.items()
    }


def test_spread_and_paired_differences_by_hand():
    s = seeds.spread([65.0, 66.0, 67.0])
    assert (s.mean, s.std, s.n) == (66.0, 1.0, 3) and s.text() == "66.00 ± 1.00"
    assert seeds.spread([5.0]).text() == "5.00" and math.isnan(seeds.spread([5.0]).std)
    assert seeds.spread([N]).text() == "–"
    d = seeds.paired({0: 65.0, 1: 66.0, 2: 67.0}, {0: 73.0, 1: 74.0, 2: 69.0})  # -8 -8 -2
    assert d.difference.mean == pytest.approx(-6.0)
    assert d.difference.std == pytest.approx(math.sqrt(12.0))
    assert d.agree == 3 and d.seeds == (0, 1, 2) and d.text() == "-6.00 ± 3.46 (3/3)"
    mixed = seeds.paired({0: 74.0, 1: 72.0, 2: 72.0}, {0: 73.0, 1: 74.0, 2: 69.0})  # +1 -2 +3
    assert mixed.difference.mean == pytest.approx(2 / 3) and mixed.agree == 2
    only_two = seeds.paired({0: 1.0, 1: 2.0}, {1: 1.0, 2: 0.0})  # seed 1 is the only pair
    assert only_two.seeds == (1,) and only_two.text() == "+1.00 (1/1)"


def test_methods_table_with_seeds_gives_mean_std_and_paired_rows():
    md, csv_text = methods_table(_spec(), _done())
    lines = md.splitlines()
    ft = next(line for line in lines if line.startswith("| FT |"))
    assert "66.00 ± 1.00 / 19.33 ± 5.03" in ft  # F 20 24 14
    kdf = next(line for line in lines if line.startswith("| KDF |"))
    assert "72.00 ± 2.65 / 6.33 ± 1.53" in kdf  # mR 73 74 69, F 5 6 8
    ewc = next(line for line in lines if line.startswith("| EWC |"))
    assert "**72.67 ± 1.15** / **6.00 ± 2.00**" in ewc  # the best means are bold
    assert "method − KDF" in md  # the last row is the default reference
    ft_paired = [line for line in lines if line.startswith("| FT |")][1]
    assert "-6.00 ± 3.46 (3/3) / +13.00 ± 6.24 (3/3)" in ft_paired  # F diffs 15 18 6
    ewc_paired = [line for line in lines if line.startswith("| EWC |")][1]
    assert "+0.67 ± 2.52 (2/3)" in ewc_paired
    header = csv_text.splitlines()[0]
    assert "bb mR@1 mean" in header and "bb F std" in header
    md_ref, _ = methods_table(_spec(reference="FT"), _done())
    assert "method − FT" in md_ref
    with pytest.raises(ValidationError, match="reference: no row 'LwF'"):  # with the file
        _spec(reference="LwF")


def test_one_seed_keeps_the_plain_cells():
    spec = SweepSpec(
        name="t", protocol="p", methods=[{"name": "ft", "label": "FT"}],
        backbones=[{"name": "bb"}], seeds=[0],
    )  # fmt: skip
    md, _ = methods_table(spec, {("FT", "bb"): [_run("FT", 0, 80, 60, 70)]})
    assert "| FT | **65.00** / **20.00** |" in md and "paired" not in md


def test_time_left_from_finished_cells_of_each_kind():
    finished = {True: [100.0, 200.0], False: [50.0]}
    assert seeds.estimate_left_s(finished, [True, False, False]) == 250.0
    assert seeds.estimate_left_s({True: [120.0], False: []}, [False]) == 120.0  # borrowed
    assert seeds.estimate_left_s({True: [], False: []}, [True]) is None
    # a running cell 100 s into a 150 s kind; one past its kind's mean counts 0, not negative
    assert seeds.estimate_left_s(finished, [True, True], [100.0, 400.0]) == 50.0
    assert seeds.format_duration(None) == "unknown"
    assert seeds.format_duration(250.0) == "4 min" and seeds.format_duration(4000) == "1 h 07 min"


def test_the_mean_matrix_of_a_cells_seeds_for_its_heat_map():
    runs = _done()[("FT", "bb")]
    mean = seeds.mean_matrix_run(runs, "FT, mean of 3 seeds")
    np.testing.assert_allclose(
        mean.recall_at_1, [[80, N], [(60 + 58 + 64) / 3, (70 + 74 + 70) / 3]]
    )
    assert mean.seed == -1 and mean.label == "FT, mean of 3 seeds"
    assert mean.mean_recall == pytest.approx(np.mean([r.mean_recall for r in runs]))  # linear
    assert mean.forgetting == pytest.approx(80 - 182 / 3)  # the mean matrix's own F
    other = _run("FT", 3, 80, 60, 70)
    other.environments = ["a", "c"]
    with pytest.raises(ValueError, match="differ"):
        seeds.mean_matrix_run([runs[0], other], "x")
