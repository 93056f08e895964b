"""The OpenAI-compatible planner against a loopback chat-completions server (canned, malformed, slow)."""

from __future__ import annotations

import json
import logging
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest
import yaml

from lexibench.errors import LexibenchError
from lexibench.interfaces import Decision, EpisodeContext, Observation, Subtask, TaskSpec
from lexibench_plugins.lexicon.scheduler import Scheduler, SchedulerConfig
from lexibench_plugins.planners.openai_planner import OpenAIPlanner
from tests.helpers import lexibench, write_suite

KEY = "sk-test-SECRET-4b1d9e7a"


class FakeEndpoint:
    """A chat-completions server on 127.0.0.1: replies come from a script, requests are kept."""

    def __init__(self):
        self.script: list = []
        self.default = ("content", json.dumps({"decision": "CONTINUE", "reason": "still moving"}))
        self.requests: list[dict] = []
        endpoint = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_POST(self):
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                endpoint.requests.append({"path": self.path, "auth": self.headers.get("Authorization"), "body": body})
                kind, value = endpoint.script.pop(0) if endpoint.script else endpoint.default
                if kind == "sleep":
                    time.sleep(value)
                    kind, value = "content", json.dumps({"decision": "NEXT", "reason": "late"})
                if kind == "status":
                    self.send_response(value)
                    self.end_headers()
                    return
                payload = (value if kind == "raw" else json.dumps(
                    {"choices": [{"message": {"role": "assistant", "content": value}}]})).encode()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(payload)))
                self.end_headers()
                self.wfile.write(payload)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self.thread.start()
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"

    def close(self):
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def endpoint():
    e = FakeEndpoint()
    yield e
    e.close()


def obs(k=0):
    img = np.zeros((16, 16, 3), np.uint8)
    return Observation("put the cube on the plate", k,
                       cameras={"front": {"rgb": img}, "wrist": {"rgb": img + 255}},
                       proprio={"gripper_open": True, "tcp_position": np.array([0.01 * k, 0, 0])})


def make(endpoint, **kw):
    p = OpenAIPlanner(base_url=endpoint.url, model="test-model", api_key=KEY, backoff=0.0, **kw)
    p.reset(EpisodeContext(task=TaskSpec(name="place", sim_task="Fake-v0", split="unseen"),
                           instruction="put the cube on the plate", env_seed=0, episode_key="k", max_keyframes=25))
    return p


PLAN = [Subtask("move toward the cube", "approach"), Subtask("grasp the cube", "grasp")]


def test_valid_monitor_reply_and_request_shape(endpoint):
    endpoint.script = [("content", json.dumps({"decision": "RETRY", "index": 0, "reason": "cube slipped"}))]
    p = make(endpoint)
    d = p.monitor(obs(), PLAN, 1, "gripper_change", {"elapsed_keyframes": 2, "gripper_open": False,
                                                    "task_instruction": "put the cube on the plate"})
    assert (d.decision, d.target, d.reason) == (Decision.RETRY, 0, "cube slipped")
    req = endpoint.requests[0]
    assert req["path"] == "/v1/chat/completions" and req["auth"] == f"Bearer {KEY}"
    assert req["body"]["model"] == "test-model"
    user = req["body"]["messages"][1]["content"]
    assert "<-- CURRENT" in user[0]["text"] and "gripper: closed" in user[0]["text"]
    urls = [part["image_url"]["url"] for part in user if part["type"] == "image_url"]
    assert len(urls) == 2 and all(u.startswith("data:image/png;base64,") for u in urls)
    assert "progress monitor" in req["body"]["messages"][0]["content"]


def test_valid_plan_reply(endpoint):
    endpoint.script = [("content", json.dumps({"plan": [
        {"action": "approach", "instruction": "move toward the cube"},
        {"action": "grasp", "phrasing_id": 1}, {"action": "place", "instruction": "place the cube on the plate"}]}))]
    p = make(endpoint)
    plan = p.plan("put the cube on the plate", obs(), {})
    assert [s.action for s in plan] == ["approach", "grasp", "place"]
    text = endpoint.requests[0]["body"]["messages"][1]["content"][0]["text"]
    assert "reference action sequence (soft prior)" in text and "[1] grasp:" in text
    assert plan[1].instruction == p.reference.plan("put the cube on the plate", obs(), {})[1].instruction


@pytest.mark.parametrize("reply", [("content", "this is not json"),
                                   ("content", json.dumps({"decision": "DANCE", "reason": "x"})),
                                   ("content", json.dumps({"decision": "NEXT", "index": 7})),
                                   ("raw", "{not a completion"),
                                   ("raw", json.dumps({"choices": []}))])
def test_malformed_reply_is_a_safe_continue(endpoint, reply, caplog):
    endpoint.script = [reply]
    p = make(endpoint)
    with caplog.at_level(logging.WARNING):
        d = p.monitor(obs(), PLAN, 0, "heartbeat", {})
    assert d.decision == Decision.CONTINUE and "safe CONTINUE" in d.reason
    assert p.stats["malformed"] == 1 and len(endpoint.requests) == 1  # a bad reply is not retried
    assert KEY not in caplog.text and KEY not in d.reason


def test_malformed_plan_falls_back_to_the_reference_plan(endpoint):
    endpoint.script = [("content", json.dumps({"plan": [{"action": "teleport", "instruction": "x"}]}))]
    p = make(endpoint)
    plan = p.plan("put the cube on the plate", obs(), {})
    assert [s.action for s in plan] == ["approach", "grasp", "lift", "transfer", "place"]


def test_timeout_is_retried_then_continue(endpoint):
    endpoint.script = [("sleep", 1.0), ("sleep", 1.0)]
    p = make(endpoint, timeout=0.2, retries=1)
    t0 = time.perf_counter()
    d = p.monitor(obs(), PLAN, 0, "heartbeat", {})
    assert d.decision == Decision.CONTINUE and "timed out" in d.reason and "2 attempt" in d.reason
    assert p.stats["http_attempts"] == 2 and time.perf_counter() - t0 < 3


def test_server_error_is_retried(endpoint):
    endpoint.script = [("status", 503), ("content", json.dumps({"decision": "NEXT", "reason": "done"}))]
    p = make(endpoint, retries=2)
    assert p.monitor(obs(), PLAN, 0, "heartbeat", {}).decision == Decision.NEXT
    assert len(endpoint.requests) == 2
    endpoint.script = [("status", 401)]
    d = p.monitor(obs(), PLAN, 0, "heartbeat", {})
    assert d.decision == Decision.CONTINUE and "HTTP 401" in d.reason  # a client error is not retried


def test_budget_exhausted_stops_calling_the_endpoint(endpoint):
    p = make(endpoint, retries=0)
    sched = Scheduler(p, SchedulerConfig(max_calls=6))
    endpoint.script = [("content", json.dumps({"plan": [{"action": "approach", "instruction": "move toward the cube"},
                                                        {"action": "grasp", "instruction": "grasp the cube"}]}))]
    sched.start("put the cube on the plate", obs(0))
    for k in range(1, 60):
        sched.after_keyframe(obs(k))
    assert len(endpoint.requests) == 6 == sched.calls


def test_malformed_replies_count_against_the_budget(endpoint):
    endpoint.default = ("content", "garbage")
    p = make(endpoint, retries=0)
    sched = Scheduler(p, SchedulerConfig(max_calls=4))
    sched.start("put the cube on the plate", obs(0))
    for k in range(1, 40):
        sched.after_keyframe(obs(k))
    assert sched.calls == 4 == len(endpoint.requests) and p.stats["malformed"] == 4
    assert all(e.decision == "CONTINUE" for e in sched.log)


def test_configuration_from_the_environment_and_the_key_stays_hidden(endpoint, monkeypatch):
    monkeypatch.setenv("LEXIBENCH_LLM_BASE_URL", endpoint.url)
    monkeypatch.setenv("LEXIBENCH_LLM_API_KEY", KEY)
    monkeypatch.setenv("LEXIBENCH_LLM_MODEL", "env-model")
    p = OpenAIPlanner()
    assert p.base_url == endpoint.url and p.model == "env-model"
    assert KEY not in json.dumps(p.describe()) and KEY not in repr(p) and p.describe()["api_key_set"]
    monkeypatch.delenv("LEXIBENCH_LLM_BASE_URL")
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    with pytest.raises(LexibenchError, match="no endpoint configured") as err:
        OpenAIPlanner()
    assert KEY not in str(err.value)
    monkeypatch.delenv("LEXIBENCH_LLM_MODEL")
    with pytest.raises(LexibenchError, match="no model"):
        OpenAIPlanner(base_url=endpoint.url, api_key=KEY)
    with pytest.raises(LexibenchError, match="http"):
        OpenAIPlanner(base_url="ftp://x", model="m")


def test_unreachable_endpoint_gives_continue_without_the_key():
    p = OpenAIPlanner(base_url="http://127.0.0.1:9/v1", model="m", api_key=KEY, retries=0, timeout=0.5)
    p.reset(EpisodeContext(task=TaskSpec(name="t", sim_task="X", split="seen"), instruction="x", env_seed=0,
                           episode_key="k", max_keyframes=5))
    d = p.monitor(obs(), PLAN, 0, "heartbeat", {})
    assert d.decision == Decision.CONTINUE and KEY not in d.reason


def test_run_directory_never_holds_the_key(endpoint, td_env, tmp_path):
    """A short LexiconVLA run on the test double with the openai planner: no file of the run holds the key."""
    endpoint.script = [("content", json.dumps({"plan": [{"action": "approach", "instruction": "move toward the red point"},
                                                        {"action": "grasp", "instruction": "grasp the red point"}]}))]
    endpoint.default = ("content", json.dumps({"decision": "NEXT", "reason": "target reached"}))
    write_suite(tmp_path / "suites", episodes=2, seeds=(0,))
    abl = tmp_path / "abl.yaml"
    abl.write_text(yaml.safe_dump({"name": "keycheck", "backbone": "oracle", "arms": [
        {"name": "LexiconVLA (oracle)", "lexicon": True, "planner": "openai",
         "planner_options": {"base_url": endpoint.url, "model": "test-model", "retries": 0, "backoff": 0.0},
         "wrapper_options": {"no_codebooks": True}}]}))
    env = {**td_env, "LEXIBENCH_PLUGINS": "testdouble,lexicon,planners", "LEXIBENCH_LLM_API_KEY": KEY}
    out = tmp_path / "run"
    r = lexibench("ablate", "--suite", "tiny", "--seeds", "0", "--episodes", "2", "--ablation", str(abl),
                  "--out", str(out), "--quiet", env=env)
    assert r.returncode == 0, r.stderr
    assert KEY not in r.stdout + r.stderr
    files = [f for f in out.rglob("*") if f.is_file()]
    assert files
    for f in files:
        assert KEY.encode() not in f.read_bytes(), f
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 4
    steps = [s for rec in records for s in rec["steps"]]
    assert all({"subtask", "monitor"} <= set(s["info"]) for s in steps)
    assert steps[0]["info"]["plan"][0]["instruction"] == "move toward the red point"
    assert all(req["auth"] == f"Bearer {KEY}" for req in endpoint.requests)
