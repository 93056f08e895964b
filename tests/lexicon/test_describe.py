"""The AtomAction phase descriptions: the template grammar, the endpoint client (against a
local HTTP server on 127.0.0.1) and the phrasing cache."""

from __future__ import annotations

import itertools
import json
import logging
import re
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from lexibench.errors import LexibenchError
from lexibench_plugins.lexicon.dataset import describe as D
from lexibench_plugins.lexicon.dataset.describe import grammar
from lexibench_plugins.lexicon.dataset import llm as L

ROOT = Path(__file__).resolve().parents[2]
KEY = "sk-test-9f8e7d6c5b4a-SECRET"

#: Object nouns of the task library and common look-alikes: a description may name one only
#: when the phase context (object or target) does.
OBJECT_NOUNS = {
    "cube", "block", "cup", "mug", "drawer", "handle", "lid", "jar", "peg", "ring", "bulb", "socket", "ball", "hoop",
    "rack", "plate", "table", "bottle", "wine", "knife", "board", "money", "safe", "phone", "sponge", "desk", "broom",
    "dustpan", "dirt", "stick", "tool", "button", "switch", "lamp", "screen", "laptop", "box", "computer", "usb",
    "charger", "receptacle", "sphere", "bin", "tap", "faucet", "door", "microwave", "cupboard", "shelf", "item",
    "shape", "sorter", "platform", "grill", "meat", "coaster", "pad", "hole", "slot", "port", "kit", "pin", "holder",
    "spoke", "pole", "hook", "cabinet", "fridge", "oven", "towel", "cloth", "bowl", "basket", "tray", "spatula",
}

#: Label / object sequences shaped like the task library's (incl. the variable-length ones).
TASKS = {
    "open_drawer": (("approach", "grasp", "pull"), ("drawer handle", "drawer handle", "drawer")),
    "close_drawer": (("approach", "approach", "push"), ("drawer handle", "drawer handle", "drawer")),
    "pick_place_coaster": (("approach", "grasp", "lift", "approach", "place"), ("cup", "cup", "cup", "coaster", "coaster")),
    "poke_cube": (("approach", "grasp", "lift", "transfer", "transfer", "push"), ("peg",) * 5 + ("cube",)),
    "hang_mug": (("approach", "grasp", "lift", "transfer", "hang"), ("mug",) * 4 + ("rack",)),
    "usb": (("approach", "grasp", "lift", "transfer", "pose-adjust", "insert"), ("usb_stick",) * 5 + ("computer",)),
    "close_box": (("approach", "flip-close"), ("lid", "lid")),
    "open_box": (("approach", "flip-open"), ("lid", "lid")),
    "door": (("approach", "grasp", "revolve-out", "revolve-in"), ("door",) * 4),
    "buttons": (("approach", "press") * 3, ("red button",) * 2 + ("blue button",) * 2 + ("green button",) * 2),
    "place_cups": ((("approach", "grasp", "lift", "transfer", "hang") + (("approach", "approach", "grasp", "lift",
                                                                         "transfer", "hang") * 2)),
                   ("cup",) * 4 + ("cup_holder",) + (("cup",) * 5 + ("cup_holder",)) * 2),
    "sweep": (("approach", "grasp", "lift", "transfer", "transfer", "wipe"), ("broom",) * 5 + ("dirt",)),
    "drag": (("approach", "grasp", "lift", "transfer", "slide"), ("stick",) * 4 + ("cube",)),
    "open_jar": (("approach", "grasp", "rotate", "lift"), ("lid",) * 4),
    "pyramid": (("approach", "grasp", "lift", "transfer", "place") * 2,
                ("red cube",) * 4 + ("table",) + ("blue cube",) * 4 + ("red and green cubes",)),
    "no_objects": (("approach", "push"), ("", "")),
}


def _words(text: str) -> set[str]:
    return set(re.findall(r"[a-z]+", text.lower()))


def _contexts(seed_labels=D.LABELS):
    """Contexts for every label: with an object and target, object only, nothing, first/last."""
    out = []
    for lab in seed_labels:
        out.append(D.PhaseContext("t", "do it", lab, 1, 3, object="red_cube", target="green plate",
                                  previous="approach", next="lift"))
        out.append(D.PhaseContext("t", "", lab, 0, 1, object="drawer handle"))
        out.append(D.PhaseContext("t", "", lab, 2, 3, previous="grasp"))
    return out


# --------------------------------------------------------------------------------------
# template grammar


def test_labels_are_the_experts_vocabulary():
    from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS

    assert D.LABELS is ATOMIC_ACTIONS  # one vocabulary, no copy
    assert set(D.DEFINITIONS) == set(D.NOUNS) == set(D.LABELS) == set(grammar._PHRASES)


@pytest.mark.parametrize("label", D.LABELS)
def test_every_style_present_nonempty_and_pairwise_different(label):
    for ctx in _contexts((label,)):
        for seed in range(5):
            d = D.describe_phase(ctx, seed=seed)
            assert tuple(d) == D.STYLES
            assert all(isinstance(v, str) and v.strip() for v in d.values()), d
            assert all(v[0].isupper() and v.endswith(".") for v in d.values()), d
            assert len({v.lower() for v in d.values()}) == 8, d
            for a, b in itertools.combinations(D.STYLES, 2):
                assert d[a] != d[b]


def test_styles_differ_in_form():
    """Terse imperative, object-first passive, goal statement, object-free abstract line."""
    for ctx in _contexts():
        for seed in range(3):
            d = D.describe_phase(ctx, seed=seed)
            words = {s: len(d[s].split()) for s in D.STYLES}
            assert words["short"] <= 12 and words["short"] < words["detailed"], d
            # object-first: the object, or for a tool phase the thing the tool acts on
            tool = ctx.target and ctx.label in D.TOOL_LABELS - {"approach"} and "imp_t" in grammar._PHRASES[ctx.label]
            subject = ctx.target if tool else ctx.object
            if subject:
                assert d["object_focused"].startswith(grammar._cap(D.noun_phrase(subject))), d
            assert not (_words(d["abstract"]) & _words("red cube drawer handle green plate")), d
            assert re.match(r"(Goal:|The aim of this phase is|Make sure)", d["goal_focused"]), d
            assert " until " in d["instructional"], d
            first = {v.split()[0].lower() for v in d.values()}
            assert len(first) >= 4, d


def test_label_meanings():
    """Spot checks that the wording follows the paper's definitions."""
    def texts(label, **kw):
        ctx = D.PhaseContext("t", "", label, 1, 3, previous="grasp", next="approach", **kw)
        return " ".join(" ".join(D.describe_phase(ctx, s).values()) for s in range(6)).lower()

    assert "outward" in texts("revolve-out", object="door") and "inward" not in texts("revolve-out", object="door")
    assert "inward" in texts("revolve-in", object="door") and "outward" not in texts("revolve-in", object="door")
    fc = texts("flip-close", object="lid")
    assert ("down" in fc or "shut" in fc) and "hinge" in fc and "open" not in fc
    fo = texts("flip-open", object="lid")
    assert "open" in fo and "hinge" in fo and "clos" not in fo.replace("closed limit", "").replace("out of closure", "")
    pa = texts("pose-adjust", object="peg")
    assert re.search(r"align|adjust|correct", pa) and "small" in pa
    assert "toward the robot" in texts("pull", object="drawer")
    assert "contact" in texts("approach", object="cup") and "without" in texts("approach", object="cup")
    assert "support" in texts("lift", object="cup")
    assert "travel limit" in texts("press", object="switch")


def test_object_words():
    assert D.noun_phrase("red_cube") == "the red cube"
    assert D.noun_phrase("the drawer_handle") == "the drawer handle"
    assert D.noun_phrase("usb stick") == "the USB stick"
    assert D.noun_phrase("") == ""
    d = D.describe_phase(D.PhaseContext("t", "", "grasp", 1, 3, object="red_cube"))
    assert all("red_cube" not in v for v in d.values())
    assert "the red cube" in d["short"].lower()


def test_phase_contexts_split_object_and_target():
    cs = D.phase_contexts("hang_mug", "", *TASKS["hang_mug"])
    assert [(c.object, c.target) for c in cs] == [("mug", ""), ("mug", ""), ("mug", ""), ("mug", "rack"),
                                                  ("mug", "rack")]
    cs = D.phase_contexts("poke", "", *TASKS["poke_cube"])
    assert (cs[5].object, cs[5].target) == ("peg", "cube")  # the held tool pushes the cube
    assert (cs[3].target, cs[4].target) == ("cube", "cube")  # the transfers head for it
    assert cs[3].same_label_indices == (3, 4) and cs[3].repeated and not cs[5].repeated
    cs = D.phase_contexts("pyramid", "", *TASKS["pyramid"])
    assert (cs[4].object, cs[4].target) == ("red cube", "table")
    assert (cs[5].object, cs[5].target) == ("blue cube", "")  # the hold ended with the place
    assert (cs[9].object, cs[9].target) == ("blue cube", "red and green cubes")
    explicit = D.phase_contexts("x", "", ["place"], ["cup"], targets=["coaster"])
    assert (explicit[0].object, explicit[0].target) == ("cup", "coaster")
    cups = D.phase_contexts("cups", "", *TASKS["place_cups"])
    assert [c.occurrence for c in cups if c.label == "grasp"] == [0, 1, 2]


def test_bad_input_raises_lexibench_error():
    with pytest.raises(LexibenchError, match="unknown atomic-action label"):
        D.describe_task("t", "", ["approach", "levitate"], ["cup", "cup"])
    with pytest.raises(LexibenchError, match="phase objects"):
        D.describe_task("t", "", ["approach", "grasp"], ["cup"])
    assert len(D.describe_task("t", "", ["approach", "push"], [])) == 2  # no objects recorded: generic words
    with pytest.raises(LexibenchError, match="targets"):
        D.describe_task("t", "", ["approach"], ["cup"], targets=[])
    with pytest.raises(LexibenchError):
        D.describe_phase(D.PhaseContext("t", "", "Grasp", 0, 1))


def test_repeated_labels_distinguished_by_neighbours():
    for task, (labels, objects) in TASKS.items():
        ctxs = D.phase_contexts(task, "", labels, objects)
        descs = D.describe_task(task, "", labels, objects, seed=3)
        for lab in set(labels):
            same = [i for i, x in enumerate(labels) if x == lab]
            for i, j in itertools.combinations(same, 2):
                for s in D.STYLES:  # every style, not just the set, tells the two phases apart
                    assert descs[i][s] != descs[j][s], (task, lab, i, j, s)
            for i in same if len(same) > 1 else ():
                c = ctxs[i]
                neighbours = {D.NOUNS[x] for x in (c.previous, c.next) if x}
                assert any(n in descs[i]["detailed"] for n in neighbours), (task, i, descs[i]["detailed"])
                assert any(n in descs[i]["instructional"] for n in neighbours), (task, i, descs[i]["instructional"])


def test_first_and_second_approach_of_a_pick_and_place():
    labels, objects = TASKS["pick_place_coaster"]
    d = D.describe_task("pp", "put the cup on the coaster", labels, objects)
    assert "coaster" not in " ".join(d[0].values()).lower()
    assert "cup" in d[0]["short"].lower()
    second = " ".join(d[3].values()).lower()
    assert "coaster" in d[3]["short"].lower() and "cup" in d[3]["short"].lower()
    assert "lift" in d[3]["detailed"].lower()  # "after the lift ..."
    assert "with the cup" in second or "the cup in hand" in second or "the cup held" in second


def test_no_invented_objects():
    for task, (labels, objects) in TASKS.items():
        for seed in range(4):
            for c, d in zip(D.phase_contexts(task, "", labels, objects),
                            D.describe_task(task, "", labels, objects, seed=seed)):
                allowed = _words(D.object_words(c.object)) | _words(D.object_words(c.target))
                for style, text in d.items():
                    invented = (_words(text) & OBJECT_NOUNS) - allowed
                    # "object" phrases of the label definitions are generic, not objects
                    assert not invented, (task, c.index, style, text, invented)


def test_no_invented_objects_across_the_task_library():
    from lexibench_plugins.maniskill.tasks import load_all
    from lexibench_plugins.maniskill.tasks.base import TASKS as LIBRARY

    load_all()
    checked = 0
    for name, t in LIBRARY.items():
        if callable(t.phases) or callable(t.phase_objects) or not t.phase_objects:
            continue
        for c, d in zip(D.phase_contexts(name, t.instruction, t.phases, t.phase_objects),
                        D.describe_task(name, t.instruction, t.phases, t.phase_objects)):
            allowed = _words(c.object) | _words(c.target)
            for text in d.values():
                assert not ((_words(text) & OBJECT_NOUNS) - allowed), (name, c.index, text)
            assert len(set(d.values())) == 8
            checked += 1
    assert checked > 150


def test_deterministic_and_varied_across_seeds():
    labels, objects = TASKS["usb"]
    a = D.describe_task("usb", "", labels, objects, seed=7)
    assert a == D.describe_task("usb", "", labels, objects, seed=7)
    assert a != D.describe_task("usb", "", labels, objects, seed=8)
    for style in D.STYLES:
        seen = {D.describe_task("usb", "", labels, objects, seed=s)[4][style] for s in range(12)}
        assert len(seen) >= 2, (style, seen)


def test_template_describer_interface():
    descs, source = D.make_describer("templates").describe_task("open_drawer", "", *TASKS["open_drawer"], seed=1)
    assert source == "templates" and descs == D.describe_task("open_drawer", "", *TASKS["open_drawer"], seed=1)


# --------------------------------------------------------------------------------------
# the endpoint client against a local server


def _reply(labels, drop_style=None, count=None):
    entries = []
    for i, lab in enumerate(labels):
        descs = [{"style": s, "text": f"{s} text for {lab} {i}"} for s in D.STYLES if s != drop_style]
        entries.append({"phase_index": i, "action_label": lab, "descriptions": descs})
    if count is not None:
        entries = entries[:count]
    return json.dumps({"phase_descriptions": entries})


class _Server:
    """A chat-completions stand-in on 127.0.0.1: serves a queue of behaviours, records requests."""

    def __init__(self):
        self.behaviours: list = []
        self.requests: list[dict] = []
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *a):  # keep pytest output clean
                pass

            def do_POST(self):
                body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
                outer.requests.append({"path": self.path, "headers": dict(self.headers), "body": json.loads(body)})
                kind, payload = outer.behaviours.pop(0) if len(outer.behaviours) > 1 else outer.behaviours[0]
                if kind == "sleep":
                    time.sleep(payload)
                    kind, payload = "content", "{}"
                if kind == "status":
                    self.send_response(payload)
                    self.end_headers()
                    self.wfile.write(b"error")
                    return
                data = payload if kind == "raw" else json.dumps(
                    {"choices": [{"message": {"role": "assistant", "content": payload}}]}).encode()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                try:
                    self.wfile.write(data)
                except BrokenPipeError:
                    pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self.thread.start()

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture
def server(monkeypatch):
    for name in ("LEXIBENCH_LLM_BASE_URL", "OPENAI_BASE_URL", "LEXIBENCH_LLM_API_KEY", "OPENAI_API_KEY",
                 "LEXIBENCH_LLM_MODEL"):
        monkeypatch.delenv(name, raising=False)
    s = _Server()
    yield s
    s.close()


def _describer(server, **kw):
    kw.setdefault("retries", 0)
    kw.setdefault("backoff", 0.0)
    kw.setdefault("timeout", 5.0)
    return L.EndpointDescriber(base_url=server.url, api_key=KEY, model="test-model", **kw)


LABELS3, OBJECTS3 = TASKS["open_drawer"]


def test_endpoint_valid_reply_is_used(server, caplog):
    server.behaviours = [("content", _reply(LABELS3))]
    with caplog.at_level(logging.DEBUG):
        descs, source = _describer(server).describe_task("open_drawer", "open the middle drawer", LABELS3, OBJECTS3)
    assert source == "endpoint"
    assert descs[2]["abstract"] == "abstract text for pull 2" and len(descs) == 3 and tuple(descs[0]) == D.STYLES
    (req,) = server.requests
    assert req["path"] == "/v1/chat/completions"
    headers = {k.lower(): v for k, v in req["headers"].items()}
    assert headers["authorization"] == f"Bearer {KEY}"
    body = req["body"]
    assert body["model"] == "test-model"
    system, user = body["messages"]
    assert system["role"] == "system" and "Generate reusable English descriptions for each exact phase" in system["content"]
    assert "Do not invent unsupported details" in system["content"]
    payload = json.loads(user["content"])
    assert payload["phase_sequence"] == list(LABELS3) and payload["required_styles"] == list(D.STYLES)
    assert payload["variation_descriptions"] == ["open the middle drawer"] and payload["descriptions_per_phase"] == 8
    p2 = payload["phases"][2]
    assert p2["phase_index"] == 2 and p2["previous_action_label"] == "grasp" and p2["next_action_label"] is None
    assert p2["action_definition"] == D.DEFINITIONS["pull"] and p2["target"] == "drawer"
    assert KEY not in caplog.text


def test_endpoint_accepts_fenced_json_and_spaced_style_names(server):
    reply = json.loads(_reply(LABELS3))
    for e in reply["phase_descriptions"]:
        for d in e["descriptions"]:
            d["style"] = d["style"].replace("_", " ").title()
    server.behaviours = [("content", "```json\n" + json.dumps(reply) + "\n```")]
    descs, source = _describer(server).describe_task("open_drawer", "", LABELS3, OBJECTS3)
    assert source == "endpoint" and descs[0]["object_focused"] == "object_focused text for approach 0"


@pytest.mark.parametrize("behaviour, reason", [
    (("content", "this is not json {"), "not JSON"),
    (("raw", b"<html>gateway</html>"), "not an OpenAI chat-completions object"),
    (("content", _reply(LABELS3, drop_style="abstract")), "missing styles abstract"),
    (("content", _reply(LABELS3, count=2)), "2 phases, expected 3"),
    (("content", _reply(["approach", "grasp", "push"])), "action_label"),
    (("content", json.dumps({"phase_descriptions": [{"phase_index": i, "action_label": lab, "descriptions": [
        {"style": s, "text": "" if s == "short" else "x"} for s in D.STYLES]} for i, lab in enumerate(LABELS3)]})),
     "empty text"),
    (("status", 500), "HTTP 500"),
])
def test_endpoint_failures_fall_back_to_templates(server, caplog, behaviour, reason):
    server.behaviours = [behaviour]
    with caplog.at_level(logging.WARNING):
        descs, source = _describer(server).describe_task("open_drawer", "", LABELS3, OBJECTS3, seed=4)
    assert source == "templates"
    assert descs == D.describe_task("open_drawer", "", LABELS3, OBJECTS3, seed=4)
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and reason in warnings[0].getMessage() and "\n" not in warnings[0].getMessage()
    assert KEY not in caplog.text


def test_endpoint_timeout_falls_back(server, caplog):
    server.behaviours = [("sleep", 1.0)]
    t0 = time.monotonic()
    with caplog.at_level(logging.WARNING):
        descs, source = _describer(server, timeout=0.2).describe_task("open_drawer", "", LABELS3, OBJECTS3)
    assert source == "templates" and time.monotonic() - t0 < 0.9
    assert "timeout" in caplog.text and KEY not in caplog.text


def test_endpoint_retries_transient_errors(server):
    server.behaviours = [("status", 500), ("status", 503), ("content", _reply(LABELS3))]
    _, source = _describer(server, retries=2).describe_task("open_drawer", "", LABELS3, OBJECTS3)
    assert source == "endpoint" and len(server.requests) == 3


def test_endpoint_client_errors_are_not_retried(server):
    server.behaviours = [("status", 401)]
    _, source = _describer(server, retries=2).describe_task("open_drawer", "", LABELS3, OBJECTS3)
    assert source == "templates" and len(server.requests) == 1


def test_dead_endpoint_is_given_up_after_consecutive_failures(server, caplog):
    server.behaviours = [("status", 500)]
    d = _describer(server)
    with caplog.at_level(logging.WARNING):
        for _ in range(L.MAX_CONSECUTIVE_FAILURES + 3):
            assert d.describe_task("open_drawer", "", LABELS3, OBJECTS3)[1] == "templates"
    assert len(server.requests) == L.MAX_CONSECUTIVE_FAILURES
    assert "not calling the endpoint again" in caplog.text


def test_key_never_in_repr_or_errors(server):
    d = _describer(server)
    assert KEY not in repr(d) and KEY not in str(vars(d).get("url"))
    server.behaviours = [("status", 500)]
    with pytest.raises(L.EndpointError) as exc:
        d.request(D.phase_contexts("open_drawer", "", LABELS3, OBJECTS3))
    assert KEY not in str(exc.value) and KEY not in repr(exc.value)


def test_make_describer_kinds(monkeypatch):
    for name in ("LEXIBENCH_LLM_BASE_URL", "OPENAI_BASE_URL", "LEXIBENCH_LLM_API_KEY", "OPENAI_API_KEY"):
        monkeypatch.delenv(name, raising=False)
    assert isinstance(D.make_describer("auto"), D.TemplateDescriber)
    with pytest.raises(LexibenchError, match="LEXIBENCH_LLM_BASE_URL"):
        D.make_describer("endpoint")
    with pytest.raises(LexibenchError, match="unknown describer"):
        D.make_describer("gpt")
    monkeypatch.setenv("OPENAI_BASE_URL", "http://127.0.0.1:9/v1/")
    monkeypatch.setenv("LEXIBENCH_LLM_MODEL", "m")
    # another tool's OPENAI_BASE_URL alone never turns "auto" into network calls ...
    assert isinstance(D.make_describer("auto"), D.TemplateDescriber)
    # ... but an explicit endpoint describer accepts it
    d = D.make_describer("endpoint")
    assert isinstance(d, L.EndpointDescriber) and d.url == "http://127.0.0.1:9/v1/chat/completions" and d.model == "m"
    monkeypatch.setenv("LEXIBENCH_LLM_BASE_URL", "http://127.0.0.1:9/v1/")
    assert isinstance(D.make_describer("auto"), L.EndpointDescriber)
    monkeypatch.setenv("LEXIBENCH_LLM_BASE_URL", "ftp://x")
    with pytest.raises(LexibenchError, match="http"):
        D.make_describer("endpoint")


# --------------------------------------------------------------------------------------
# phrasing cache


def _rows():
    rows = []
    for task in ("open_drawer", "hang_mug", "pick_place_coaster"):
        labels, objects = TASKS[task]
        for c, d in zip(D.phase_contexts(task, "", labels, objects), D.describe_task(task, "", labels, objects)):
            rows.append({"id": f"{task}/0/{c.index}", "task": task, "label": c.label, "object": c.object,
                         "target": c.target, "descriptions": d})
    return rows


def test_phrasing_cache_exact_substituted_none():
    rows = _rows()
    cache = D.PhrasingCache.from_descriptions(rows)
    assert len(cache) == len(rows)
    p = cache.lookup("grasp", "mug", task="hang_mug")
    assert p.id == "hang_mug/0/1" and not p.substituted and p.descriptions == rows[4]["descriptions"]
    p = cache.lookup("grasp", "mug")  # exact object, any task
    assert p.id == "hang_mug/0/1" and not p.substituted
    p = cache.lookup("lift", "red_cube", task="stack")
    assert p.substituted and p.object == "red cube" and p.label == "lift"
    src = next(r for r in rows if r["id"] == p.id)
    assert all("red cube" in t.lower() for s, t in p.descriptions.items() if D.object_words(src["object"]) in
               src["descriptions"][s].lower())
    assert not any(src["object"] in t.lower() for t in p.descriptions.values())
    # a phrasing that also names another object (the rack, the coaster) is never object-swapped
    assert cache.lookup("hang", "cup") is None
    p = cache.lookup("place", "cube")
    assert p is None
    assert cache.lookup("wipe", "desk") is None
    assert cache.lookup("grasp", "") is None


def test_phrasing_cache_reads_dataset_index_rows():
    """``dataset build`` index rows: ``action`` and flat ``desc_<style>`` columns."""
    d = D.describe_task("pick_up_cup", "", ["approach", "grasp", "lift"], ["cup"] * 3)
    rows = [{"id": f"grasp/pick_up_cup/0/0/{k}", "action": lab, "task": "pick_up_cup", "object": "cup",
             **{f"desc_{s}": t for s, t in d[k].items()}} for k, lab in enumerate(["approach", "grasp", "lift"])]
    p = D.PhrasingCache.from_descriptions(rows).lookup("grasp", "cup")
    assert p.id == "grasp/pick_up_cup/0/0/1" and p.descriptions == d[1]


def test_phrasing_cache_rejects_malformed_rows():
    with pytest.raises(LexibenchError, match="lacks"):
        D.PhrasingCache.from_descriptions([{"task": "t", "label": "grasp"}])
    with pytest.raises(LexibenchError, match="mapping"):
        D.PhrasingCache.from_descriptions(["grasp"])
    with pytest.raises(LexibenchError, match="descriptions"):
        D.PhrasingCache.from_descriptions([{"task": "t", "label": "grasp", "descriptions": "text"}])


# --------------------------------------------------------------------------------------
# the doc page's example is what the code writes


def test_doc_example_is_current():
    doc = (ROOT / "docs" / "dataset-descriptions.md").read_text()
    block = re.search(r"<!-- example:open_drawer seed=0 -->\n(.*?)<!-- /example -->", doc, re.DOTALL)
    assert block, "docs/dataset-descriptions.md lost its generated example"
    labels, objects = TASKS["open_drawer"]
    descs = D.describe_task("open_drawer", "open the middle drawer", labels, objects, seed=0)
    for d in descs:
        for style, text in d.items():
            assert f"| {style} | {text} |" in block.group(1), (style, text)
