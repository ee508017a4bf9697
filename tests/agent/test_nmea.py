"""Pure NMEA depth parsing: good DBT/DPT/DBS, offsets, and every kind of bad line."""

from __future__ import annotations

import pytest

from agent.nmea import METRES_PER_FOOT, parse_line, split_sentences
from sitl import nmea as sim


def line(text: str) -> bytes:
    """A sentence as received, without CR LF."""
    return text.encode("ascii").rstrip(b"\r\n")


def test_dbt_adds_the_configured_offset() -> None:
    """DBT is below the transducer: the configured offset is added, the raw depth kept."""
    parsed = parse_line(line(sim.dbt(10.0)), offset_m=0.4)
    assert parsed.kind == "good" and parsed.depth is not None
    assert parsed.depth.sentence == "DBT" and parsed.depth.talker == "SD"
    assert parsed.depth.raw_depth_m == pytest.approx(10.0)
    assert parsed.depth.depth_m == pytest.approx(10.4)


def test_dpt_uses_its_own_offset_field_when_present() -> None:
    """DPT's offset field wins over the configured offset; without it the configured one is used."""
    own = parse_line(line(sim.dpt(9.5, 0.5)), offset_m=2.0)
    assert own.kind == "good" and own.depth is not None and own.depth.depth_m == pytest.approx(10.0)
    keel = parse_line(line(sim.sentence("SDDPT,9.50,-1.20")), offset_m=2.0)
    assert keel.depth is not None and keel.depth.depth_m == pytest.approx(8.3)
    empty = parse_line(line(sim.sentence("SDDPT,9.50,,100")), offset_m=0.3)
    assert empty.depth is not None and empty.depth.depth_m == pytest.approx(9.8)


def test_dbs_is_not_offset_and_falls_back_to_feet() -> None:
    """DBS is below the surface (no offset); a feet-only sentence is converted."""
    metres = parse_line(line(sim.sentence("SDDBS,41.0,f,12.50,M,6.8,F")), offset_m=0.4)
    assert metres.depth is not None and metres.depth.depth_m == pytest.approx(12.5)
    feet = parse_line(line(sim.sentence("SDDBS,10.0,f,,M,,F")))
    assert feet.depth is not None and feet.depth.depth_m == pytest.approx(10 * METRES_PER_FOOT)


@pytest.mark.parametrize(
    ("raw", "kind"),
    [
        (b"$SDDBT,32.8,f,10.00,M,5.5,F*00", "bad_checksum"),
        (b"$SDDBT,32.8,f,10.0", "truncated"),
        (b"$SD", "truncated"),
        (b"\x00\xff\x13\xfe$%", "garbage"),
        (b"\x7f\x01ABC", "garbage"),
        (b"hello world", "garbage"),
        (b"$SDDBT,1*ZZ", "garbage"),
        (line(sim.mtw(14.2)), "unknown"),
        (line(sim.sentence("PGRME,1.0,M")), "unknown"),
        (line(sim.sentence("SDDBT,,f,,M,,F")), "no_depth"),
        (line(sim.sentence("SDDBT,abc,f,x,M,,F")), "garbage"),
        (line(sim.sentence("SDDBT,,f,-3.0,M,,F")), "garbage"),
        (b"", "garbage"),
    ],
)
def test_bad_lines_are_classified_not_raised(raw: bytes, kind: str) -> None:
    """Every bad line gets its kind and a reason; nothing raises."""
    parsed = parse_line(raw)
    assert parsed.kind == kind and parsed.depth is None and parsed.reason


def test_noise_glued_before_a_sentence_is_split_off() -> None:
    """Binary noise with no line end of its own does not hide the sentence after it."""
    pieces = split_sentences(b"\x00\xfe junk$SD" + line(sim.dbt(5.0)))
    assert [parse_line(p).kind for p in pieces] == ["garbage", "truncated", "good"]
    assert split_sentences(b"") == []
    assert split_sentences(line(sim.dbt(5.0))) == [line(sim.dbt(5.0))]
