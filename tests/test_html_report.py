"""The static HTML report: its tables hold the runs' numbers, it sorts, it links videos, it opens in Chromium."""

from __future__ import annotations

import base64
import html.parser
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lexibench.hookspecs import hookimpl
from lexibench.html_report import column_key
from lexibench.interfaces import KeyframeAction, Policy
from lexibench.report import build_tables, paired_comparison
from lexibench.store import read_records
from lexibench.video import RecordingRequest

from .helpers import lexibench, write_suite
from .test_video import LEXICON_INFO, _FrameSimPlugin, _run, smoke_recorded_run

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (scripts/install-system.sh)")


class _Tables(html.parser.HTMLParser):
    """Every table of a page by id: header texts and keys, and rows of (text, data-sort) cells.

    A table nested in a cell (a decision log) is a table of its own; its text is not its cell's.
    """

    def __init__(self):
        super().__init__()
        self.tables: dict[str, dict] = {}
        self.stack: list[dict] = []
        self.videos: list[dict] = []
        self.imgs: list[dict] = []
        self.captions: list[str] = []
        self._fig = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "video":
            self.videos.append(a)
        elif tag == "img":
            self.imgs.append(a)
        elif tag == "figcaption":
            self._fig = ""
        if tag == "table":
            t = {"id": a.get("id"), "keys": [], "head": [], "rows": [], "section": None, "attrs": a, "cell": None}
            self.stack.append(t)
            if t["id"]:
                self.tables[t["id"]] = t
            return
        if not self.stack:
            return
        t = self.stack[-1]
        if tag in ("thead", "tbody", "tfoot"):
            t["section"] = tag
        elif tag == "tr" and t["section"] in ("tbody", "tfoot"):
            t["rows"].append({"section": t["section"], "cells": [], "class": a.get("class", "")})
        elif tag == "th" and t["section"] == "thead":
            t["keys"].append(a.get("data-key"))
            t["cell"] = ["", None]
        elif tag == "td" and t["rows"]:
            t["cell"] = ["", a.get("data-sort")]

    def handle_endtag(self, tag):
        if tag == "figcaption" and self._fig is not None:
            self.captions.append(self._fig.strip())
            self._fig = None
        if not self.stack:
            return
        t = self.stack[-1]
        if tag == "table":
            self.stack.pop()
        elif tag == "th" and t["cell"] is not None:
            t["head"].append(t["cell"][0].strip())
            t["cell"] = None
        elif tag == "td" and t["cell"] is not None:
            t["rows"][-1]["cells"].append((t["cell"][0].strip(), t["cell"][1]))
            t["cell"] = None

    def handle_data(self, data):
        if self._fig is not None:
            self._fig += data
        if self.stack and self.stack[-1]["cell"] is not None:
            self.stack[-1]["cell"][0] += data


def parse(text: str) -> _Tables:
    p = _Tables()
    p.feed(text)
    return p


def texts(table: dict, section: str = "tbody") -> list[list[str]]:
    return [[c[0] for c in r["cells"]] for r in table["rows"] if r["section"] == section]


def _evaluate(tmp_path, out, arms, episodes=4, seeds=(0, 1, 2)):
    """A test-double run, in process (a subprocess costs seconds of imports on a loaded machine)."""
    from lexibench.evaluate import evaluate
    from lexibench.protocol import RunConfig
    from lexibench.suite import load_suite_file

    suite = load_suite_file(write_suite(tmp_path, episodes=episodes, seeds=seeds))
    evaluate(RunConfig(suite, tuple(seeds), episodes, arms, "testdouble"), out, show_progress=False)
    return out


@pytest.fixture
def ablation_run(td_env, tmp_path):
    from lexibench.protocol import ArmConfig

    return _evaluate(tmp_path, tmp_path / "abl", [ArmConfig("precise", "oracle", {"noise": 0.002}),
                                                   ArmConfig("sloppy", "oracle", {"noise": 0.015})])


def _report(tmp_path, runs, baseline=None, name="report.html"):
    from lexibench.html_report import write_report

    out = tmp_path / "pages" / name
    out.parent.mkdir(parents=True, exist_ok=True)
    write_report([str(r) for r in runs], out, baseline)
    return out


def test_tables_hold_the_numbers_of_lexibench_report(ablation_run, tmp_path, td_env):
    page = _report(tmp_path, [ablation_run], "precise")
    text = page.read_text()
    doc = parse(text)
    tables = build_tables([str(ablation_run)], "precise")
    header, rows = tables.main_rows()
    main = doc.tables["main-table"]
    assert main["head"] == header
    assert texts(main) == [[r[0].strip()] + r[1:] for r in rows]
    assert any(r[0].startswith("  gain vs precise") for r in rows)
    # per-task tables: the same cells as `lexibench table`, plus per-task paired statistics
    df = tables.results.records
    for split in tables.splits():
        h, r = tables.per_task_rows(split)
        t = doc.tables[f"per-task-{split}"]
        assert t["head"][:len(h)] == h and t["head"][len(h):] == ["sloppy vs precise: gain", "sloppy vs precise: p"]
        body = texts(t)
        assert [b[:len(h)] for b in body] == r[:-1] and texts(t, "tfoot")[0][:len(h)] == r[-1]
        for row in body:
            pc = paired_comparison(df[df.task == row[0]], "precise", "sloppy")
            pc = pc[pc.group == split].iloc[0]
            assert row[len(h):] == [f"{pc.gain:+.2f}", f"{pc.mcnemar_p:.3g}"]
    comp = texts(doc.tables["comparisons-table"])
    assert len(comp) == len(tables.comparisons)
    for row, c in zip(comp, tables.comparisons.itertuples()):
        assert row[3] == f"{c.gain:+.2f}" and row[8] == f"{c.mcnemar_p:.3g}" and row[5] == str(c.n_pairs)
    # the ablation table: every arm against the first, with the same paired statistics
    abl = texts(doc.tables["ablation-abl"])
    assert [r[0] for r in abl] == ["precise", "sloppy"]
    overall = tables.comparisons[tables.comparisons.group == "overall"].iloc[0]
    assert abl[1][-2].startswith(f"{overall.gain:+.2f} [") and abl[1][-1] == f"{overall.mcnemar_p:.3g}"
    # provenance and every episode
    man = tables.results.manifests["abl"]
    assert man["config_digest"] in text and man["environment"]["git"] in text
    recs = read_records(ablation_run / "episodes.jsonl")
    for task in ("reach", "grasp"):
        eps = texts(doc.tables[f"episodes-{task}"])
        mine = [r for r in recs if r["task"] == task]
        assert len(eps) == len(mine)
        assert sorted(e[4] for e in eps) == sorted("success" if r["success"] else "failure" for r in mine)
    # self-contained: nothing is fetched from a network
    assert "http://" not in text.replace("http://www.w3.org", "") and "https://" not in text


def test_no_comparison_without_a_pair_and_no_ablation_for_one_arm(td_env, tmp_path):
    from lexibench.protocol import ArmConfig

    run = _evaluate(tmp_path, tmp_path / "one", [ArmConfig("oracle", "oracle")], episodes=2, seeds=(0,))
    doc = parse(_report(tmp_path, [run]).read_text())
    assert "main-table" in doc.tables and "comparisons-table" not in doc.tables
    assert not any(k.startswith("ablation-") for k in doc.tables)


def test_plots_in_the_run_and_its_plots_dir_are_embedded_with_their_names(ablation_run, tmp_path, td_env):
    from PIL import Image

    (ablation_run / "plots").mkdir()
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(ablation_run / "codebook_tsne.png")
    Image.fromarray(np.full((8, 8, 3), 255, np.uint8)).save(ablation_run / "plots" / "monitor_quality.png")
    doc = parse(_report(tmp_path, [ablation_run]).read_text())
    assert doc.captions == ["codebook_tsne.png", "plots/monitor_quality.png"]
    srcs = [i["src"] for i in doc.imgs]
    assert all(s.startswith("data:image/png;base64,") for s in srcs)
    assert base64.b64decode(srcs[1].split(",", 1)[1]) == (ablation_run / "plots" / "monitor_quality.png").read_bytes()


class _LexicalPlugin:
    """A backbone whose keyframes carry LexiconVLA's subtask and monitor info."""

    @hookimpl
    def register_backbones(self, register):
        class Lexical(Policy):
            def reset(self, context):
                self.k = 0

            def act(self, obs):
                info = LEXICON_INFO[min(self.k, len(LEXICON_INFO) - 1)]
                self.k += 1
                return KeyframeAction(obs.point_cloud[0, :3] + 0.05, [1, 0, 0, 0], True, info=info)

        register("lexical", Lexical)


def test_episodes_link_their_videos_relative_to_the_page_and_show_the_decision_log(td_env, tmp_path):
    from lexibench.plugins import Registry, load_plugin_manager

    reg = Registry(*load_plugin_manager(extra_plugins=[("framesim", _FrameSimPlugin()), ("lex", _LexicalPlugin())]))
    run, recs = _run(tmp_path / "r", reg, RecordingRequest(first=1), backbone="lexical")
    page = tmp_path / "elsewhere" / "deeper" / "report.html"
    page.parent.mkdir(parents=True)
    r = lexibench("report", str(run), "-o", str(page), env=td_env)
    assert r.returncode == 0, r.stderr
    text = page.read_text()
    doc = parse(text)
    assert len(doc.videos) == 2
    for v in doc.videos:
        assert not os.path.isabs(v["src"]) and (page.parent / v["src"]).resolve().is_file()
    assert "move it to the green sphere" in text and "RETRY" in text and "the cube slipped" in text
    eps = texts(doc.tables["episodes-reach"])
    assert [e[5] for e in eps] == ["timeout", "timeout"] and [e[9] for e in eps] == ["decision log"] * 2
    assert text.count('<table class="log">') == len(recs)


def test_report_errors_are_one_line(td_env, tmp_path):
    r = lexibench("report", str(tmp_path / "nope"), "-o", str(tmp_path / "r.html"), env=td_env)
    assert r.returncode != 0 and "not a lexibench run directory" in r.stderr and "Traceback" not in r.stderr
    from lexibench.protocol import ArmConfig

    run = _evaluate(tmp_path, tmp_path / "one", [ArmConfig("oracle", "oracle")], episodes=1, seeds=(0,))
    r = lexibench("report", str(run), "-o", str(tmp_path / "missing" / "r.html"), env=td_env)
    assert r.returncode != 0 and "does not exist" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "missing").exists()


# ----------------------------------------------------------------------------- headless Chromium

def _chromium(tmp_path: Path, url: str, *args: str) -> subprocess.CompletedProcess:
    """Headless Chromium with no network: an unreachable proxy catches any request."""
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={tmp_path}",
                           "--proxy-server=127.0.0.1:9", "--no-first-run", "--virtual-time-budget=5000",
                           "--hide-scrollbars", *args, url], capture_output=True, text=True, timeout=180)


def dump_dom(tmp_path: Path, page: Path, fragment: str = "") -> _Tables:
    r = _chromium(tmp_path / "chrome", page.resolve().as_uri() + fragment, "--dump-dom")
    assert r.returncode == 0 and "<table" in r.stdout, r.stderr[-2000:]
    return parse(r.stdout)


@needs_chromium
def test_chromium_sorts_by_a_clicked_column(ablation_run, tmp_path, td_env):
    page = _report(tmp_path, [ablation_run], "precise")
    plain = dump_dom(tmp_path, page)
    assert [r[0] for r in texts(plain.tables["main-table"])] == ["precise", "sloppy", "gain vs precise"]
    # the fragment clicks the header: a second click reverses; a method keeps its gain rows
    desc = dump_dom(tmp_path, page, "#sort=main-table:method:desc")
    assert [r[0] for r in texts(desc.tables["main-table"])] == ["sloppy", "gain vs precise", "precise"]
    assert desc.tables["main-table"]["attrs"]["data-sorted"] == "method:desc"
    # numeric columns sort numerically, on every table that has the column
    by_seed = dump_dom(tmp_path, page, "#sort=env-seed")
    for task in ("reach", "grasp"):
        t = by_seed.tables[f"episodes-{task}"]
        seeds = [int(r[3]) for r in texts(t)]
        assert seeds == sorted(seeds) and t["attrs"]["data-sorted"] == "env-seed:asc"
        assert seeds != [int(r[3]) for r in texts(plain.tables[f"episodes-{task}"])], "the order must change"
    # the Avg. row stays at the bottom of a per-task table
    t = dump_dom(tmp_path, page, "#sort=per-task-seen:task:desc").tables["per-task-seen"]
    assert texts(t, "tfoot")[0][0] == "Avg."


@pytest.mark.slow
@needs_chromium
def test_report_of_a_recorded_smoke_run_opens_in_chromium(tmp_path_factory, tmp_path):
    """The issue's check: a real run (smoke suite, expert, --record-video 1) in headless Chromium."""
    pytest.importorskip("mani_skill")
    run = smoke_recorded_run(tmp_path_factory)
    page = tmp_path / "report.html"
    r = lexibench("report", str(run), "-o", str(page))
    assert r.returncode == 0, r.stderr
    doc = dump_dom(tmp_path, page, "#sort=episode:desc")
    tables = build_tables([str(run)])
    header, rows = tables.main_rows()
    assert doc.tables["main-table"]["head"] == header and texts(doc.tables["main-table"]) == rows
    for split in tables.splits():
        h, r = tables.per_task_rows(split)
        assert texts(doc.tables[f"per-task-{split}"]) == r[:-1]
    # the episodes tables, sorted by episode index (descending) from the fragment
    for task in ("pick_cube", "stack_cube", "push_cube"):
        t = doc.tables[f"episodes-{column_key(task)}"]
        assert [r[2] for r in texts(t)] == ["1", "0"] and t["attrs"]["data-sorted"] == "episode:desc"
    # three videos, each an existing file that Chromium decoded (its metadata loaded)
    assert len(doc.videos) == 3
    for v in doc.videos:
        assert (page.parent / v["src"]).is_file()
        assert v.get("data-ready") == "384x374", v
    shot = tmp_path / "shot.png"
    r = _chromium(tmp_path / "chrome2", page.resolve().as_uri(), f"--screenshot={shot}", "--window-size=1280,900")
    assert r.returncode == 0 and shot.stat().st_size > 10_000
