import pytest

from clpr import registry
from clpr.errors import ClprError
from clpr.protocol import check_prepared, load_protocol


def test_builtin_protocols_load_and_are_registered():
    assert {"4step", "2step", "synth-4step", "synth-2step"} <= set(registry.names("protocols"))
    p = load_protocol("synth-4step")
    assert p.trained_environments() == ["urban", "campus", "riverside", "suburb"]
    assert p.steps[-1].evaluate[-1] == "unseen"
    assert load_protocol("4step").environments["inhouse"].sets("inhouse") == [
        "business",
        "residential",
        "university",
    ]
    assert len(load_protocol("2step").steps) == 2
    joint = load_protocol("synth-joint")  # the upper bound: one step with every environment
    assert len(joint.steps) == 1 and joint.steps[0].train == p.trained_environments()


def test_unknown_protocol_lists_valid_names():
    with pytest.raises(ClprError, match="unknown protocol 'five-step'; valid: .*synth-4step"):
        load_protocol("five-step")


@pytest.mark.parametrize(
    "body, message",
    [
        (
            "name: x\nenvironments: {a: {style: multi_session, test_m: 25, train_positive_m: 10, "
            "train_negative_m: 50}}\nsteps: [{train: [b], evaluate: [a]}]",
            "names environment 'b'",
        ),
        (
            "name: x\nenvironments: {a: {style: multi_session, test_m: 25, train_positive_m: 10, "
            "train_negative_m: 50, colour: red}}\nsteps: [{train: [a], evaluate: [a]}]",
            "environments.a.colour: Extra inputs are not permitted",
        ),
        (
            "name: x\nenvironments: {a: {style: multi_session, test_m: far}}\nsteps: []",
            "environments.a.test_m",
        ),
        (
            "name: x\nenvironments: {a: {style: multi_session, test_m: 25, train_positive_m: 10, "
            "train_negative_m: 50}, b: {style: multi_session, test_m: 25, train_positive_m: 10, "
            "train_negative_m: 50}}\nsteps: [{train: [a], evaluate: [a]}, "
            "{train: [b], evaluate: [b]}]",
            "step 2 does not evaluate 'a'",
        ),
        (
            "name: x\nenvironments: {k: {style: single_session, test_m: 3}}\n"
            "steps: [{train: [k], evaluate: [k]}]",
            "'k' is trained but has no train thresholds",
        ),
        ("name: [unclosed", "not valid YAML"),
    ],
)
def test_invalid_protocol_files_name_the_key(tmp_path, body, message):
    path = tmp_path / "p.yaml"
    path.write_text(body)
    with pytest.raises(ClprError, match=message) as info:
        load_protocol(path)
    assert "\n" not in str(info.value) and "p.yaml" in str(info.value)


def test_check_prepared_against_artifacts(tiny_prepared, tmp_path):
    check_prepared(load_protocol("synth-4step"), tiny_prepared)
    with pytest.raises(ClprError, match="needs environment 'oxford'"):
        check_prepared(load_protocol("4step"), tiny_prepared)
    with pytest.raises(ClprError, match="prepared.json: not found"):
        check_prepared(load_protocol("synth-4step"), tmp_path)
