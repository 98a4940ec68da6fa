"""The report's first screen: its findings come from the rules, and what no test decides is said."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binom

from sysid.report import headline
from sysid.report.model import ReportTables
from sysid.report.ranking import BestCell
from sysid.report.uncertainty import sign_test_reach


def _tables(cells: dict[tuple[str, str], list[BestCell]]) -> ReportTables:
    rows = [
        {"plant": p, "protocol": "q", "noise": n, "seed": c[0], "designed": c[1]}
        for (p, n), c in cells.items()
    ]
    empty = pd.DataFrame()
    return ReportTables(best=pd.DataFrame(rows), relation=empty, noise=empty, orders=empty)


TESTED = BestCell("oe", -31.0, -32.0, -30.0, ("bj",), draws=6, tested=True, others=2)
ONE_FIT = BestCell("arx", -80.0, draws=1, others=1, untested=("oe",))
PART = BestCell("n4sid", -29.0, tied=("oe",), draws=2, others=2, untested=("lstm",))


def test_the_untested_cells_are_counted_by_reason():
    tables = _tables({("a", "none"): [ONE_FIT, ONE_FIT], ("a", "30 dB"): [TESTED, PART]})
    text = headline.untested_cells(tables.best, ["seed", "designed"])
    assert "2 of 4 cells of the best table are *not tested*" in text
    assert "in 1 more the test decides some comparisons" in text and "; 1 are decided" in text
    assert f"when one is the lower in {sign_test_reach(6):.0%} of draws" in text


def test_the_first_screen_takes_the_rules_sentences_whole():
    tables = _tables({("a", "none"): [ONE_FIT, ONE_FIT], ("a", "30 dB"): [TESTED, PART]})
    groups = {
        "cause": ["On the a plant the loss comes from the relation of the inputs."],
        "networks": ["The best classical model beats the LSTM (20,160 Adam steps per fit)."],
        "replication": ["Trained where the paths cannot be told apart, they replicate worse."],
    }
    lines = headline.findings(tables, groups, "seed", ["seed", "designed"])
    text = "\n".join(lines)
    for sentences in groups.values():
        assert sentences[0] in text
    assert "* **The best at 30 dB SNR** (test `seed`" in text
    assert "  * a plant, `q`: OE -31.0 dB [-32.0, -30.0], tied: BJ" in lines
    assert headline.noisiest(["none", "40 dB", "30 dB"]) == "30 dB"
    assert headline.noisiest(["none"]) == "none" and headline.noisiest([]) is None


@pytest.mark.parametrize("n", [6, 8, 12])
def test_the_reach_of_the_sign_test_is_its_power(n):
    """At the share it states, the exact power of the two-sided sign test is the stated 80 %."""
    q = sign_test_reach(n)
    k = next(k for k in range(n + 1) if 2 * k > n and 2 * binom.sf(k - 1, n, 0.5) < 0.05)
    assert binom.sf(k - 1, n, q) == pytest.approx(0.8, abs=1e-6)
    assert sign_test_reach(5) == 1.0  # no outcome of five draws reaches 5 %
    assert np.isclose(sign_test_reach(6) ** 6, 0.8)
