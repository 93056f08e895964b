"""``lexibench analyze codes``: entropy of the retrieved codes given the subtask text, codes per
atomic action, and coverage of unseen-task retrievals by a reference set."""

import math

import numpy as np
import pytest

from lexibench.errors import LexibenchError
from lexibench_plugins.lexicon.code_measures import (conditional_entropy, entropy, measure_runs, render,
                                                     retrievals)

from ..helpers import lexibench, write_suite


def _record(split, steps, arm="LexiconVLA (x)"):
    return {"arm": arm, "split": split, "steps": [
        {"info": {"subtask": {"instruction": text, "action": label},
                  "codes": {"global_index": g, "detail_indices": list(d), "retrieved": retrieved}}}
        for text, label, g, d, retrieved in steps]}


def test_entropies_are_those_of_the_empirical_distributions():
    assert entropy([1, 1, 2, 2]) == 1.0 and entropy([5, 5, 5]) == 0.0
    assert math.isclose(entropy([3, 3, 3, 3, 1, 2, 1, 2]), 1.5)
    # text a: always code 3 (0 bits); text b: codes 1 and 2 equally (1 bit); each half of the data
    assert math.isclose(conditional_entropy([3, 3, 1, 2], ["a", "a", "b", "b"]), 0.5)


def test_measures_count_retrievals_only_and_cover_unseen_by_seen():
    seen = _record("seen", [
        ("grasp the cup", "grasp", 3, (10, 11), True),
        ("grasp the cup", "grasp", 3, (10, 11), False),  # held, not retrieved again: not counted
        ("grasp the cup", "grasp", 3, (10, 12), True),
        ("lift the cup", "lift", 1, (13, 11), True),
        ("lift the cup", "lift", 2, (13, 11), True)])
    unseen = _record("unseen", [
        ("grasp the lid", "grasp", 3, (10, 11), True),
        ("turn the lid", "rotate", 9, (10, 99), True)])
    assert len(retrievals([seen, unseen])) == 6
    by = {m.split: m for m in measure_runs([seen, unseen])}
    s, u = by["seen"], by["unseen"]
    assert (s.retrievals, s.texts) == (4, 2)
    assert math.isclose(s.h_global, 1.5) and math.isclose(s.h_global_given_text, 0.5)
    # slot 0: {10, 10, 13, 13} -> 1 bit, 0 given text; slot 1: {11, 12, 11, 11} -> 0.811, 0.5 given text
    assert math.isclose(s.h_detail, (1.0 + entropy([11, 12, 11, 11])) / 2)
    assert math.isclose(s.h_detail_given_text, (0.0 + 0.5) / 2)
    assert s.global_per_label == {"grasp": 1, "lift": 2} and s.detail_per_label == {"grasp": 3, "lift": 2}
    assert s.global_coverage is None and u.reference == "seen-task retrievals"
    assert u.global_coverage == 0.5 and u.detail_coverage == 0.5
    text = render([s, u])
    assert "H(G|text)" in text and "50.0%" in text and "rotate 1/2" in text


def test_coverage_against_the_training_cache(tmp_path):
    cache = tmp_path / "retrieved-x.npz"
    np.savez(cache, global_index=np.array([[3, 3], [4, 4]]), detail_index=np.array([[[10, 11]], [[12, 13]]]))
    unseen = _record("unseen", [("grasp the lid", "grasp", 3, (10, 11), True),
                                ("grasp the lid", "grasp", 4, (10, 14), True),
                                ("turn the lid", "rotate", 9, (12, 13), True)])
    (m,) = measure_runs([unseen], training_codes=cache)
    assert m.reference == "training codes"
    assert math.isclose(m.global_coverage, 2 / 3) and math.isclose(m.detail_coverage, 2 / 3)
    (tmp_path / "bad.npz").write_bytes(b"not an npz")
    with pytest.raises(LexibenchError, match="not a retrieval cache"):
        measure_runs([unseen], training_codes=tmp_path / "bad.npz")


def test_runs_without_retrievals_are_one_line(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=1, seeds=(0,))
    out = tmp_path / "run"
    assert lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(out), "--quiet",
                     env=td_env).returncode == 0
    env = {**td_env, "LEXIBENCH_PLUGINS": "testdouble,lexicon"}
    r = lexibench("analyze", "codes", str(out), env=env)
    assert r.returncode != 0 and "log no code retrievals" in r.stderr and "Traceback" not in r.stderr
