"""Pinned numerics: the environment a study's command starts itself again with."""

from __future__ import annotations

import sys

import pytest

from sysid import numerics


def test_the_pinned_environment_overrides_a_kernel_the_user_chose():
    env = numerics.pinned_environment({"OPENBLAS_CORETYPE": "Sandybridge", "HOME": "/h"})
    assert env["OPENBLAS_CORETYPE"] == "Haswell"
    assert env["HOME"] == "/h"
    assert env[numerics.MARKER] == "pinned"
    assert all(env[k] == v for k, v in numerics.PINNED.items())


def test_a_command_starts_itself_again_pinned_and_only_once(monkeypatch):
    calls = []
    monkeypatch.setattr(numerics.os, "execve", lambda *a: calls.append(a))
    monkeypatch.setattr(numerics, "unsupported", lambda: None)
    monkeypatch.setenv(numerics.MARKER, "")  # restored at teardown, whatever is set here
    monkeypatch.delenv(numerics.MARKER)
    numerics.ensure_pinned(["study", "run", "paper.toml"])
    ((path, argv, env),) = calls
    assert path == sys.executable
    assert argv == [sys.executable, "-m", "sysid.cli", "study", "run", "paper.toml"]
    assert env[numerics.MARKER] == "pinned" and env["ATEN_CPU_CAPABILITY"] == "avx2"
    for key, value in env.items():  # the started process: pinned already, so it runs
        monkeypatch.setenv(key, value)
    numerics.ensure_pinned(["study", "run", "paper.toml"])
    assert len(calls) == 1
    assert numerics.describe().startswith("pinned: x86-64-v3")


def test_a_machine_that_cannot_pin_runs_natively_and_says_why(monkeypatch, capsys):
    monkeypatch.setattr(numerics.os, "execve", lambda *a: pytest.fail("started again"))
    monkeypatch.setattr(numerics, "unsupported", lambda: "the processor is arm64, not x86-64")
    monkeypatch.setenv(numerics.MARKER, "")  # restored at teardown, whatever is set here
    monkeypatch.delenv(numerics.MARKER)
    numerics.ensure_pinned(["reproduce"])
    assert "numerics: native (the processor is arm64" in capsys.readouterr().err
    assert numerics.describe().startswith("native: the processor is arm64, not x86-64")


def test_a_pinned_marker_with_an_edited_environment_is_not_pinned(monkeypatch):
    for key, value in numerics.pinned_environment({}).items():
        monkeypatch.setenv(key, value)
    monkeypatch.setenv("OPENBLAS_CORETYPE", "SkylakeX")
    assert numerics.describe() == "native"


def test_what_the_machine_lacks_is_named(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nflags\t\t: fpu sse2 avx fma\n")
    assert numerics.unsupported("x86_64", cpuinfo) == "the processor lacks AVX2"
    cpuinfo.write_text("flags\t\t: fpu sse2 avx avx2 fma\n")
    assert numerics.unsupported("x86_64", cpuinfo) is None
    assert numerics.unsupported("aarch64", cpuinfo) == "the processor is aarch64, not x86-64"
    assert "cannot be read" in str(numerics.unsupported("AMD64", tmp_path / "absent"))
