"""The tutorial's code runs as written (the same hook builds its figures for the site)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _hook():
    spec = importlib.util.spec_from_file_location("tutorial_hook", DOCS / "hooks" / "tutorials.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_car_tutorial_runs_and_makes_its_figures(tmp_path):
    hook = _hook()
    ns = hook.run_page(DOCS / "tutorial" / "car_identification.md", tmp_path)
    for name in ("residual_input_correlation.png", "one_step_vs_simulation.png", "tracking.png"):
        assert (tmp_path / "figures" / name).stat().st_size > 1000
    assert ns["by_bic"].best["na"] >= 1
    page = (DOCS / "tutorial" / "car_identification.md").read_text()
    # the printed numbers appear on the built page under the block that printed them
    shown = hook.with_outputs(page, ns["__outputs__"])
    assert "```text\nIOData(N=2000" in shown
    assert shown.count("```python") == page.count("```python")
    for name in ("residual_input_correlation.png", "one_step_vs_simulation.png", "tracking.png"):
        assert f"figures/{name}" in page


def test_every_tutorial_is_run_by_the_hook():
    hook = _hook()
    assert set(hook.TUTORIALS) == {
        str(p.relative_to(DOCS)) for p in (DOCS / "tutorial").glob("*.md")
    }


def test_outputs_follow_their_own_block():
    hook = _hook()
    page = "a\n```python\nprint(1)\n```\nb\n```python\nx = 2\n```\nc\n```python\nprint(3)\n```\n"
    shown = hook.with_outputs(page, ["1\n", "", "3\n"])
    assert shown == (
        "a\n```python\nprint(1)\n```\n\n```text\n1\n```\nb\n```python\nx = 2\n```\n"
        "c\n```python\nprint(3)\n```\n\n```text\n3\n```\n"
    )


@pytest.mark.slow
def test_model_structures_tutorial_runs_and_makes_its_figures(tmp_path):
    """The page's claims are asserts in its blocks: the ARX bias, IV4/OE/BJ consistency,
    OE and N4SID beating ARX on the noisy dual table, the singular delayed-copy inputs."""
    hook = _hook()
    ns = hook.run_page(DOCS / "tutorial" / "model_structures.md", tmp_path)
    names = (
        "bias_frequency_response.png",
        "n4sid_singular_values.png",
        "measured_frequency_response.png",
    )
    page = (DOCS / "tutorial" / "model_structures.md").read_text()
    for name in names:
        assert (tmp_path / "figures" / name).stat().st_size > 1000
        assert f"figures/{name}" in page
    assert ns["errors"]["OE(5,5)"] < ns["errors"]["ARX(5,5)"]


def test_equations_are_drawn_offline_as_svg():
    spec = importlib.util.spec_from_file_location("math_hook", DOCS / "hooks" / "math.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    page = (DOCS / "tutorial" / "car_identification.md").read_text(encoding="utf-8")
    n = page.count("\n$$\n") // 2
    assert n >= 6  # Eqs. 14-16, the regressor, the normal equations, the two predictions
    out = module.convert(page)
    assert out.count('<div class="math"><svg role="img" aria-label=') == n
    assert "\n$$\n" not in out
    assert 'aria-label="\\Phi^{T}\\Phi\\,\\hat{\\theta} = \\Phi^{T} Y' in out
    code = "```python\nx = '$$'\n```\n$$\n\\alpha\n$$\n"
    assert module.convert(code).startswith("```python\nx = '$$'\n```")


def test_the_plugin_guide_lists_what_the_registry_holds_with_the_example_plugin():
    """The guide's ``registry.available()`` comment: the built-ins and the example's two."""
    import ast
    import re

    from sysid import registry
    from sysid.study.config import tomllib

    text = (DOCS / "plugins.md").read_text()
    start = text.index("registry.available()")
    listing = re.findall(r"#\s*(\[?[^\n]*)", text[start : text.index("est = registry.create")])
    shown = ast.literal_eval("".join(part.strip() for part in listing))
    manifest = DOCS.parent / "examples" / "sysid-example-plugin" / "pyproject.toml"
    plugin = tomllib.loads(manifest.read_text())
    theirs = plugin["project"]["entry-points"]["shaketable_sysid.estimators"]
    assert shown == sorted({*registry.ESTIMATORS.builtin(), *theirs})


def test_the_example_plugin_readme_names_the_orders_the_guide_does():
    """The README's study tables are the guide's, whose FIR order the paper data accept."""
    import re

    readme = DOCS.parent / "examples" / "sysid-example-plugin" / "README.md"
    blocks = [re.findall(r"```toml\n(.*?)```", p.read_text(), re.S)
              for p in (readme, DOCS / "plugins.md")]  # fmt: skip
    theirs = [b for b in blocks[0] if "[estimators.fir]" in b]
    assert theirs and theirs[0] in blocks[1]
    assert re.search(r"nb = (\d+)", theirs[0].split("[estimators.fir]")[1]).group(1) == "5"


def test_drive_signal_tutorial_runs_and_the_iteration_improves_on_the_inverse(tmp_path):
    hook = _hook()
    ns = hook.run_page(DOCS / "tutorial" / "drive_signals.md", tmp_path)
    for name in ("drive_iteration_errors.png", "drive_first_and_last.png"):
        assert (tmp_path / "figures" / name).stat().st_size > 1000
    result = ns["result"]
    assert len(result.iterations) == 6
    assert (result.errors_db[-1] < result.errors_db[0]).all()  # the corrections help
    assert (result.errors_db[-1] < -30.0).all()
    outputs = "".join(ns["__outputs__"])
    assert "ARX from white noise: best" in outputs and "ARX from travelling wave: best" in outputs


@pytest.mark.slow
def test_modal_tutorial_runs_and_its_claims_hold(tmp_path):
    """The page's claims are asserts in its blocks: the three true modes kept by the rule,
    the close modes told apart by their shapes, the intervals, damage told from noise."""
    hook = _hook()
    ns = hook.run_page(DOCS / "tutorial" / "modal_analysis.md", tmp_path)
    assert (tmp_path / "figures" / "modal_stabilisation.png").stat().st_size > 1000
    assert len(ns["true"]) == 3
