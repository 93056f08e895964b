"""Plugin loading and the registry of what plugins provide.

Plugins are found through the entry-point group ``lexibench``; the built-in plugins in
``plugins/`` register through that same group. ``LEXIBENCH_PLUGINS`` restricts which
plugins load: a comma-separated list of entry-point names (an empty value loads none).
"""

from __future__ import annotations

import inspect
import os
import sys
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Callable, Mapping

import pluggy

from . import hookspecs
from .errors import LexibenchError
from .interfaces import Planner, Policy, Simulator, Wrapper
from .options import check_options

ENTRY_POINT_GROUP = "lexibench"
ENV_VAR = "LEXIBENCH_PLUGINS"

#: kind -> (hook name, contract the built objects must satisfy)
KINDS: dict[str, tuple[str, type]] = {
    "simulator": ("register_simulators", Simulator),
    "backbone": ("register_backbones", Policy),
    "planner": ("register_planners", Planner),
    "wrapper": ("register_wrappers", Wrapper),
}


@dataclass
class Registration:
    """One registered object: its kind, unique name, factory and the plugin it came from."""

    kind: str
    name: str
    factory: Callable[..., Any]
    description: str
    plugin: str


@dataclass
class PluginInfo:
    """What ``lexibench plugins`` shows about one loaded plugin."""

    name: str
    version: str | None  # the plugin module's own ``__version__``, else its distribution's
    distribution: str | None
    distribution_version: str | None = None
    hooks: list[str] = field(default_factory=list)
    registered: dict[str, list[str]] = field(default_factory=dict)


class Registry:
    """Everything the loaded plugins registered, indexed by kind and name."""

    def __init__(self, pm: pluggy.PluginManager, dists: dict[str, metadata.Distribution] | None = None,
                 failed: dict[str, str] | None = None):
        self.pm = pm
        self._dists = dists or {}
        self.failed = failed or {}
        self._by_kind: dict[str, dict[str, Registration]] = {k: {} for k in KINDS}
        for kind, (hook_name, _contract) in KINDS.items():
            for impl in getattr(pm.hook, hook_name).get_hookimpls():
                if impl.plugin_name in self.failed:
                    continue
                try:
                    impl.function(register=self._registrar(kind, impl.plugin_name))
                except LexibenchError:
                    raise
                except Exception as exc:  # a broken plugin is skipped, as one that fails to import
                    msg = f"{type(exc).__name__}: {exc}".splitlines()[0]
                    self.failed[impl.plugin_name] = f"{hook_name} failed: {msg}"
                    for regs in self._by_kind.values():
                        for name in [n for n, r in regs.items() if r.plugin == impl.plugin_name]:
                            del regs[name]
                    print(f"lexibench: warning: plugin {impl.plugin_name!r} failed in {hook_name} and is "
                          f"skipped: {msg}", file=sys.stderr)

    def _registrar(self, kind: str, plugin_name: str) -> Callable[..., None]:
        def register(name: str, factory: Callable[..., Any], description: str = "") -> None:
            if not isinstance(name, str) or not name or any(c.isspace() for c in name):
                raise LexibenchError(f"plugin {plugin_name!r} registered a {kind} with an invalid name {name!r}")
            if not callable(factory):
                raise LexibenchError(f"plugin {plugin_name!r} registered {kind} {name!r} with a non-callable factory")
            existing = self._by_kind[kind].get(name)
            if existing is not None:
                raise LexibenchError(
                    f"{kind} {name!r} is registered twice: by plugin {existing.plugin!r} and by {plugin_name!r}"
                )
            if not description:
                doc = inspect.getdoc(factory) or ""
                description = doc.splitlines()[0] if doc else ""
            # a plugin may register on behalf of another (the backbones plugin registers the
            # models other packages add through register_keyframe_models): listed under that one
            owner = getattr(factory, "provided_by", None) or plugin_name
            self._by_kind[kind][name] = Registration(kind, name, factory, description, owner)

        return register

    def names(self, kind: str) -> list[str]:
        """Sorted names registered for ``kind``."""
        return sorted(self._by_kind[kind])

    def get(self, kind: str, name: str) -> Registration:
        """The registration of ``name``; an unknown name is a clear error listing the known ones."""
        try:
            return self._by_kind[kind][name]
        except KeyError:
            known = ", ".join(self.names(kind)) or "none"
            raise LexibenchError(f"unknown {kind} {name!r} (installed: {known})") from None

    def check_options(self, kind: str, name: str, options: Mapping[str, Any]) -> None:
        """One line when ``name`` is unknown or its factory cannot take ``options`` (see
        :mod:`lexibench.options`); builds nothing."""
        check_options(kind, name, self.get(kind, name).factory, options)

    def build(self, kind: str, name: str, **options: Any) -> Any:
        """Build ``name`` with ``options`` and check that it satisfies the kind's contract."""
        reg = self.get(kind, name)
        try:
            obj = reg.factory(**options)
        except LexibenchError:
            raise
        except TypeError as exc:
            raise LexibenchError(f"{kind} {name!r} rejected its options {sorted(options)}: {exc}") from None
        except Exception as exc:  # e.g. a missing or corrupt checkpoint
            msg = f"{type(exc).__name__}: {exc}".splitlines()[0]
            raise LexibenchError(f"{kind} {name!r} could not be built: {msg}") from None
        contract = KINDS[kind][1]
        if not isinstance(obj, contract):
            raise LexibenchError(
                f"{kind} {name!r} from plugin {reg.plugin!r} built a {type(obj).__name__}, "
                f"which does not implement lexibench.interfaces.{contract.__name__}"
            )
        return obj

    def plugins(self) -> list[PluginInfo]:
        """Every loaded plugin with its version, hooks and registrations."""
        infos = []
        for name, plugin in sorted(self.pm.list_name_plugin(), key=lambda t: t[0]):
            if plugin is None:
                continue
            dist = self._dists.get(name)
            info = PluginInfo(
                name=name,
                version=getattr(plugin, "__version__", None) or (dist.version if dist else None),
                distribution=dist.metadata["Name"] if dist else None,
                distribution_version=dist.version if dist else None,
                hooks=sorted(h.name for h in self.pm.get_hookcallers(plugin) or []),
            )
            for kind, regs in self._by_kind.items():
                mine = sorted(r.name for r in regs.values() if r.plugin == name)
                if mine:
                    info.registered[kind] = mine
            infos.append(info)
        return infos


def _selected(names: list[str]) -> set[str] | None:
    raw = os.environ.get(ENV_VAR)
    if raw is None:
        return None
    return {n.strip() for n in raw.split(",") if n.strip()}


def load_plugin_manager(extra_plugins: list[tuple[str, object]] | None = None
                        ) -> tuple[pluggy.PluginManager, dict[str, metadata.Distribution], dict[str, str]]:
    """Build a plugin manager with the entry-point plugins (filtered by ``LEXIBENCH_PLUGINS``).

    Returns the manager, the distribution of each entry-point plugin, and the plugins that
    failed to import (name -> error), which are skipped with a warning.
    """
    pm = pluggy.PluginManager("lexibench")
    pm.add_hookspecs(hookspecs)
    dists: dict[str, metadata.Distribution] = {}
    failed: dict[str, str] = {}
    eps = metadata.entry_points(group=ENTRY_POINT_GROUP)
    wanted = _selected([ep.name for ep in eps])
    seen: set[str] = set()
    for ep in sorted(eps, key=lambda e: e.name):
        if ep.name in seen:
            continue  # the same distribution visible twice on sys.path
        seen.add(ep.name)
        if wanted is not None and ep.name not in wanted:
            continue
        try:
            plugin = ep.load()
        except Exception as exc:  # one broken plugin must not take the others (or `table`) down
            msg = f"{type(exc).__name__}: {exc}".splitlines()[0]
            failed[ep.name] = msg
            print(f"lexibench: warning: plugin {ep.name!r} ({ep.value}) failed to load and is skipped: {msg} "
                  f"(set {ENV_VAR} to choose plugins)", file=sys.stderr)
            continue
        pm.register(plugin, name=ep.name)
        if ep.dist is not None:
            dists[ep.name] = ep.dist
    for name, plugin in extra_plugins or []:
        pm.register(plugin, name=name)
    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        raise LexibenchError(f"plugin validation failed: {exc}") from None
    return pm, dists, failed


_REGISTRY: Registry | None = None


def get_registry(refresh: bool = False) -> Registry:
    """The process-wide registry, loaded once."""
    global _REGISTRY
    if _REGISTRY is None or refresh:
        _REGISTRY = Registry(*load_plugin_manager())
    return _REGISTRY
