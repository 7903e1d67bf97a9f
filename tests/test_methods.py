"""Loss terms of every method against hand computations / naive loops, and a registry-wide
contract: every registered method runs a 2-step protocol on the tiny benchmark."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest
import torch
import torch.nn.functional as F
import yaml
from conftest import TINY_JOINT

from clpr import registry
from clpr.errors import ClprError
from clpr.methods.base import StepContext, build_method, relaxation
from clpr.methods.incloud import angles, structure_aware_loss
from clpr.methods.lwf import lwf_loss
from clpr.models.output import ModelOutput


def test_relaxation_matches_incloud_values():
    values = [relaxation(e - 1, 60) for e in (1, 15, 30, 31, 45, 60)]
    np.testing.assert_allclose(values, [0.9933, 0.933, 0.521, 0.479, 0.079, 0.0067], atol=6e-4)


def test_lwf_is_kl_over_embedding_dimensions():
    new, old = torch.tensor([[1.0, 2.0, 0.0]]), torch.tensor([[0.0, 2.0, 2.0]])
    q = torch.softmax(old / 2, 1)
    p = torch.softmax(new / 2, 1)
    expected = float((q * (q.log() - p.log())).sum())
    assert lwf_loss(new, old, 2.0).item() == pytest.approx(expected)
    assert lwf_loss(old, old, 2.0).item() == pytest.approx(0.0, abs=1e-7)
    # relative to the teacher's spread: the same value for both embeddings scaled by 1/100
    scaled = lwf_loss(new / 100, old / 100, 2.0, "embedding").item()
    assert scaled == pytest.approx(lwf_loss(new, old, 2.0, "embedding").item(), rel=1e-5)
    assert scaled > 1e-3 > lwf_loss(new / 100, old / 100, 2.0).item()


def test_angles_match_a_naive_loop():
    e = torch.randn(5, 3, dtype=torch.float64)
    a = angles(e)
    for i, j, k in itertools.product(range(5), repeat=3):
        u = F.normalize(e[j] - e[i], dim=0) if i != j else torch.zeros(3, dtype=e.dtype)
        v = F.normalize(e[k] - e[i], dim=0) if i != k else torch.zeros(3, dtype=e.dtype)
        assert a[i, j, k].item() == pytest.approx(float(u @ v), abs=1e-12)


def test_structure_loss_is_zero_for_a_rotated_scaled_copy_and_positive_otherwise():
    e = torch.randn(6, 4, dtype=torch.float64)
    q, _ = torch.linalg.qr(torch.randn(4, 4, dtype=torch.float64))
    assert structure_aware_loss(3 * e @ q + 1, e).item() == pytest.approx(0.0, abs=1e-12)
    assert structure_aware_loss(torch.randn(6, 4, dtype=torch.float64), e).item() > 0


class _Teacher(torch.nn.Module):
    def forward(self, clouds):
        return ModelOutput(clouds.mean(dim=1) * 2)


def _ctx(teacher=None, epoch=0):
    return StepContext(1, ("b",), None, teacher, torch.device("cpu"), epoch, 10)


@pytest.mark.parametrize("name", ["lwf", "incloud", "kdf"])
def test_distillation_methods_need_a_teacher_and_return_named_finite_terms(name):
    method = build_method(name, {})
    batch = SimpleNamespace(clouds=torch.randn(6, 32, 3))
    out = ModelOutput(torch.randn(6, 3, requires_grad=True))
    assert method.loss_terms(batch, out, _ctx()) == {}
    terms = method.loss_terms(batch, out, _ctx(_Teacher()))
    assert terms and all(torch.isfinite(v) and v.requires_grad for v in terms.values())


def test_kdf_fusion_concatenates_old_and_new_and_switches_off():
    clouds = torch.randn(4, 16, 3)
    model = _Teacher()
    kdf = build_method("kdf", {})
    assert kdf.describe(model, None, clouds).shape == (4, 3)
    assert kdf.describe(model, _Teacher(), clouds).shape == (4, 6)  # D doubles
    assert build_method("kdf", {"fusion": False}).describe(model, _Teacher(), clouds).shape == (
        4,
        3,
    )
    only_rkd = build_method("kdf", {"dkd": False})
    out = ModelOutput(torch.randn(4, 3, requires_grad=True))
    assert set(only_rkd.loss_terms(SimpleNamespace(clouds=clouds), out, _ctx(_Teacher()))) == {
        "rkd"
    }


def test_unknown_method_and_parameter():
    with pytest.raises(ClprError, match="unknown method 'kdff'; valid: .*kdf"):
        build_method("kdff", {})
    with pytest.raises(ClprError, match="unknown parameter\\(s\\) lamda"):
        build_method("kdf", {"lamda": 1})
    with pytest.raises(ClprError, match="divergence must be skl or kl or js"):
        build_method("kdf", {"divergence": "hellinger"})


def step_one_of(trained_run, kind: str):
    """The session's shared step 1 of a place-recognition loss kind (a shared step 1 ends
    bit-identical to one trained in place: tests/test_engine.py)."""
    return trained_run("method.name=finetune" if kind == "triplet" else "method.name=ccl")


@pytest.mark.parametrize("name", registry.names("methods"))
def test_every_method_runs_a_two_step_protocol(name, trained_run):
    import csv
    import json

    method = build_method(name, {})
    if name == "joint":  # one step by design
        run = trained_run("method.name=joint", protocol=TINY_JOINT)
    elif name in ("finetune", "ccl"):  # they train the shared step 1s themselves
        run = step_one_of(trained_run, method.place_kind)
    else:
        first = step_one_of(trained_run, method.place_kind)
        run = trained_run(f"method.name={name}", f"initial_from={first}")
    recall = json.loads((run / "recall_matrix.json").read_text())
    matrix = np.array([[np.nan if v is None else v for v in r] for r in recall["recall_at_1"]])
    steps = 1 if name == "joint" else 2
    assert matrix.shape == (steps, len(recall["environments"])) and np.isfinite(matrix[-1]).all()
    assert ((matrix[-1] >= 0) & (matrix[-1] <= 100)).all()
    with (run / "scalars.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    last = [r for r in rows if int(r["step"]) == steps]  # a shared step 1 logs no rows here
    assert last and {int(r["step"]) for r in rows} <= set(range(1, steps + 1))
    terms = {k: v for r in last for k, v in json.loads(r["terms"]).items()}
    fired = {k: v for r in last for k, v in json.loads(r["terms_nonzero"]).items()}
    assert "place" in terms and all(np.isfinite(v) for v in terms.values()), terms
    own = set(terms) - {"place"}
    # every method but fine-tuning and joint training adds a term of its own in step 2, and a
    # term that never fires is a bug until shown otherwise
    assert bool(own) == (name not in ("finetune", "joint")), terms
    assert all(fired[t] > 0 for t in own), fired
    # the trained method's state (EWC penalties, fusion, projector ...) loads into a fresh
    # method and comes back unchanged (None: modules built when a step begins keep it pending)
    state = torch.load(run / "checkpoints" / f"step_{steps}.pt", weights_only=False)["method"]
    fresh = build_method(name, {})
    fresh.load_state_dict(state)
    assert _agrees(fresh.state_dict(), state), name


def _agrees(mine, trained) -> bool:
    if mine is None:
        return True
    if isinstance(mine, torch.Tensor) or isinstance(trained, torch.Tensor):
        return isinstance(trained, torch.Tensor) and torch.equal(mine, trained)
    if isinstance(mine, dict):
        return mine.keys() == trained.keys() and all(_agrees(mine[k], trained[k]) for k in mine)
    if isinstance(mine, (list, tuple)):
        return len(mine) == len(trained) and all(_agrees(a, b) for a, b in zip(mine, trained))
    return mine == trained


def test_ewc_penalty_by_hand_and_fisher_on_the_given_past_batches():
    from clpr.methods.ewc import diagonal_fisher, ewc_penalty

    model = torch.nn.Linear(2, 1, bias=False)
    with torch.no_grad():
        model.weight[:] = torch.tensor([[1.0, 2.0]])
    anchor = {"weight": torch.tensor([[0.0, 0.0]])}
    fisher = {"weight": torch.tensor([[3.0, 0.5]])}
    assert ewc_penalty(model, anchor, fisher).item() == pytest.approx(3 * 1 + 0.5 * 4)

    class Wrap(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.lin = torch.nn.Linear(1, 1, bias=False)

        def forward(self, clouds):
            return ModelOutput(self.lin(clouds[:, 0, :1]))

    net = Wrap()
    with torch.no_grad():
        net.lin.weight.fill_(2.0)

    def loss(emb, pos, neg):  # L = sum(emb) -> dL/dw = sum(x)
        return emb.sum(), {}

    past = [
        SimpleNamespace(clouds=torch.tensor([[[1.0]], [[2.0]]]), positives=None, negatives=None),
        SimpleNamespace(clouds=torch.tensor([[[0.5]]]), positives=None, negatives=None),
    ]
    f = diagonal_fisher(net, past, loss)
    assert f["lin.weight"].item() == pytest.approx((3.0**2 + 0.5**2) / 2)
    assert net.lin.weight.grad is None  # the real model is untouched


def test_ewc_fisher_is_on_the_past_steps_own_data_never_new_data_or_memory_one_per_step():
    from clpr.methods.ewc import EWC, diagonal_fisher, ewc_penalty

    class Lin(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.lin = torch.nn.Linear(3, 3)

        def forward(self, clouds):
            return ModelOutput(self.lin(clouds.mean(dim=1)))

    seen = []
    past_clouds = torch.randn(4, 8, 3, generator=torch.Generator().manual_seed(1))

    def source(name, clouds):
        def batches():
            seen.append(name)
            yield SimpleNamespace(clouds=clouds, positives=None, negatives=None)

        return batches

    loss = lambda e, p, n: ((e**2).sum(), {})  # noqa: E731
    teachers = [Lin(), Lin()]
    model = Lin()
    method = EWC(EWC.Params())
    for step, teacher in enumerate(teachers, start=1):
        ctx = StepContext(
            step,
            ("b",),
            model,
            teacher,
            torch.device("cpu"),
            0,
            1,
            memory_batches=source("memory", torch.randn(4, 8, 3)),
            past_batches=source("past", past_clouds),
            place_loss=loss,
        )
        method.before_step(ctx)
    assert seen == ["past", "past"] and len(method.penalties) == 2  # one penalty per past step
    first = method.penalties[0]
    expected = diagonal_fisher(teachers[0], source("check", past_clouds)(), loss)
    torch.testing.assert_close(first["fisher"]["lin.weight"], expected["lin.weight"])
    torch.testing.assert_close(first["anchor"]["lin.bias"], teachers[0].lin.bias.detach())
    terms = method.loss_terms(None, None, ctx)
    total = sum(ewc_penalty(model, p["anchor"], p["fisher"]) for p in method.penalties)
    assert terms["ewc"].item() == pytest.approx(100.0 * total.item()) and total.item() > 0
    restored = EWC(EWC.Params())
    restored.load_state_dict(method.state_dict())
    assert restored.loss_terms(None, None, ctx)["ewc"].item() == pytest.approx(terms["ewc"].item())


def test_the_evaluation_cache_reuses_last_steps_descriptors_for_the_teacher_half_exactly():
    import copy

    from clpr.engine.descriptors import DescriptorCache

    torch.manual_seed(0)

    class Net(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.inner = torch.nn.Sequential(torch.nn.Flatten(), torch.nn.Linear(48, 5))

        def forward(self, clouds):
            return ModelOutput(self.inner(clouds))

    class Refuses(torch.nn.Module):  # a teacher that must not be run when the cache has it
        def forward(self, clouds):
            raise AssertionError("teacher recomputed")

    kdf, cache = build_method("kdf", {}), DescriptorCache()
    clouds = torch.randn(3, 16, 3)
    model = Net()
    step1 = kdf.describe(cache.recording(model), cache.replaying(None), clouds)
    cache.advance()  # step 1's evaluation is over
    teacher = copy.deepcopy(model)
    model.inner[1].weight.data += 1.0  # step 2 trains the model
    fused = kdf.describe(cache.recording(model), cache.replaying(Refuses()), clouds)
    torch.testing.assert_close(
        fused, torch.cat([teacher(clouds).embedding, model(clouds).embedding], 1), rtol=0, atol=0
    )
    torch.testing.assert_close(fused[:, :5], step1, rtol=0, atol=0)
    other = torch.randn(2, 16, 3)  # not seen last step: the teacher runs
    got = kdf.describe(cache.recording(model), cache.replaying(teacher), other)
    torch.testing.assert_close(got[:, :5], teacher(other).embedding)
    cache.advance()
    cache.advance()  # two steps later nothing of step 1 or 2 is kept
    assert len(cache) == 0


def test_the_frozen_teacher_describes_a_batch_once_per_step():
    """Learning-curve points describe the step's environment again and again: the teacher,
    frozen for the step, runs once per batch and answers the same bits after."""
    from clpr.engine.descriptors import DescriptorCache

    class Counting(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.inner = torch.nn.Sequential(torch.nn.Flatten(), torch.nn.Linear(48, 5))
            self.calls = 0

        def forward(self, clouds):
            self.calls += 1
            return ModelOutput(self.inner(clouds))

    torch.manual_seed(0)
    kdf, cache, teacher, model = build_method("kdf", {}), DescriptorCache(), Counting(), Counting()
    clouds = torch.randn(3, 16, 3)
    first = kdf.describe(model, cache.replaying(teacher), clouds)  # a curve point
    again = kdf.describe(cache.recording(model), cache.replaying(teacher), clouds)  # step's end
    assert teacher.calls == 1 and model.calls == 2
    torch.testing.assert_close(again[:, :5], first[:, :5], rtol=0, atol=0)
    cache.advance()  # the next step has another teacher: nothing of this one's answers stays
    assert not cache.teacher_now
    kdf.describe(model, cache.replaying(Counting()), torch.randn(2, 16, 3))
    assert len(cache.teacher_now) == 1


def test_a_kdf_recogniser_keeps_nothing_per_query():
    """describe is pure: 2 000 queries through a fusing recogniser leave no state behind."""
    from clpr.place.recognizer import PlaceRecognizer

    torch.manual_seed(0)
    kdf = build_method("kdf", {})
    before = {k: (type(v), len(v) if hasattr(v, "__len__") else None) for k, v in vars(kdf).items()}
    recogniser = PlaceRecognizer(kdf, _Teacher(), _Teacher())
    database = np.random.default_rng(0).uniform(-1, 1, size=(20, 32, 3)).astype(np.float32)
    recogniser.build_database(database, np.zeros((20, 2)))
    rng = np.random.default_rng(1)
    for _ in range(2000):
        recogniser.query(rng.uniform(-1, 1, size=(32, 3)).astype(np.float32))
    after = {k: (type(v), len(v) if hasattr(v, "__len__") else None) for k, v in vars(kdf).items()}
    assert after == before
    assert len(recogniser.database) == 20


MEMORY_TERMS = {"ccl": ["distribution"], "micl": ["mi_seen", "mi_cp"]}


@pytest.mark.parametrize(
    "name, params",
    [("ccl", "{}"), ("micl", "{}"), ("micl", "{place: contrastive}")],
)
def test_memory_terms_fire_on_at_least_95_percent_of_step_2_batches(name, params, trained_run):
    import csv
    import json

    schedule = ("batch.initial=16",)  # one epoch per step
    given = [] if params == "{}" else [f"method.params={params}"]
    first = []  # MICL-C starts from CCL's contrastive step 1 (the same as one trained in place)
    if build_method(name, yaml.safe_load(params)).place_kind == "contrastive" and name != "ccl":
        first = [f"initial_from={trained_run(*schedule, 'method.name=ccl')}"]
    run = trained_run(*schedule, f"method.name={name}", *given, *first)
    with (run / "scalars.csv").open(newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["step"] == "2"]
    assert len(rows) == 1
    for row in rows:
        fired = json.loads(row["terms_nonzero"])
        for term in MEMORY_TERMS[name]:
            assert fired.get(term, 0.0) >= 0.95, (term, fired)
            assert json.loads(row["terms"])[term] > 0


def test_fusion_changes_the_retrieval_descriptor_not_training(trained_run):
    """A Table V row with fusion trains as its twin without it, and KDF without its two losses
    as replaying fine-tuning (Base): the same weights after every step, so the fused rows'
    training repeats their twins' (experiments/fusion_twins.py measures it on the demo Table V)."""
    from clpr.run import RunFolder

    fused = trained_run("method.name=kdf")
    first = f"initial_from={fused}"
    twins = [
        (fused, trained_run("method.name=kdf", "method.params={fusion: false}", first)),
        (
            trained_run("method.name=finetune", "method.params={replay: true}", first),
            trained_run("method.name=kdf", "method.params={rkd: false, dkd: false}", first),
        ),
    ]
    for a, b in twins:
        after = [RunFolder(run).load_step(2).model for run in (a, b)]
        assert after[0].keys() == after[1].keys()
        assert all(torch.equal(after[0][k], after[1][k]) for k in after[0]), (a, b)
        before = RunFolder(a).load_step(1).model
        assert any(not torch.equal(before[k], after[0][k]) for k in before)  # step 2 trained


def test_a_fused_run_on_its_twins_steps_equals_one_trained(trained_run, tiny_prepared, tmp_path):
    """``steps_from``: KDF with fusion evaluated on the steps of KDF without it gives the recall
    of KDF with fusion trained in full, and a run that would train otherwise is refused."""
    from conftest import TINY_2STEP, tiny_config

    from clpr.engine.train import run_protocol
    from clpr.protocol import load_protocol
    from clpr.run import RunFolder

    fused = trained_run("method.name=kdf")
    plain = trained_run("method.name=kdf", "method.params={fusion: false}", f"initial_from={fused}")
    protocol = load_protocol(TINY_2STEP)
    cfg = tiny_config("method.name=kdf", f"steps_from={plain}")
    twin = run_protocol(cfg, protocol, tiny_prepared, tmp_path / "twin", progress=False)
    trained = np.array(RunFolder(fused).load_step(2).recall, dtype=float)
    np.testing.assert_array_equal(twin, trained)
    assert not np.array_equal(twin, np.array(RunFolder(plain).load_step(2).recall, dtype=float))
    # its record is the trained run's: the same definition, the same step 1, not trained here
    from clpr.results.collect import record_of_run
    from clpr.results.record import Cell

    cell = Cell("s", "minkloc3d", "KDF", "triplet", 0)
    ours, theirs = record_of_run(tmp_path / "twin", cell), record_of_run(fused, cell)
    assert ours.definition == theirs.definition
    assert ours.step_one["sha256"] == theirs.step_one["sha256"]
    assert not ours.step_one["trained_here"]
    # it names the training it evaluated, and that training's loss terms and batches
    plain_record = record_of_run(plain, cell)
    assert ours.produced["steps_of"] == {
        "definition_sha256": plain_record.definition_sha256,
        "method": plain_record.definition["method"],
    }
    assert ours.produced["loss_terms"] == plain_record.produced["loss_terms"]
    assert ours.produced["loss_terms"]["2"]["mean"]["rkd"] > 0
    assert ours.produced["batch_sizes"] == plain_record.produced["batch_sizes"]
    assert "steps_of" not in theirs.produced
    # KDF without its losses on Base's steps (Table V's Base + fusion): as if trained itself
    start, no_losses = f"initial_from={fused}", "method.params={rkd: false, dkd: false}"
    base = trained_run("method.name=finetune", "method.params={replay: true}", start)
    cfg = tiny_config("method.name=kdf", no_losses, f"steps_from={base}")
    on_base = run_protocol(cfg, protocol, tiny_prepared, tmp_path / "on-base", progress=False)
    alone = RunFolder(trained_run("method.name=kdf", no_losses, start)).load_step(2).recall
    np.testing.assert_array_equal(on_base, np.array(alone, dtype=float))
    other = tiny_config("method.name=kdf", "method.params={tau: 0.05}", f"steps_from={plain}")
    with pytest.raises(ClprError, match="steps_from: .* different 'method'"):
        run_protocol(other, protocol, tiny_prepared, tmp_path / "refused", progress=False)
    assert not (tmp_path / "refused").exists()
