"""Statistics against hand-computed values (the paper's protocol)."""

import math

import numpy as np
import pandas as pd
import pytest

from lexibench.report import group_summary, paired_comparison, per_task, seed_rates


def _records(method, task, split, successes_per_seed):
    """successes_per_seed: {seed: [bool, ...]}"""
    rows = []
    for seed, outcomes in successes_per_seed.items():
        for ep, ok in enumerate(outcomes):
            rows.append({"method": method, "task": task, "split": split, "seed": seed, "episode": ep,
                         "env_seed": hash((task, seed, ep)) % 1000, "success": ok, "reason": None})
    return rows


def _n_of_25(k):
    return [True] * k + [False] * (25 - k)


def test_seed_rates_0_0_4_percent_give_1p3_pm_2p3():
    # 0, 0 and 1 success out of 25: 0 %, 0 %, 4 %
    df = pd.DataFrame(_records("m", "t", "unseen", {0: _n_of_25(0), 1: _n_of_25(0), 2: _n_of_25(1)}))
    pt = per_task(df).iloc[0]
    assert pt["mean"] == pytest.approx(4 / 3)
    assert pt["std"] == pytest.approx(math.sqrt(((4 / 3) ** 2 * 2 + (8 / 3) ** 2) / 2))
    assert f"{pt['mean']:.1f} ± {pt['std']:.1f}" == "1.3 ± 2.3"
    assert pt["n_seeds"] == 3 and pt["n_episodes"] == 75


def test_groups_weight_tasks_equally_and_std_is_across_seed_level_averages():
    rows = []
    # task a: 100, 100, 100 ; task b: 0, 4, 8 (different episode counts must not reweight tasks)
    rows += _records("m", "a", "seen", {0: [True] * 5, 1: [True] * 5, 2: [True] * 5})
    rows += _records("m", "b", "seen", {0: _n_of_25(0), 1: _n_of_25(1), 2: _n_of_25(2)})
    rows += _records("m", "c", "unseen", {0: _n_of_25(5), 1: _n_of_25(10), 2: _n_of_25(15)})
    df = pd.DataFrame(rows)
    g = group_summary(df).set_index("group")
    # seen: per-task means 100 and 4 -> 52 (not the episode-weighted 16.7)
    assert g.loc["seen", "mean"] == pytest.approx(52.0)
    # seed-level seen averages: (100+0)/2, (100+4)/2, (100+8)/2 = 50, 52, 54 -> std 2
    assert g.loc["seen", "std"] == pytest.approx(2.0)
    assert g.loc["unseen", "mean"] == pytest.approx(40.0)
    assert g.loc["unseen", "std"] == pytest.approx(20.0)
    # overall: mean of the three per-task means (100, 4, 40); seed averages (120/3, 124+...)
    assert g.loc["overall", "mean"] == pytest.approx((100 + 4 + 40) / 3)
    seed_avgs = [(100 + 0 + 20) / 3, (100 + 4 + 40) / 3, (100 + 8 + 60) / 3]
    assert g.loc["overall", "std"] == pytest.approx(np.std(seed_avgs, ddof=1))
    assert g.loc["overall", "n_tasks"] == 3


def test_single_seed_has_undefined_std():
    df = pd.DataFrame(_records("m", "t", "seen", {0: [True, False]}))
    assert math.isnan(per_task(df).iloc[0]["std"])
    assert seed_rates(df).iloc[0]["rate"] == 50.0


def test_paired_comparison_mcnemar_and_bootstrap():
    base = _records("base", "t", "unseen", {0: [False] * 10 + [True] * 10})
    # other: fixes 8 of the base's failures, breaks 1 of its successes
    other_outcomes = [True] * 8 + [False] * 2 + [False] + [True] * 9
    other = _records("other", "t", "unseen", {0: other_outcomes})
    df = pd.DataFrame(base + other)
    c = paired_comparison(df, "base", "other").set_index("group")
    row = c.loc["unseen"]
    assert row["gain"] == pytest.approx(35.0)  # 85 % - 50 %
    assert (row["b"], row["c"], row["n_pairs"]) == (8, 1, 20)
    # exact McNemar: two-sided binomial test of 1 of 9 discordant pairs
    from scipy.stats import binom
    assert row["mcnemar_p"] == pytest.approx(min(1.0, 2 * binom.cdf(1, 9, 0.5)))
    assert row["ci_low"] < 35.0 < row["ci_high"]
    assert row["ci_low"] > 0  # a clear gain: the interval excludes zero


def test_paired_comparison_ignores_episodes_with_different_env_seeds():
    base = _records("base", "t", "seen", {0: [True, False]})
    other = _records("other", "t", "seen", {0: [True, True]})
    other[1]["env_seed"] += 1
    c = paired_comparison(pd.DataFrame(base + other), "base", "other")
    assert c.set_index("group").loc["seen", "n_pairs"] == 1
