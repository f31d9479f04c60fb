"""The bench's roofline program (elgen/bench/sim2_hand.c, Simulation 2 written by hand) is the same computation
as elgen's generated path: the same events, step for step, and the same final state, bit for bit."""
from __future__ import annotations

import numpy as np

import elgen
from conftest import PAPER
from elgen.bench.roofline import load_hand, run_hand


def test_hand_written_sim2_gives_elgens_events_and_state(tmp_path):
    f, _dll = load_hand(tmp_path)
    hand = run_hand(f, t_end=3.0)
    res = elgen.simulate(PAPER / "sim2_directed.toml", t_end=3.0)
    ev = [(int(a), int(s)) for a, s in zip(res.events_agent, res.events_step)]
    assert len(ev) > 60 and hand["events"] == ev
    assert np.array_equal(hand["x_final"], res.x_final[:, :4])
