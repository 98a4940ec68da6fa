"""The estimator registry: built-ins, runtime registration and entry-point plugins."""

from __future__ import annotations

import sys
import textwrap

import pytest

from estimators import ARX
from sysid import registry
from sysid.estimator import Estimator


def test_builtin_arx_is_available():
    assert "arx" in registry.available()
    est = registry.create("arx", na=3, nb=2)
    assert isinstance(est, ARX) and est.na == 3
    assert registry.get("ARX") is ARX


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ValueError, match=r"unknown estimator 'narmax'; available: \[.*'arx'.*\]"):
        registry.create("narmax")


def test_unknown_parameter_lists_the_valid_ones():
    with pytest.raises(
        TypeError, match=r"no parameters \['order'\]; valid parameters: \[.*'na', 'nb', 'nk'"
    ):
        registry.create("arx", order=4)


def test_create_checks_values_before_any_fit():
    with pytest.raises(ValueError, match="structure must be one of"):
        registry.create("arx", structure="tri")


class Dummy(ARX):
    pass


def test_runtime_registration(monkeypatch):
    monkeypatch.setattr(registry.ESTIMATORS, "_runtime", {})
    registry.register("dummy", Dummy)
    assert "dummy" in registry.available()
    assert isinstance(registry.create("dummy"), Dummy)
    with pytest.raises(ValueError, match="already registered"):
        registry.register("dummy", Dummy)
    with pytest.raises(ValueError, match="built-in"):
        registry.register("arx", Dummy)
    with pytest.raises(TypeError, match=r"not a sysid\.estimator\.Estimator subclass"):
        registry.register("bad", dict)


def _install_fake_plugin(tmp_path, monkeypatch, module_source: str, ep_name: str = "ridge_arx"):
    """A real installed distribution on sys.path: dist-info metadata plus a module."""
    (tmp_path / "fake_plugin.py").write_text(textwrap.dedent(module_source))
    info = tmp_path / "fake_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        f"[shaketable_sysid.estimators]\n{ep_name} = fake_plugin:Plugin\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "fake_plugin", raising=False)


def test_entry_point_plugin_is_found_and_created(tmp_path, monkeypatch):
    _install_fake_plugin(
        tmp_path,
        monkeypatch,
        """
        from estimators import ARX

        class Plugin(ARX):
            '''A third-party estimator.'''
        """,
    )
    assert "ridge_arx" in registry.available()
    est = registry.create("ridge_arx", na=2)
    assert type(est).__name__ == "Plugin" and est.na == 2


def test_broken_plugin_gives_a_clear_error(tmp_path, monkeypatch):
    _install_fake_plugin(tmp_path, monkeypatch, "raise RuntimeError('oops')\n", "broken")
    with pytest.raises(ImportError, match=r"estimator 'broken' .*failed to import: oops"):
        registry.create("broken")


def test_plugin_that_is_no_estimator(tmp_path, monkeypatch):
    _install_fake_plugin(tmp_path, monkeypatch, "class Plugin:\n    pass\n", "fake")
    with pytest.raises(TypeError, match=r"not a sysid\.estimator\.Estimator subclass"):
        registry.get("fake")


def test_plugin_may_not_shadow_a_builtin(tmp_path, monkeypatch):
    _install_fake_plugin(tmp_path, monkeypatch, "from estimators import ARX as Plugin\n", "arx")
    with pytest.raises(RuntimeError, match="the name of a built-in"):
        registry.available()


def test_estimator_base_is_exported():
    assert issubclass(ARX, Estimator)
