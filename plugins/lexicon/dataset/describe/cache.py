"""The phrasing cache: the dataset's stored phrasings indexed for the planner."""


from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from lexibench.errors import LexibenchError

from .grammar import _cap, object_words


# --------------------------------------------------------------------------------------
# the phrasing cache (the planner's, issue 8)


@dataclass(frozen=True)
class Phrasing:
    """Stored descriptions of one phase: where they came from and whether objects were swapped."""

    id: str
    task: str
    label: str
    object: str
    descriptions: dict[str, str]
    substituted: bool = False


@dataclass
class PhrasingCache:
    """Dataset phrasings indexed by (task, label, object).

    :meth:`lookup` returns an exact phrasing (same label and object, same task when given,
    then any task), else one of the same label whose object words are replaced by the asked
    object's, else None (the caller then writes one with :func:`describe_phase`). Only a
    phrasing that names no other known object (no support, no tool, no target of another
    row) is used for substitution: swapping the object alone would leave the rest of its
    original phase in the text.
    """

    entries: dict[tuple[str, str, str], list[Phrasing]] = field(default_factory=dict)
    #: every object and target word the rows name (lower case)
    vocabulary: set[str] = field(default_factory=set)

    @classmethod
    def from_descriptions(cls, rows: Iterable[Mapping[str, Any]]) -> "PhrasingCache":
        """Build from rows with ``task``, ``label`` (or ``action``), ``object``,
        ``descriptions`` (style -> text; or flat ``desc_<style>`` columns), optionally
        ``target`` and ``id`` (or ``sample_id``): the dataset index rows as ``dataset build``
        writes them, or :func:`describe_task` output zipped with its metadata. A malformed
        row raises :class:`LexibenchError`."""
        cache = cls()
        for n, row in enumerate(rows):
            if not isinstance(row, Mapping):
                raise LexibenchError(f"phrasing row {n} is not a mapping")
            # the dataset index spells the label "action" and flattens the texts to desc_<style>
            label = row.get("label", row.get("action"))
            descs = row.get("descriptions")
            if descs is None:
                descs = {k[len("desc_"):]: v for k, v in row.items() if str(k).startswith("desc_")} or None
            missing = [k for k, v in (("task", row.get("task")), ("label", label), ("descriptions", descs)) if v is None]
            if missing:
                raise LexibenchError(f"phrasing row {n} lacks {', '.join(missing)} "
                                     "(needs task, label or action, descriptions or desc_<style>)")
            task, label = str(row["task"]), str(label)
            if not isinstance(descs, Mapping) or not descs:
                raise LexibenchError(f"phrasing row {n}: descriptions must be a non-empty style -> text mapping")
            obj = object_words(row.get("object", "") or "")
            target = object_words(row.get("target", "") or "")
            pid = str(row.get("id", row.get("sample_id", f"{task}/{n}")))
            p = Phrasing(pid, task, label, obj, {str(k): str(v) for k, v in descs.items()})
            cache.entries.setdefault((task, label, obj.lower()), []).append(p)
            cache.vocabulary.update(w.lower() for w in (obj, target) if w)
        return cache

    def __len__(self) -> int:
        return sum(len(v) for v in self.entries.values())

    def lookup(self, label: str, object: str, task: str | None = None) -> Phrasing | None:
        """The best stored phrasing for ``label`` acting on ``object`` (see the class docstring)."""
        obj = object_words(object).lower()
        if task is not None and (task, label, obj) in self.entries:
            return self.entries[(task, label, obj)][0]
        exact = sorted((k for k in self.entries if k[1] == label and k[2] == obj), key=lambda k: (k[0] != task, k))
        if exact:
            return self.entries[exact[0]][0]
        if not obj:
            return None
        new = object_words(object)
        keys = sorted((k for k in self.entries if k[1] == label and k[2]), key=lambda k: (k[0] != task, k))
        for k in keys:
            for p in self.entries[k]:
                swapped = self._substitute(p, new)
                if swapped is not None:
                    return Phrasing(p.id, p.task, label, new, swapped, substituted=True)
        return None

    def _substitute(self, p: Phrasing, new: str) -> dict[str, str] | None:
        pattern = re.compile(rf"\b{re.escape(p.object)}\b", re.IGNORECASE)
        if not any(pattern.search(t) for t in p.descriptions.values()):
            return None
        others = [w for w in self.vocabulary if w != p.object.lower()]
        for t in p.descriptions.values():
            rest = pattern.sub(" ", t).lower()
            if any(re.search(rf"\b{re.escape(w)}\b", rest) for w in others):
                return None
        return {s: pattern.sub(lambda m: _match_case(m.group(0), new), t) for s, t in p.descriptions.items()}


def _match_case(found: str, new: str) -> str:
    return _cap(new) if found[:1].isupper() else new
