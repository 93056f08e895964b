"""Credentials given as options never reach a manifest, a record, an export or a report."""

from __future__ import annotations

import pytest

from lexibench.redact import REDACTED, is_secret_name, redact

from .helpers import lexibench, write_suite

PLANTED = "sk-PLANTED-4f1c9a"


@pytest.mark.parametrize("name", ["api_key", "apiKey", "OPENAI_API_KEY", "token", "auth_token", "client-secret",
                                  "password", "db.passwd", "credentials", "key"])
def test_secret_names(name):
    assert is_secret_name(name)


@pytest.mark.parametrize("name", ["max_keyframes", "keyframe_index", "monkey", "tokenizer_name", "model", "base_url",
                                  "passes", 3])
def test_ordinary_names(name):
    assert not is_secret_name(name)


def test_redact_is_deep_and_leaves_the_rest():
    value = {"planner_options": {"api_key": PLANTED, "model": "m"}, "arms": [{"token": PLANTED, "x": [1, 2]}],
             "password": None}
    out = redact(value)
    assert out == {"planner_options": {"api_key": REDACTED, "model": "m"}, "arms": [{"token": REDACTED, "x": [1, 2]}],
                   "password": None}
    assert value["planner_options"]["api_key"] == PLANTED  # a copy


def test_secret_values_and_url_credentials_are_scrubbed(monkeypatch):
    from lexibench import redact as mod

    monkeypatch.setattr(mod, "_SECRETS", set())
    monkeypatch.setattr(mod, "_ENV_SECRETS", None)
    monkeypatch.setattr(mod, "_ordered", [])
    monkeypatch.setenv("LEXIBENCH_LLM_API_KEY", "sk-ENV-77777")
    monkeypatch.setenv("PWD", "some/working/dir")  # a path, not a credential
    mod.remember_secrets([{"planner_options": {"api_key": PLANTED, "base_url": "http://h"}}])
    text = f"echo {PLANTED} and sk-ENV-77777 via http://user:sk-URL-4444@127.0.0.1:8765/v1"
    out = mod.scrub(text)
    assert PLANTED not in out and "sk-ENV-77777" not in out and "sk-URL-4444" not in out
    assert out == "echo *** and *** via http://***@127.0.0.1:8765/v1"
    assert mod.scrub("some/working/dir/run") == "some/working/dir/run"
    record = {"key": "pick_cube/0/1", "steps": [{"info": {"reason": text}}]}
    assert mod.scrub_values(record)["key"] == "pick_cube/0/1"  # an episode key is not a credential
    assert redact({"base_url": "https://u:p4ssw0rd@x/v1"}) == {"base_url": "https://***@x/v1"}


def test_a_mistyped_secret_is_not_printed(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=1, seeds=(0,))
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "api_key=31415926535",
                  "--out", str(tmp_path / "run"), env=td_env)
    assert r.returncode == 2 and "31415926535" not in r.stderr and "api_key must be" in r.stderr


def test_a_planted_key_reaches_no_file_of_a_run_or_its_report(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=1, seeds=(0,))
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", f"api_key={PLANTED}",
                  "--out", str(out), env=td_env)
    assert r.returncode == 0, r.stderr
    assert PLANTED not in r.stdout + r.stderr
    report = tmp_path / "report.html"
    exports = []
    for cmd in (["report", str(out), "-o", str(report)],
                *(["export", str(out), "--format", f] for f in ("markdown", "latex", "csv", "json"))):
        r = lexibench(*cmd, env=td_env)
        assert r.returncode == 0, r.stderr
        exports.append(r.stdout + r.stderr)
    files = [p for p in out.rglob("*") if p.is_file()] + [report]
    assert len(files) >= 3
    for p in files:
        assert PLANTED.encode() not in p.read_bytes(), p
    assert all(PLANTED not in text for text in exports)
    # and the redacted option is still visible as set
    assert f'"api_key": "{REDACTED}"' in (out / "manifest.json").read_text()
