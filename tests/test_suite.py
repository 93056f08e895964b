"""Suite validation: every malformed suite exits 2 with one line naming file and key."""

import pytest
import yaml

from lexibench.errors import SuiteError
from lexibench.suite import load_suite_file, parse_suite

from .helpers import lexibench

GOOD = {
    "name": "s", "tasks": [
        {"name": "a", "sim_task": "Reach-v0", "split": "seen", "instruction": "reach"},
    ],
}


def _with(**changes):
    import copy

    data = copy.deepcopy(GOOD)
    for k, v in changes.items():
        if k.startswith("task_"):
            data["tasks"][0][k[5:]] = v
        else:
            data[k] = v
    return data


def test_defaults_follow_the_paper():
    s = parse_suite(GOOD, "f.yaml")
    assert s.seeds == (0, 1, 2) and s.episodes == 25 and s.tasks[0].max_keyframes == 25


@pytest.mark.parametrize("data, key, what", [
    (_with(colour="red"), "colour", "unknown key"),
    (_with(task_spleet="seen"), "tasks[0].spleet", "unknown key"),
    (_with(episodes="many"), "episodes", "must be an integer"),
    (_with(episodes=True), "episodes", "must be an integer"),
    (_with(episodes=0), "episodes", "at least 1"),
    (_with(seeds=[0, 0]), "seeds", "duplicates"),
    (_with(seeds=[-1]), "seeds[0]", "non-negative"),
    (_with(task_split="train"), "tasks[0].split", "one of seen, unseen, extra"),
    (_with(task_max_keyframes=0), "tasks[0].max_keyframes", "at least 1"),
    (_with(tasks=[]), "tasks", "at least one task"),
    (_with(tasks=GOOD["tasks"] * 2), "tasks[1].name", "duplicate task"),
    ({"tasks": GOOD["tasks"]}, "name", "missing required key"),
    (_with(task_variations=[""]), "tasks[0].variations[0]", "non-empty"),
    (None, "(top level)", "empty"),
    ([1, 2], "(top level)", "mapping"),
])
def test_malformed_suites_name_the_key(data, key, what):
    with pytest.raises(SuiteError) as e:
        parse_suite(data, "bad.yaml")
    msg = str(e.value)
    assert msg.startswith(f"bad.yaml: {key}: ") and what in msg
    assert "\n" not in msg


def test_validate_command_exits_2_with_one_line(tmp_path, td_env):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_with(task_split="train")))
    r = lexibench("validate", str(bad), env=td_env)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "tasks[0].split" in r.stderr and str(bad) in r.stderr
    assert "Traceback" not in r.stderr


def test_validate_checks_task_ids_with_the_simulator(tmp_path, td_env):
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text(yaml.safe_dump(_with(simulator="testdouble", task_sim_task="Nope-v9")))
    r = lexibench("validate", str(unknown), env=td_env)
    assert r.returncode == 2 and "tasks[0].sim_task" in r.stderr and "Nope-v9" in r.stderr
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(_with(simulator="testdouble")))
    r = lexibench("validate", str(good), env=td_env)
    assert r.returncode == 0, r.stderr


def test_invalid_yaml_is_one_line(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(SuiteError) as e:
        load_suite_file(p)
    assert str(e.value).startswith(f"{p}: invalid YAML in the suite: line 2, column 1:") and "\n" not in str(e.value)


def test_shipped_suites_are_valid():
    from lexibench.suite import find_suites

    for name, path in find_suites().items():
        load_suite_file(path)
