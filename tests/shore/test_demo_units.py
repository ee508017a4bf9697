"""Pure parts of ``shore demo``: the fault grammar, track gap filling, acked sonar fixes over restarts."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from shore.demo import FleetLog
from shore.demo_faults import FaultSpecError, parse_fault
from shore.tracks import fill_gaps


@pytest.mark.parametrize(
    ("spec", "name", "boat", "at", "until", "sitl"),
    [
        ("boat2:steering=2.0@120", "steering", 2, 120.0, None, "2:steering=2.0"),
        ("boat1:reboot@60", "reboot", 1, 60.0, None, "1:reboot"),
        ("boat3:sonar=garbage", "sonar", 3, 0.0, None, "3:sonar=garbage"),
        ("boat3:sonar=garbage,0.5@10-50", "sonar", 3, 10.0, 50.0, "3:sonar=garbage,0.5"),
        ("all:current=0.2,90@5", "current", None, 5.0, None, "current=0.2,90"),
        ("link:shore-down@30-90", "shore-down", None, 30.0, 90.0, None),
        ("boat1:agent-kill@45", "agent-kill", 1, 45.0, None, None),
        ("2:sitl-kill@100", "sitl-kill", 2, 100.0, None, None),
        ("boat1:forged@40", "forged", 1, 40.0, None, None),
    ],
)
def test_fault_grammar(
    spec: str, name: str, boat: int | None, at: float, until: float | None, sitl: str | None
) -> None:
    """Each documented form parses to its target, times (simulated s) and, for SITL faults, the sitl spec."""
    f = parse_fault(spec, 3)
    assert (f.name, f.boat, f.at_s, f.until_s) == (name, boat, at, until)
    if sitl is not None:
        assert f.sitl_spec() == sitl
    if f.name == "sonar" and f.until_s is not None:
        assert f.sitl_spec(repair=True) == "3:sonar=ok"


@pytest.mark.parametrize(
    ("spec", "why"),
    [
        ("reboot", "TARGET:NAME"),
        ("boat4:reboot", "boat1..boat3"),
        ("boat1:reboot=3", "no =ARGS"),
        ("boat1:steering=0.5", "factor"),
        ("link:shore-down@30", "@T-T2"),
        ("boat1:reboot@60-90", "no repair"),
        ("boat1:sitl-kill@5-9", "no end"),
        ("boat1:explode@5", "unknown fault"),
        ("boat1:sonar=garbage@50-10", "after the start"),
    ],
)
def test_bad_fault_specs_name_the_fix(spec: str, why: str) -> None:
    """A bad spec raises FaultSpecError (a ValueError: 'shore' exits 2) saying what is accepted."""
    with pytest.raises(FaultSpecError, match=why):
        parse_fault(spec, 3)
    assert issubclass(FaultSpecError, ValueError)


def test_fill_gaps_only_fills_holes() -> None:
    """Sonar positions are added only inside telemetry holes longer than gap_s and after its end."""
    tel = [(0.0, 1, 1), (1.0, 2, 2), (5.0, 3, 3)]
    extra = [(0.5, 9, 9), (2.0, 8, 8), (4.0, 7, 7), (7.5, 6, 6)]
    out = fill_gaps(tel, extra, gap_s=2.0)
    assert [f[0] for f in out] == [0.0, 1.0, 2.0, 4.0, 5.0, 7.5]


def test_acked_fixes_sum_over_agent_restarts() -> None:
    """The sonar counter restarts at 0 with the agent: each run's highest count is kept."""
    log = FleetLog()
    log.telemetry["boat1"] = [
        SimpleNamespace(t=float(i), sonar_fixes=c) for i, c in enumerate([0, 5, 9, 2, 7, 7])
    ]
    assert log.acked_fixes("boat1") == [(2.0, 9), (5.0, 7)]
