"""Behaviour pinned across refactors: the recorded episodes replay bit for bit (OMPL backend,
selected with ``rrt_backend="ompl"``)."""

from __future__ import annotations

import json

from regression_episodes import DATA, record


def test_recorded_episodes_replay_exactly() -> None:
    expected = json.loads(DATA.read_text())
    got = json.loads(json.dumps(record({"rrt_backend": "ompl"})))
    assert len(got) == len(expected)
    for g, e in zip(got, expected, strict=True):
        assert g == e, f"episode {e['case']} changed"
