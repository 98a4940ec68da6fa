"""A report's set-up text states the study it reports, never the paper study's settings.

A user's study reported as the ``paper`` part (``sysid report --part paper``,
``sysid reproduce --config``) carries the part's section; the section's set-up
lines come from the reported study's runs: its sampling and its waves.
"""

from __future__ import annotations

import re

from plants.paper import seed_section
from sysid.report import compute_report
from sysid.report.text import setup_lines
from sysid.study import load_config, run_study

#: What the seed says of its sampling (the paper study explains its own choice with it).
SEED_STATEMENT = "(dt = 0.02 s and 40 s, yet 4000 points split 2000 + 2000)"


def test_a_user_study_reported_as_the_paper_part_states_its_own_sampling(tmp_path, mini_study):
    path = mini_study("mine", replace=[("duration = 10.0", "duration = 8.0\ndelay = 0.1")])
    store = tmp_path / "mine.sqlite"
    run_study(load_config(path), store, progress=False)
    report = compute_report(store, name="paper_reproduction")
    section = seed_section(report)
    assert section is not None
    text = "\n".join(setup_lines(report, [section]))
    assert "* sampling: dt = 0.01 s, 8 s per wave, split at 0.5;" in text
    assert "dt = 0.01 s, 8 s and the split at the half are the settings used" in text
    # 40 s is said only as the seed's own statement, never as this study's setting
    assert text.count(SEED_STATEMENT) == 1
    assert not re.search(r"\b40 s\b", text.replace(SEED_STATEMENT, ""))
    # the study has El Centro only: no stand-in for the seed's Wenchuan or Taft records
    assert "Wenchuan" not in text and "Taft" not in text
    # the caveat names the delay the study's protocol trained with, not the paper's 0.05 s
    assert "reference delayed 0.1 s" in section.text[0]
