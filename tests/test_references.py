"""Consistency checks for the published LexiconVLA reference tables.

The YAML files in lexibench/suites/references/ are hand transcriptions of the paper's
result tables (published RLBench numbers, not lexibench output). These tests
check their schema and cross-check the tables against each other, which
catches most transcription errors.  No exceptions were needed: every
cross-check below holds for the numbers as printed in the paper.
"""

from pathlib import Path

import pytest
import yaml

REF_DIR = Path(__file__).resolve().parents[1] / "lexibench" / "suites" / "references"
REF_FILES = sorted(REF_DIR.glob("*.yaml"))

KINDS = {"main", "ablation", "per_task", "diagnostic"}
BACKBONES = {"peract", "rvt", "rvt2", "bridgevla", "bridgevla_pp", None}
GROUPS = {"unseen", "seen", "overall"}
ARMS = {"full", "no_planner", "no_codebooks", "no_global_codebook",
        "no_detail_codebook", "no_v3a"}
TOP_KEYS = {"name", "title", "source", "kind", "unit", "notes", "methods"}
METHOD_KEYS = {"method", "backbone", "lexicon", "note"}

SEEN_TASKS = {
    "close_jar", "light_bulb_in", "open_drawer", "place_cups",
    "place_shape_in_shape_sorter", "push_buttons", "put_groceries_in_cupboard",
    "reach_and_drag", "slide_block_to_color_target", "stack_blocks",
    "place_wine_at_rack_location", "sweep_to_dustpan_of_size",
    "insert_onto_square_peg", "meat_off_grill", "put_item_in_drawer",
    "put_money_in_safe", "stack_cups", "turn_tap",
}
UNSEEN_TASKS = {
    "close_drawer", "open_jar", "pick_up_cup", "phone_on_base",
    "basketball_in_hoop", "put_knife_on_chopping_board", "lamp_on",
    "press_switch",
}
N_TASKS = {"unseen": len(UNSEEN_TASKS), "seen": len(SEEN_TASKS)}

# "Reproduces ... up to rounding": per-task tables print one decimal,
# the main table two.
ROUNDING_TOL = 0.15


def load(path):
    with open(path) as fh:
        return yaml.safe_load(fh)


def tables():
    return {p.stem: load(p) for p in REF_FILES}


def by_kind(kind):
    return [t for t in tables().values() if t["kind"] == kind]


def main_table():
    (main,) = by_kind("main")
    return {m["method"]: m for m in main["methods"]}


def is_pct(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and 0 <= x <= 100


def check_pair(pair, std_required=True):
    assert isinstance(pair, list) and len(pair) == 2, pair
    mean, std = pair
    assert is_pct(mean), pair
    if std_required:
        assert is_pct(std), pair
    else:
        assert std is None or is_pct(std), pair


# --------------------------------------------------------------------------
# schema
# --------------------------------------------------------------------------

def test_expected_files_present():
    kinds = sorted(t["kind"] for t in tables().values())
    assert kinds == sorted(["main", "ablation", "per_task", "per_task", "diagnostic"])
    assert sorted(t["split"] for t in by_kind("per_task")) == ["seen", "unseen"]


@pytest.mark.parametrize("path", REF_FILES, ids=lambda p: p.name)
def test_schema(path):
    t = load(path)
    assert TOP_KEYS <= set(t), TOP_KEYS - set(t)
    assert t["name"] == path.stem
    assert t["kind"] in KINDS
    assert t["unit"] == "percent"
    assert "not produced by lexibench" in t["source"]
    for key in ("title", "source", "notes"):
        assert isinstance(t[key], str) and t[key]
    assert t["methods"], "no methods"

    names = [m["method"] for m in t["methods"]]
    assert len(names) == len(set(names)), "duplicate method rows"

    for m in t["methods"]:
        assert METHOD_KEYS <= set(m), (m.get("method"), METHOD_KEYS - set(m))
        assert isinstance(m["method"], str) and m["method"]
        assert "\\" not in m["method"] and "$" not in m["method"], "LaTeX left in name"
        assert m["backbone"] in BACKBONES, m["backbone"]
        assert isinstance(m["lexicon"], bool)
        assert m["lexicon"] == m["method"].startswith("LexiconVLA")
        assert isinstance(m["note"], str)

        if t["kind"] in ("main", "ablation"):
            assert set(m["groups"]) == GROUPS
            for pair in m["groups"].values():
                check_pair(pair, std_required=t["kind"] == "main")
            if t["kind"] == "ablation":
                assert m["arm"] in ARMS
                assert all(p[1] is None for p in m["groups"].values())
        elif t["kind"] == "per_task":
            check_pair(m["avg"])
            assert list(m["tasks"]) == t["tasks"], "task order differs from header"
            for pair in m["tasks"].values():
                check_pair(pair)
        else:  # diagnostic
            assert list(m["tasks"]) == t["tasks"]
            for cell in m["tasks"].values():
                assert set(cell) == {"full", "atomic"}
                assert is_pct(cell["full"]) and is_pct(cell["atomic"])

    if t["kind"] == "ablation":
        assert sorted(m["arm"] for m in t["methods"]) == sorted(ARMS)
    if t["kind"] == "per_task":
        assert t["split"] in N_TASKS
    if t["kind"] == "diagnostic":
        assert set(t["tasks"]) <= SEEN_TASKS | UNSEEN_TASKS


# --------------------------------------------------------------------------
# cross-checks
# --------------------------------------------------------------------------

def test_per_task_cover_split_tasks():
    for t in by_kind("per_task"):
        expected = UNSEEN_TASKS if t["split"] == "unseen" else SEEN_TASKS
        assert len(t["tasks"]) == len(expected)
        assert set(t["tasks"]) == expected, set(t["tasks"]) ^ expected


def test_per_task_methods_match_main_table():
    main = main_table()
    for t in by_kind("per_task"):
        assert [m["method"] for m in t["methods"]] == list(main)
        for m in t["methods"]:
            assert (m["backbone"], m["lexicon"]) == (
                main[m["method"]]["backbone"], main[m["method"]]["lexicon"])


def test_avg_is_mean_of_per_task_means():
    for t in by_kind("per_task"):
        for m in t["methods"]:
            means = [v[0] for v in m["tasks"].values()]
            mean = sum(means) / len(means)
            assert abs(mean - m["avg"][0]) <= ROUNDING_TOL, (
                t["name"], m["method"], mean, m["avg"][0])


def test_avg_matches_main_table():
    main = main_table()
    for t in by_kind("per_task"):
        for m in t["methods"]:
            ref = main[m["method"]]["groups"][t["split"]]
            assert abs(m["avg"][0] - ref[0]) <= ROUNDING_TOL, (
                t["name"], m["method"], m["avg"][0], ref[0])
            # std is printed with one decimal vs. two in the main table
            assert abs(m["avg"][1] - ref[1]) <= 0.051, (
                t["name"], m["method"], m["avg"][1], ref[1])


def test_per_task_means_are_episode_multiples():
    # 3 seeds x 25 episodes = 75 episodes per task: means are k * 100/75.
    for t in by_kind("per_task"):
        for m in t["methods"]:
            for task, (mean, _) in m["tasks"].items():
                k = round(mean * 75 / 100)
                assert abs(mean - k * 100 / 75) <= 0.051, (t["name"], m["method"], task, mean)


def test_overall_is_task_weighted_mean():
    # Overall (26 tasks) = (8 * Unseen + 18 * Seen) / 26, up to rounding.
    for t in by_kind("main") + by_kind("ablation"):
        for m in t["methods"]:
            g = {k: v[0] for k, v in m["groups"].items()}
            overall = (8 * g["unseen"] + 18 * g["seen"]) / 26
            assert abs(overall - g["overall"]) <= 0.01, (t["name"], m["method"], overall)


def test_ablation_full_arm_matches_main_table():
    (abl,) = by_kind("ablation")
    (full,) = [m for m in abl["methods"] if m["arm"] == "full"]
    ref = main_table()["LexiconVLA (BridgeVLA)"]["groups"]
    for g in GROUPS:
        assert full["groups"][g][0] == ref[g][0]
    # Text: every ablation lowers unseen-task and overall success.
    for m in abl["methods"]:
        if m["arm"] != "full":
            for g in ("unseen", "overall"):
                assert m["groups"][g][0] < full["groups"][g][0], (m["arm"], g)


def test_diagnostic_matches_intro_ranges():
    # Intro: across the five baseline policies, task-averaged success is
    # 65.7--95.7% on full tasks and 28.5--38.9% on isolated atomic actions.
    (diag,) = by_kind("diagnostic")
    base = [m for m in diag["methods"] if not m["lexicon"]]
    assert len(base) == 5
    full = [sum(c["full"] for c in m["tasks"].values()) / len(m["tasks"]) for m in base]
    atomic = [sum(c["atomic"] for c in m["tasks"].values()) / len(m["tasks"]) for m in base]
    assert (round(min(full), 1), round(max(full), 1)) == (65.7, 95.7)
    assert (round(min(atomic), 1), round(max(atomic), 1)) == (28.5, 38.9)
    # ten demonstrations per task: full-task SR is a multiple of 10
    for m in diag["methods"]:
        for cell in m["tasks"].values():
            assert cell["full"] % 10 == 0
