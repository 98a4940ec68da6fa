"""Compiled kernels are compiled before a timed fit: no fit time includes compilation."""

from __future__ import annotations

import time

from sysid.study import execution, expand, load_config


def test_compilation_is_not_in_the_fit_time(mini_study, monkeypatch):
    from estimators.rls import RLS

    calls = []
    real_warm_up = RLS.warm_up

    def slow_warm_up(n_inputs=2, n_outputs=2):
        calls.append((n_inputs, n_outputs))
        time.sleep(0.6)  # stands for numba compiling on a fresh install
        return 0.6 + real_warm_up(n_inputs, n_outputs)

    monkeypatch.setattr(RLS, "warm_up", staticmethod(slow_warm_up))
    monkeypatch.setattr(execution, "_WARM", {})
    path = mini_study("warm", extra='[estimators.rls]\ntype = "rls"\nna = 2\nnb = 2\n')
    spec = next(s for s in expand(load_config(path)) if s.name == "rls")
    first = execution.execute(spec)
    second = execution.execute(spec)
    assert calls == [(2, 2)]  # once per process
    assert first.record.compile_seconds >= 0.6 and second.record.compile_seconds == 0.0
    assert first.fit_seconds < 0.5


def test_an_order_search_warms_the_estimator_it_searches():
    from estimators.order_search import OrderSearch
    from estimators.rls import RLS

    assert OrderSearch("rls").kernel_classes() == [OrderSearch, RLS]
    assert RLS().kernel_classes() == [RLS]
