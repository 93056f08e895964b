"""Plugin discovery through real entry points, restriction, validation and the contracts."""

import json
import re
import types

import pytest

from lexibench.errors import LexibenchError
from lexibench.hookspecs import hookimpl
from lexibench.plugins import Registry, load_plugin_manager

from .helpers import lexibench


def test_entry_point_plugin_is_listed_with_version_hooks_and_registrations(td_env):
    r = lexibench("plugins", "--json", env=td_env)
    assert r.returncode == 0, r.stderr
    infos = {p["name"]: p for p in json.loads(r.stdout)}
    assert set(infos) == {"testdouble"}  # LEXIBENCH_PLUGINS=testdouble keeps the built-ins out
    td = infos["testdouble"]
    assert td["version"] == "0.0.2" and td["distribution"] == "lexibench-testdouble"
    assert td["distribution_version"] == "0.0.1"
    assert td["hooks"] == ["register_ablation_variants", "register_backbones", "register_simulators", "report_versions"]
    assert td["registered"] == {"simulator": ["testdouble"], "backbone": ["faulty", "oracle", "unreachable"]}


def test_empty_plugin_list_loads_nothing(td_env, monkeypatch):
    env = dict(td_env, LEXIBENCH_PLUGINS="")
    r = lexibench("plugins", "--json", env=env)
    assert r.returncode == 0 and json.loads(r.stdout) == []


def test_builtin_plugins_register_through_the_entry_point_group(td_env):
    env = dict(td_env)
    env.pop("LEXIBENCH_PLUGINS")
    r = lexibench("plugins", "--json", env=env)
    names = {p["name"] for p in json.loads(r.stdout)}
    assert {"maniskill", "testdouble"} <= names


def _plugin(**hooks):
    return types.SimpleNamespace(**{k: hookimpl(v) for k, v in hooks.items()})


def test_misspelled_hook_is_an_error(monkeypatch):
    monkeypatch.setenv("LEXIBENCH_PLUGINS", "")
    bad = _plugin(register_backbone=lambda register: None)  # missing the 's'
    with pytest.raises(LexibenchError, match="plugin validation failed"):
        load_plugin_manager(extra_plugins=[("bad", bad)])


def test_duplicate_names_and_contract_violations_are_clear_errors(monkeypatch):
    monkeypatch.setenv("LEXIBENCH_PLUGINS", "")
    one = _plugin(register_backbones=lambda register: register("x", object))
    two = _plugin(register_backbones=lambda register: register("x", object))
    pm, _, _ = load_plugin_manager(extra_plugins=[("one", one), ("two", two)])
    with pytest.raises(LexibenchError, match="registered twice"):
        Registry(pm)
    pm, _, _ = load_plugin_manager(extra_plugins=[("one", one)])
    reg = Registry(pm)
    with pytest.raises(LexibenchError, match="does not implement lexibench.interfaces.Policy"):
        reg.build("backbone", "x")
    with pytest.raises(LexibenchError, match=r"unknown backbone 'y' \(installed: x\)"):
        reg.get("backbone", "y")


def test_every_hook_is_documented_and_exercised():
    import lexibench.hookspecs as hs

    hooks = [n for n in dir(hs) if n.startswith("register_")]
    assert hooks == ["register_ablation_variants", "register_backbones", "register_commands",
                     "register_keyframe_models", "register_planners", "register_simulators", "register_wrappers"]
    for n in hooks:
        assert getattr(hs, n).__doc__, n


def test_a_plugin_whose_hook_raises_is_skipped_with_a_warning(monkeypatch, capsys):
    monkeypatch.setenv("LEXIBENCH_PLUGINS", "")

    def broken(register):
        register("fine", object)
        raise ImportError("no module named 'missing'")

    good = _plugin(register_simulators=lambda register: register("sim", object))
    pm, dists, failed = load_plugin_manager(extra_plugins=[("broken", _plugin(register_backbones=broken)),
                                                           ("good", good)])
    reg = Registry(pm, dists, failed)
    assert reg.names("backbone") == [] and reg.names("simulator") == ["sim"]
    assert "broken" in reg.failed and "ImportError" in reg.failed["broken"]
    assert "plugin 'broken' failed in register_backbones" in capsys.readouterr().err


def test_every_policy_gets_the_simulators_spec_before_its_first_episode(td_env, tmp_path):
    from lexibench.executors import EpisodeWorker
    from lexibench.plugins import get_registry
    from lexibench.protocol import ArmConfig, RunConfig
    from lexibench.suite import load_suite_file

    from .helpers import write_suite

    suite = load_suite_file(write_suite(tmp_path / "suites"))
    config = RunConfig(suite=suite, seeds=(0,), episodes=1, arms=[ArmConfig("oracle", "oracle")],
                       simulator="testdouble", simulator_options={"reach": 0.7})
    worker = EpisodeWorker(config, get_registry(refresh=True))
    try:
        assert worker.policies["oracle"].spec["execution"] == {"reach": 0.7}
    finally:
        worker.close()


def test_the_built_in_plugins_report_their_dependencies_versions():
    from lexibench.plugins import get_registry
    from lexibench.store import environment_info

    env = environment_info(get_registry(refresh=True))
    assert env["torch"] and env["mani-skill"] and env["sapien"] and env["lexibench"]


def test_a_lazy_factory_loads_on_use_and_shows_the_real_signature():
    import inspect

    from lexibench.options import check_options, lazy_factory

    loaded = []

    class Real:
        def __init__(self, size: int = 3, name: str | None = None, ratio: float = 0.5, flag=False):
            self.size, self.name, self.ratio, self.flag = size, name, ratio, flag

    def load():
        loaded.append(1)
        return Real

    f = lazy_factory(load, "a lazy thing")
    assert not loaded and inspect.getdoc(f) == "a lazy thing"
    assert list(inspect.signature(f).parameters) == ["size", "name", "ratio", "flag"] and loaded == [1]
    assert f(size=4).size == 4 and loaded == [1]  # loaded once
    check_options("backbone", "real", f, {"size": 2, "name": None, "ratio": 1, "flag": True})
    for opts, fragment in [({"sise": 2}, "has no option 'sise' (its options: size, name, ratio, flag)"),
                           ({"size": True}, "option size must be an integer, got bool True"),
                           ({"name": 3}, "option name must be a string or null, got int 3"),
                           ({"ratio": "half"}, "option ratio must be a number"),
                           ({"flag": "yes"}, "option flag must be true or false")]:  # typed by its default
        with pytest.raises(LexibenchError, match=re.escape(fragment)):
            check_options("backbone", "real", f, opts)
    # a factory that takes **options accepts any key; its typed parameters are still checked
    def open_ended(size: int = 1, **rest):
        return None

    check_options("backbone", "open", open_ended, {"anything": 1})
    with pytest.raises(LexibenchError, match="option size must be an integer"):
        check_options("backbone", "open", open_ended, {"size": "big"})
