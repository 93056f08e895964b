"""The ``openai`` planner: PLAN and MONITOR through an OpenAI-compatible chat-completions endpoint.

Each call sends the paper's prompt (:mod:`.prompts`) with the front and wrist images as
base64 PNG data URIs and validates the JSON reply against the shape the prompt asks for.
Configuration: options ``base_url``, ``model``, ``api_key``, else the environment
(``LEXIBENCH_LLM_BASE_URL`` or ``OPENAI_BASE_URL``; ``LEXIBENCH_LLM_API_KEY`` or
``OPENAI_API_KEY``; ``LEXIBENCH_LLM_MODEL``). The key travels only in the Authorization
header: it is never part of :meth:`OpenAIPlanner.describe`, a log line, a decision reason or
an exception message.

Failures never end the episode: a transport error or timeout is retried (``retries`` times,
exponential back-off); a reply that stays unusable (HTTP error, malformed JSON, wrong shape)
gives a safe outcome: MONITOR -> CONTINUE with the error as its reason, PLAN -> the offline
``reference`` plan (an extension -> no new steps). Every such call still counts against the
scheduler's budget of 25 calls, as the paper's limit is on calls made. The candidate
phrasings listed in the PLAN prompt are the reference planner's phrasings of the task's
reference sequence (the phrasing cache where one is configured).
"""

from __future__ import annotations

import base64
import http.client
import io
import json
import logging
import socket
import time
import urllib.error
import urllib.request
from typing import Any, Mapping, Sequence

from lexibench.errors import LexibenchError
from lexibench.interfaces import Decision, EpisodeContext, MonitorDecision, Observation, Planner, Subtask
from lexibench_plugins.lexicon.dataset.llm import first_env  # shared with the describer

from .prompts import (ReplyError, monitor_system_prompt, monitor_user_prompt, parse_monitor_reply,
                      parse_plan_reply, plan_system_prompt, plan_user_prompt)
from .reference import ReferencePlanner

__all__ = ["OpenAIPlanner", "EndpointError", "image_data_uri"]

log = logging.getLogger(__name__)


class EndpointError(LexibenchError):
    """The endpoint could not be reached or answered with an HTTP error."""


def image_data_uri(rgb: Any) -> str:
    """An HxWx3 uint8 image as a ``data:image/png;base64,...`` URI."""
    import numpy as np
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.asarray(rgb, dtype=np.uint8)).save(buf, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


class OpenAIPlanner(Planner):
    """PLAN + MONITOR via chat completions (see the module docstring)."""

    needs_simulator = False
    needs_task = True  # reads the task library by the task's name or simulator id (see the module docstring)

    def __init__(self, base_url: str | None = None, model: str | None = None, api_key: str | None = None,
                 timeout: float = 30.0, retries: int = 2, backoff: float = 0.5, temperature: float = 0.0,
                 max_tokens: int = 512, json_mode: bool = False, images: bool = True, phrasings: str | None = None):
        self.base_url = (base_url or first_env("LEXIBENCH_LLM_BASE_URL", "OPENAI_BASE_URL") or "").rstrip("/")
        self.model = model or first_env("LEXIBENCH_LLM_MODEL") or ""
        self._api_key = api_key or first_env("LEXIBENCH_LLM_API_KEY", "OPENAI_API_KEY") or ""
        if not self.base_url:
            raise LexibenchError("openai planner: no endpoint configured (set LEXIBENCH_LLM_BASE_URL or "
                                 "OPENAI_BASE_URL, or the planner option base_url)")
        if not self.base_url.startswith(("http://", "https://")):
            raise LexibenchError(f"openai planner: base_url must start with http:// or https://, got {self.base_url!r}")
        if not self.model:
            raise LexibenchError("openai planner: no model configured (set LEXIBENCH_LLM_MODEL or the planner "
                                 "option model)")
        if float(timeout) <= 0 or int(retries) < 0 or float(backoff) < 0:
            raise LexibenchError("openai planner: timeout must be positive, retries and backoff non-negative")
        self.timeout, self.retries, self.backoff = float(timeout), int(retries), float(backoff)
        self.temperature, self.max_tokens = float(temperature), int(max_tokens)
        self.json_mode, self.images = bool(json_mode), bool(images)
        self.reference = ReferencePlanner(phrasings=phrasings)
        self.context: EpisodeContext | None = None
        self.stats = {"requests": 0, "http_attempts": 0, "endpoint_errors": 0, "malformed": 0}

    def __repr__(self) -> str:  # the default repr would show the key
        return f"OpenAIPlanner(base_url={self.base_url!r}, model={self.model!r})"

    # ------------------------------------------------------------- transport
    def _headers(self) -> dict[str, str]:
        h = {"Content-Type": "application/json", "Accept": "application/json"}
        if self._api_key:
            h["Authorization"] = f"Bearer {self._api_key}"
        return h

    def _scrub(self, text: str) -> str:
        return text.replace(self._api_key, "***") if self._api_key else text

    def _content(self, text: str, observation: Observation) -> list[dict[str, Any]] | str:
        if not self.images:
            return text
        parts: list[dict[str, Any]] = [{"type": "text", "text": text}]
        for cam in ("front", "wrist"):
            rgb = (observation.cameras or {}).get(cam, {}).get("rgb")
            if rgb is None:
                parts.append({"type": "text", "text": f"{cam} view: unavailable"})
                continue
            parts.append({"type": "text", "text": f"{cam} view:"})
            parts.append({"type": "image_url", "image_url": {"url": image_data_uri(rgb)}})
        return parts

    def chat(self, system: str, user: str, observation: Observation) -> str:
        """One chat completion; the assistant's text. Raises :class:`EndpointError` after the retries."""
        body: dict[str, Any] = {"model": self.model, "temperature": self.temperature, "max_tokens": self.max_tokens,
                                "messages": [{"role": "system", "content": system},
                                             {"role": "user", "content": self._content(user, observation)}]}
        if self.json_mode:
            body["response_format"] = {"type": "json_object"}
        data = json.dumps(body).encode()
        self.stats["requests"] += 1
        last = "no attempt"
        for attempt in range(self.retries + 1):
            if attempt:
                time.sleep(self.backoff * 2 ** (attempt - 1))
            self.stats["http_attempts"] += 1
            req = urllib.request.Request(f"{self.base_url}/chat/completions", data=data, headers=self._headers(),
                                         method="POST")
            try:
                with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                    payload = resp.read()
            except urllib.error.HTTPError as exc:
                last = f"HTTP {exc.code}"
                if exc.code in (408, 409, 429) or exc.code >= 500:
                    continue
                break
            except (urllib.error.URLError, TimeoutError, socket.timeout, ConnectionError,
                    http.client.HTTPException, OSError) as exc:
                reason = getattr(exc, "reason", exc)
                last = "timed out" if isinstance(reason, (TimeoutError, socket.timeout)) else type(reason).__name__
                continue
            try:
                reply = json.loads(payload)
                return reply["choices"][0]["message"]["content"]
            except (ValueError, KeyError, IndexError, TypeError):
                raise ReplyError("planner endpoint: the response is not a chat completion") from None
        self.stats["endpoint_errors"] += 1
        raise EndpointError(f"planner endpoint {self.base_url}: {last} after {self.retries + 1} attempt(s)")

    # ----------------------------------------------------------------- PLAN
    def reset(self, context: EpisodeContext) -> None:
        """Start an episode (the reference sequence gives the soft prior and the phrasings)."""
        self.context = context
        self.reference.reset(context)

    def switch_prior(self) -> bool:
        """Swap the reference planner's prior (the prompt's reference sequence and phrasings)."""
        return self.reference.switch_prior()

    def plan(self, instruction: str, observation: Observation, context: Mapping[str, Any]) -> list[Subtask]:
        """PLAN via the endpoint; the reference plan (or no extension) when the reply is unusable."""
        fallback = self.reference.plan(instruction, observation, context)
        labels, _objects, _prior = self.reference.sequence(instruction)
        phrasings = [(st.action, st.instruction) for st in self.reference.plan(instruction, observation, {})]
        task = self.context.task.name if self.context is not None else ""
        from .reference import repetition_count

        n = repetition_count(instruction)
        user = plan_user_prompt(task, instruction, labels, phrasings,
                                repetition=f"repetition count: {n}" if n > 1 else "",
                                completed=list(context.get("completed") or []) if context.get("extend") else [])
        try:
            text = self.chat(plan_system_prompt(), user, observation)
            steps = parse_plan_reply(text, phrasings, {st.action: st.object for st in fallback})
        except LexibenchError as exc:
            if isinstance(exc, ReplyError):
                self.stats["malformed"] += 1
            log.warning("openai planner: PLAN failed (%s); using the reference plan", self._scrub(str(exc)))
            return fallback
        return steps

    # -------------------------------------------------------------- MONITOR
    def monitor(self, observation: Observation, plan: Sequence[Subtask], active: int, trigger: str,
                state: Mapping[str, Any]) -> MonitorDecision:
        """MONITOR via the endpoint; CONTINUE (a safe decision) when the reply is unusable."""
        task = self.context.task.name if self.context is not None else ""
        history = [f"step {h['step']}: {h['decision']} ({h['reason']})" for h in state.get("history", [])][-4:]
        user = monitor_user_prompt(task, str(state.get("task_instruction", "")), state.get("gripper_open"),
                                   int(state.get("elapsed_keyframes", 0)), plan, active, trigger,
                                   final=bool(state.get("final_step")), history=history)
        try:
            text = self.chat(monitor_system_prompt(), user, observation)
            return parse_monitor_reply(text, len(plan))
        except LexibenchError as exc:
            if isinstance(exc, ReplyError):
                self.stats["malformed"] += 1
            msg = self._scrub(str(exc))
            log.warning("openai planner: MONITOR failed (%s); CONTINUE", msg)
            return MonitorDecision(Decision.CONTINUE, None, f"safe CONTINUE: {msg}")

    def describe(self) -> dict[str, Any]:
        """Endpoint and model (never the key) for the manifest."""
        return {"planner": "openai", "base_url": self.base_url, "model": self.model, "timeout": self.timeout,
                "retries": self.retries, "temperature": self.temperature, "json_mode": self.json_mode,
                "images": self.images, "api_key_set": bool(self._api_key)}
