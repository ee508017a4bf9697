"""The systemd unit: ``systemd-analyze verify`` prints nothing, and the security exposure stays low."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

UNIT = Path(__file__).parents[2] / "systemd" / "flotilla-agent.service"
ANALYZE = shutil.which("systemd-analyze")
pytestmark = pytest.mark.skipif(
    ANALYZE is None, reason="systemd-analyze missing: apt-get install -y systemd (done by .ci/run)"
)
# The hardened unit rates 1.7 on systemd 252 ("OK"); the bare unit rates 9.6. 20 (= 2.0 on the printed
# scale) leaves room for scoring changes across systemd versions, but dropping any one of the big
# settings (ProtectSystem, the system-call filter, the capability bounding set, ...) fails the test.
SECURITY_THRESHOLD = 20


def local_copy(tmp_path: Path, text: str | None = None) -> Path:
    """The unit with ExecStart pointing at this venv's ``agent`` script (verify needs it to exist)."""
    agent = Path(sys.executable).with_name("agent")
    assert agent.exists(), agent
    lines = (UNIT.read_text() if text is None else text).splitlines()
    out = [
        f"ExecStart={agent} run --config /etc/flotilla/agent.toml" if l.startswith("ExecStart=") else l
        for l in lines
    ]
    path = tmp_path / UNIT.name
    path.write_text("\n".join(out) + "\n")
    return path


def analyze(*args: str) -> subprocess.CompletedProcess[str]:
    """Run systemd-analyze."""
    assert ANALYZE is not None
    return subprocess.run([ANALYZE, *args], check=False, capture_output=True, text=True, timeout=120)


def test_unit_verifies_without_any_output(tmp_path: Path) -> None:
    """verify exits 0 even on parse errors, so any output at all is a failure."""
    result = analyze("verify", str(local_copy(tmp_path)))
    assert result.returncode == 0 and result.stdout + result.stderr == ""


def test_verify_check_catches_a_bad_setting(tmp_path: Path) -> None:
    """The check above is not vacuous: a typo and a trailing comment both produce output."""
    text = (
        UNIT.read_text()
        .replace("Type=notify", "Type=notfy")
        .replace("Restart=always", "Restart=always # trailing comment")
    )
    result = analyze("verify", str(local_copy(tmp_path, text)))
    assert "notfy" in result.stderr and "trailing" in result.stderr


def test_unit_settings() -> None:
    """The settings the issue asks for are present, and every comment is on its own line."""
    lines = UNIT.read_text().splitlines()
    for wanted in (
        "Type=notify",
        "Restart=always",
        "User=flotilla",
        "SupplementaryGroups=dialout",
        "StateDirectory=flotilla",
        "LogsDirectory=flotilla",
        "ConfigurationDirectory=flotilla",
        "NoNewPrivileges=yes",
        "ProtectSystem=strict",
        "ProtectHome=yes",
        "PrivateTmp=yes",
        "DeviceAllow=char-ttyACM rw",
        "DeviceAllow=char-ttyUSB rw",
        "ExecStart=/opt/flotilla/venv/bin/agent run --config /etc/flotilla/agent.toml",
    ):
        assert wanted in lines, wanted
    assert any(line.startswith("WatchdogSec=") for line in lines)
    assert not [line for line in lines if "#" in line and not line.startswith("#")]


def test_security_exposure_is_under_threshold(tmp_path: Path) -> None:
    """systemd-analyze security --offline rates the unit at or under the threshold (and the check
    fails a unit without hardening)."""
    unit = local_copy(tmp_path)
    result = analyze("security", "--offline=yes", f"--threshold={SECURITY_THRESHOLD}", str(unit))
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr
    assert "Overall exposure level" in result.stdout
    bare = "\n".join(
        l
        for l in UNIT.read_text().splitlines()
        if l.startswith(("[", "Description", "Type", "ExecStart", "User", "Group", "Restart", "WantedBy"))
    )
    (tmp_path / "bare").mkdir()
    weak = local_copy(tmp_path / "bare", bare)
    result = analyze("security", "--offline=yes", f"--threshold={SECURITY_THRESHOLD}", str(weak))
    assert result.returncode != 0
