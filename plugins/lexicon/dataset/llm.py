"""The phase-description prompt sent to an OpenAI-compatible chat-completions endpoint.

The paper has GPT-4o write the eight descriptions of every phase from the prompt of its
Appendix "Prompt Templates" (Table "Prompt template and example for phase-level language
generation"). :class:`EndpointDescriber` sends that prompt, filled with the task, its
variation and instruction, and one item per phase (index, label with its definition,
previous / next labels, whether the label repeats and at which indices, the object and
target from the task metadata), validates the reply against the required JSON shape, and
on any error (HTTP error, timeout, a reply that is not JSON or has the wrong shape) falls
back to the template grammar for that task, logging one warning line.

Configuration (environment, or the constructor's arguments):

- ``LEXIBENCH_LLM_BASE_URL`` (else ``OPENAI_BASE_URL``): e.g. ``https://api.openai.com/v1``;
  ``/chat/completions`` is appended unless the URL already ends with it;
- ``LEXIBENCH_LLM_API_KEY`` (else ``OPENAI_API_KEY``): sent as ``Authorization: Bearer``;
  optional (local servers need none). It is never written to logs, records or exceptions;
- ``LEXIBENCH_LLM_MODEL``: default ``gpt-4o``, the paper's model.

Deviations from the paper: its prompt says "an RLBench robot manipulation dataset"; ours
names the ManiSkill3 task library the demos come from. The paper prints the prompt
"abbreviated for presentation"; the wording below spells out its listed requirements and
output format and adds nothing else. Only the standard library's urllib is used.
"""

from __future__ import annotations

import json
import logging
import os
import re
import time
import urllib.error
import urllib.request
from typing import Any, Sequence

from lexibench.errors import LexibenchError

from .describe import DEFINITIONS, STYLES, PhaseContext, describe_task as template_describe_task, phase_contexts

log = logging.getLogger(__name__)

#: The model the paper used (Section "Language annotation and dataset assembly").
DEFAULT_MODEL = "gpt-4o"
#: After this many consecutive failed tasks the endpoint is not called again by this
#: describer (templates for the rest): a dead endpoint must not cost a timeout per demo.
MAX_CONSECUTIVE_FAILURES = 3

SYSTEM_PROMPT = """\
Role:
You are annotating phases for a robot manipulation dataset (ManiSkill3 tabletop tasks).
Generate reusable English descriptions for each exact phase.
You must be accurate, diverse in wording and form, and strictly output valid JSON.

Input:
The input is a JSON object containing:
1. Task and variation information, including task, variation index, and variation descriptions.
2. The complete phase label sequence and one item for every phase. Each item contains phase index, action label,
   previous action label, next action label, repeated action label, and same action phase indices.
3. The descriptions per phase value and the list of required styles.

Task:
Generate phase-level English descriptions for every item in the input JSON.

Requirements:
1. Return JSON only, with the top-level key "phase_descriptions".
2. "phase_descriptions" must contain one entry for every input item, ordered by phase index.
3. Each entry must contain "phase_index", "action_label", and "descriptions".
4. "descriptions" must contain exactly one object for each required style.
5. Each description must stay correct for this exact phase only, not the whole task.
6. Keep the writing varied in wording, sentence form, and abstraction level.
7. Mention the action, manipulated object, local target, or immediate subgoal when supported.
8. Do not invent unsupported details such as color, material, left/right, exact spatial layout, or hidden states.
9. If the same action label appears in multiple phases, distinguish the target phase using its phase index and
   neighboring labels.
10. All text must be English.

Required styles:
short, clear, object_focused, goal_focused, detailed, abstract, natural, instructional.

Output Format:
{"phase_descriptions": [{"phase_index": 0, "action_label": "...",
  "descriptions": [{"style": "short", "text": "..."}, ... one object per required style ...]}, ...]}

Example (task = open drawer; phase sequence = [approach, grasp, pull]; phase 2, action pull):
short: Pull the middle drawer open.
clear: Draw the middle drawer outward using the grasped handle.
object_focused: The middle drawer is pulled outward by its handle.
goal_focused: Open the middle drawer by pulling on the handle.
detailed: With the handle already grasped, move the gripper outward to slide the middle drawer open.
abstract: Convert the secured grip into an opening motion.
natural: Pull back on the handle to open the middle drawer.
instructional: Pull the grasped middle drawer handle outward until the drawer opens.
"""


class EndpointError(LexibenchError):
    """The endpoint failed or replied with something that is not the required JSON shape."""


def first_env(*names: str) -> str | None:
    """The value of the first of ``names`` set (non-empty) in the environment, else None."""
    for n in names:
        v = os.environ.get(n)
        if v:
            return v
    return None


def endpoint_configured() -> bool:
    """Whether the environment names a phase-description endpoint (``make_describer("auto")``)."""
    # only lexibench's own variable: a machine that happens to set OPENAI_BASE_URL for other
    # tools must not send every demo to the network unasked (`--describer endpoint` still
    # accepts OPENAI_BASE_URL)
    return first_env("LEXIBENCH_LLM_BASE_URL") is not None


def build_request_payload(contexts: Sequence[PhaseContext]) -> dict[str, Any]:
    """The prompt's input JSON for one task's phases (the paper's three input parts)."""
    if not contexts:
        raise LexibenchError("a task needs at least one phase to describe")
    c0 = contexts[0]
    return {
        "task": c0.task,
        "variation": c0.variation,
        "variation_descriptions": [c0.instruction] if c0.instruction else [],
        "phase_sequence": [c.label for c in contexts],
        "phases": [
            {
                "phase_index": c.index,
                "action_label": c.label,
                "action_definition": DEFINITIONS[c.label],
                "previous_action_label": c.previous,
                "next_action_label": c.next,
                "repeated_action_label": c.repeated,
                "same_action_phase_indices": list(c.same_label_indices),
                "object": c.object or None,
                "target": c.target or None,
            }
            for c in contexts
        ],
        "descriptions_per_phase": len(STYLES),
        "required_styles": list(STYLES),
    }


def _norm(key: Any) -> str:
    return re.sub(r"[\s\-]+", "_", str(key).strip().lower())


def _strip_fences(text: str) -> str:
    m = re.match(r"^\s*```(?:json)?\s*(.*?)\s*```\s*$", text, flags=re.DOTALL | re.IGNORECASE)
    return m.group(1) if m else text


def parse_reply(content: str, labels: Sequence[str]) -> list[dict[str, str]]:
    """The descriptions in a model reply, validated against the required shape.

    ``{"phase_descriptions": [{"phase_index", "action_label", "descriptions": [{"style",
    "text"} x 8]}]}``: one entry per phase in order, the right labels, each of the eight
    styles exactly once with a non-empty text. Key and style spellings with spaces or
    hyphens ("object focused") are accepted. Raises :class:`EndpointError` otherwise.
    """
    try:
        data = json.loads(_strip_fences(content))
    except (json.JSONDecodeError, TypeError) as exc:
        raise EndpointError(f"reply is not JSON ({exc.__class__.__name__})") from None
    if not isinstance(data, dict):
        raise EndpointError("reply is not a JSON object")
    data = {_norm(k): v for k, v in data.items()}
    entries = data.get("phase_descriptions")
    if not isinstance(entries, list):
        raise EndpointError("reply lacks the list 'phase_descriptions'")
    if len(entries) != len(labels):
        raise EndpointError(f"reply has {len(entries)} phases, expected {len(labels)}")
    out: list[dict[str, str]] = []
    for i, (entry, label) in enumerate(zip(entries, labels)):
        if not isinstance(entry, dict):
            raise EndpointError(f"phase entry {i} is not an object")
        entry = {_norm(k): v for k, v in entry.items()}
        idx = entry.get("phase_index")
        if isinstance(idx, bool) or not isinstance(idx, int) or idx != i:
            raise EndpointError(f"phase entry {i} has phase_index {idx!r}")
        if _norm(entry.get("action_label", "")) != _norm(label):
            raise EndpointError(f"phase {i} has action_label {entry.get('action_label')!r}, expected {label!r}")
        descs = entry.get("descriptions")
        if not isinstance(descs, list):
            raise EndpointError(f"phase {i} lacks the list 'descriptions'")
        texts: dict[str, str] = {}
        for d in descs:
            if not isinstance(d, dict):
                raise EndpointError(f"phase {i}: a description is not a {{style, text}} object")
            d = {_norm(k): v for k, v in d.items()}
            style, text = _norm(d.get("style", "")), d.get("text")
            if style not in STYLES:
                raise EndpointError(f"phase {i}: unknown style {d.get('style')!r}")
            if style in texts:
                raise EndpointError(f"phase {i}: style {style!r} given twice")
            if not isinstance(text, str) or not text.strip():
                raise EndpointError(f"phase {i}: empty text for style {style!r}")
            texts[style] = text.strip()
        missing = [s for s in STYLES if s not in texts]
        if missing:
            raise EndpointError(f"phase {i}: missing styles {', '.join(missing)}")
        out.append({s: texts[s] for s in STYLES})
    return out


class EndpointDescriber:
    """Phase descriptions from an OpenAI-compatible chat endpoint, templates as the fallback.

    ``describe_task(...)`` returns ``(descriptions, "endpoint")`` when the reply passed
    validation, else ``(template descriptions, "templates")`` after one warning line.
    Transport failures (HTTP 5xx / 408 / 429, timeouts, connection errors) and invalid
    replies are retried ``retries`` times with a doubling ``backoff``; after
    :data:`MAX_CONSECUTIVE_FAILURES` failed tasks in a row the endpoint is not called again.
    Raises :class:`LexibenchError` when no base URL is configured.
    """

    kind = "endpoint"

    def __init__(self, base_url: str | None = None, api_key: str | None = None, model: str | None = None,
                 timeout: float = 30.0, retries: int = 2, backoff: float = 1.0, temperature: float = 0.7):
        base_url = base_url or first_env("LEXIBENCH_LLM_BASE_URL", "OPENAI_BASE_URL")
        if not base_url:
            raise LexibenchError("the endpoint describer needs LEXIBENCH_LLM_BASE_URL (or OPENAI_BASE_URL), "
                                 "e.g. https://api.openai.com/v1; use --describer templates without one")
        if not base_url.startswith(("http://", "https://")):
            raise LexibenchError(f"endpoint base URL must start with http:// or https://, got {base_url!r}")
        if timeout <= 0 or retries < 0:
            raise LexibenchError("endpoint timeout must be > 0 and retries >= 0")
        base = base_url.rstrip("/")
        self.url = base if base.endswith("/chat/completions") else base + "/chat/completions"
        self.model = model or first_env("LEXIBENCH_LLM_MODEL") or DEFAULT_MODEL
        self.timeout = float(timeout)
        self.retries = int(retries)
        self.backoff = float(backoff)
        self.temperature = float(temperature)
        self.__key = api_key if api_key is not None else first_env("LEXIBENCH_LLM_API_KEY", "OPENAI_API_KEY")
        self.failures = 0  # consecutive failed tasks

    def __repr__(self) -> str:  # never shows the key
        return f"EndpointDescriber(url={self.url!r}, model={self.model!r})"

    def _redact(self, text: str) -> str:
        return text.replace(self.__key, "***") if self.__key else text

    def _post(self, body: bytes) -> str:
        """One request; the reply's message content. Raises EndpointError (retryable flag set)."""
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if self.__key:
            headers["Authorization"] = f"Bearer {self.__key}"
        req = urllib.request.Request(self.url, data=body, headers=headers, method="POST")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                raw = resp.read()
        except urllib.error.HTTPError as exc:
            err = EndpointError(f"HTTP {exc.code}")
            err.retryable = exc.code >= 500 or exc.code in (408, 429)
            raise err from None
        except (TimeoutError, OSError) as exc:  # URLError is an OSError; socket.timeout is TimeoutError
            reason = getattr(exc, "reason", exc)
            kind = "timeout" if isinstance(reason, TimeoutError) or "timed out" in str(reason) else "connection error"
            err = EndpointError(f"{kind} after {self.timeout:g} s" if kind == "timeout" else
                                f"{kind} ({reason.__class__.__name__})")
            err.retryable = True
            raise err from None
        try:
            reply = json.loads(raw)
            content = reply["choices"][0]["message"]["content"]
        except (ValueError, KeyError, IndexError, TypeError):
            err = EndpointError("response is not an OpenAI chat-completions object")
            err.retryable = True
            raise err from None
        if not isinstance(content, str):
            err = EndpointError("reply content is not text")
            err.retryable = True
            raise err
        return content

    def request(self, contexts: Sequence[PhaseContext]) -> list[dict[str, str]]:
        """The validated endpoint descriptions of one task's phases; raises EndpointError."""
        body = json.dumps({
            "model": self.model,
            "temperature": self.temperature,
            "messages": [
                {"role": "system", "content": SYSTEM_PROMPT},
                {"role": "user", "content": json.dumps(build_request_payload(contexts), ensure_ascii=False)},
            ],
        }).encode()
        labels = [c.label for c in contexts]
        last: EndpointError | None = None
        for attempt in range(self.retries + 1):
            if attempt:
                time.sleep(self.backoff * 2 ** (attempt - 1))
            try:
                return parse_reply(self._post(body), labels)
            except EndpointError as exc:
                last = exc
                if not getattr(exc, "retryable", True):
                    break
        assert last is not None
        raise last

    def describe_task(self, task: str, instruction: str, labels: Sequence[str], objects: Sequence[str],
                      targets: Sequence[str] | None = None, variation: int = 0,
                      seed: int = 0) -> tuple[list[dict[str, str]], str]:
        """``(descriptions, "endpoint" | "templates")`` for one task's phases.

        Bad arguments (unknown label, length mismatch) raise :class:`LexibenchError` before
        any request; endpoint failures fall back to the templates.
        """
        contexts = phase_contexts(task, instruction, labels, objects, targets, variation)
        if self.failures < MAX_CONSECUTIVE_FAILURES:
            try:
                descs = self.request(contexts)
                self.failures = 0
                return descs, "endpoint"
            except EndpointError as exc:
                self.failures += 1
                note = "" if self.failures < MAX_CONSECUTIVE_FAILURES else \
                    f"; {self.failures} failures in a row, not calling the endpoint again"
                log.warning(self._redact(f"phase-description endpoint failed for task {task!r} ({exc}); "
                                         f"using the templates{note}"))
        return template_describe_task(task, instruction, labels, objects, targets, variation, seed), "templates"
