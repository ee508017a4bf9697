"""shore logs pull: real boat processes (BoatComms + LogServer) on loopback, a shore router, the puller.

Boats run ``tests/agent/log_boat.py`` as separate processes connected to a router session owned by the
test; the puller joins that router as a client (in-process for byte counts, or the real ``shore`` CLI
when it is killed mid-transfer), except the CLI test, where ``shore logs pull`` is itself the router.
"""

from __future__ import annotations

import hashlib
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh

from common.zenoh_config import build_config
from shore.logs import LogClient, pull
from tests.comms_helpers import FLEET, REPO, endpoint, make_keys, stop, wait_for

pytestmark = pytest.mark.timeout(120)
HEADER = b"time_utc,lat,lon,depth_m,sentence,pass_id\n"


def rows(n: int, seed: int) -> bytes:
    rng = random.Random(seed)
    return HEADER + b"".join(
        f"2026-05-09T07:{i // 600 % 60:02d}:{i // 10 % 60:02d}.{i % 10}00Z,41.{rng.randrange(10**7):07d},"
        f"2.{rng.randrange(10**7):07d},{rng.uniform(3, 12):.3f},DPT,{i // 500}\n".encode()
        for i in range(n)
    )


def start_log_boat(boat: str, connect: str, tmp: Path, log_dir: Path, *extra: str) -> subprocess.Popen[str]:
    _, pub = make_keys(tmp) if not (tmp / "shore.pub").exists() else (None, tmp / "shore.pub")
    cmd = [
        sys.executable,
        "-m",
        "tests.agent.log_boat",
        "--fleet",
        FLEET,
        "--boat",
        boat,
        "--connect",
        connect,
    ]
    cmd += ["--key", str(pub), "--state", str(tmp / f"state-{boat}"), "--log-dir", str(log_dir), *extra]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture
def fleet(tmp_path: Path) -> Iterator[dict[str, Any]]:
    """A router on a free port, a puller client session, and ``boat(name, files, *args)`` to start boats."""
    ep = endpoint()
    router = zenoh.open(build_config("router", listen=[ep]))
    session = zenoh.open(build_config("client", connect=[ep]))
    client = LogClient(session, FLEET, timeout_s=10.0)
    procs: list[subprocess.Popen[str]] = []

    def boat(name: str, files: dict[str, bytes], *extra: str) -> Path:
        d = tmp_path / "boats" / name
        d.mkdir(parents=True)
        for fn, data in files.items():
            (d / fn).write_bytes(data)
        procs.append(start_log_boat(name, ep, tmp_path, d, *extra))
        assert wait_for(lambda: name in client.alive(0.5), 15), "boat did not come up"
        return d

    try:
        yield {"ep": ep, "client": client, "boat": boat, "out": tmp_path / "logs", "procs": procs}
    finally:
        for p in procs:
            stop(p)
        session.close()
        router.close()


def sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_full_pull_two_boats_verified_then_nothing_new(fleet: dict[str, Any]) -> None:
    """Two boats, three files: a full pull matches byte for byte; the second pull transfers 0 bytes."""
    a = fleet["boat"]("boat1", {"sonar-20260508.csv": rows(20000, 1), "sonar-20260509.csv": rows(3000, 2)})
    b = fleet["boat"]("boat2", {"sonar-20260509.csv": rows(5000, 3), "nmea-20260509.log": b"x\n" * 10})
    out: Path = fleet["out"]
    s1 = pull(fleet["client"], ["boat1", "boat2"], out, wait_s=5)
    assert not s1.missing and not s1.failed and s1.files_fetched == 3  # nmea not asked for
    for d, boat in ((a, "boat1"), (b, "boat2")):
        for f in d.glob("sonar-*.csv"):
            assert sha(out / boat / f.name) == sha(f)
    assert s1.bytes_fetched == sum(f.stat().st_size for d in (a, b) for f in d.glob("sonar-*.csv"))
    assert not list(out.rglob(".*.part"))
    s2 = pull(fleet["client"], ["boat1", "boat2"], out, wait_s=5, kinds=("sonar",))
    assert s2.bytes_fetched == 0 and s2.files_fetched == 0 and s2.files_current == 3
    rate = s1.bytes_fetched / s1.seconds / 1e6
    print(f"loopback pull: {s1.bytes_fetched} B in {s1.seconds:.2f} s = {rate:.1f} MB/s")


def test_growing_log_fetched_to_last_complete_line_then_the_rest(fleet: dict[str, Any]) -> None:
    """A boat's writer appends rows in two halves; each pull ends on a complete line, later pulls append
    only the new bytes (resume from the verified local prefix), and the last one equals the boat's file."""
    base = rows(2000, 4)
    d = fleet["boat"]("boat1", {"sonar-20260509.csv": base}, "--grow-lines", "300", "--grow-period", "0.01")
    out: Path = fleet["out"] / "boat1" / "sonar-20260509.csv"
    sizes = []
    for _ in range(4):
        s = pull(fleet["client"], ["boat1"], fleet["out"], wait_s=5)
        assert not s.failed
        local = out.read_bytes()
        assert local.endswith(b"\n") and d.joinpath(out.name).read_bytes().startswith(local)
        assert s.bytes_resumed == (sizes[-1] if sizes and s.bytes_fetched else s.bytes_resumed)
        sizes.append(len(local))
        time.sleep(0.5)
    proc = fleet["procs"][0]
    assert proc.stdout is not None and proc.stdout.readline().strip() == "STARTED"
    assert proc.stdout.readline().strip() == "GROWN"
    before = out.stat().st_size
    s = pull(fleet["client"], ["boat1"], fleet["out"], wait_s=5)
    assert out.read_bytes() == d.joinpath(out.name).read_bytes()
    assert s.bytes_fetched == out.stat().st_size - before and s.bytes_resumed == before
    assert sizes == sorted(sizes) and sizes[0] >= len(base)


def test_killed_pull_resumes_without_refetching(fleet: dict[str, Any], tmp_path: Path) -> None:
    """``shore logs pull`` (a real process, 64 KiB chunks) is SIGKILLed mid-file; the next pull keeps the
    verified ``.part`` and fetches only the remainder (at most one chunk again)."""
    data = rows(250000, 5)  # ~16 MB
    fleet["boat"]("boat1", {"sonar-20260509.csv": data})
    out: Path = fleet["out"]
    part = out / "boat1" / ".sonar-20260509.csv.part"
    (tmp_path / "fleet.toml").write_text(f'fleet = "{FLEET}"\n')
    cmd = [sys.executable, "-m", "shore.cli", "logs", "pull", "--fleet", "1", "-o", str(out)]
    cmd += ["--config", str(tmp_path / "fleet.toml")]
    cmd += ["--connect", fleet["ep"], "--chunk-kib", "64", "--quiet"]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    p = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_for(lambda: part.exists() and part.stat().st_size > 2_000_000, 30, 0.005)
        os.kill(p.pid, signal.SIGKILL)
    finally:
        p.wait(10)
    kept = part.stat().st_size
    assert 0 < kept < len(data) and not (out / "boat1" / "sonar-20260509.csv").exists()
    s = pull(fleet["client"], ["boat1"], out, wait_s=5, chunk_bytes=64 * 1024)
    assert s.bytes_resumed == kept and s.bytes_fetched == len(data) - kept
    assert (out / "boat1" / "sonar-20260509.csv").read_bytes() == data and not part.exists()


def test_corrupt_local_prefix_refetched(fleet: dict[str, Any]) -> None:
    """A local file whose prefix differs from the boat's is fetched again from byte 0 and verified."""
    data = rows(3000, 6)
    fleet["boat"]("boat1", {"sonar-20260509.csv": data})
    local = fleet["out"] / "boat1" / "sonar-20260509.csv"
    local.parent.mkdir(parents=True)
    local.write_bytes(b"X" + data[1:1000])
    s = pull(fleet["client"], ["boat1"], fleet["out"], wait_s=5)
    assert s.bytes_resumed == 0 and s.bytes_fetched == len(data) and local.read_bytes() == data


def run_shore(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run(
        [sys.executable, "-m", "shore.cli", *args],
        check=False,
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=90,
    )


def test_cli_as_router_pulls_boat_and_reports_missing_one(tmp_path: Path) -> None:
    """``shore logs pull`` listens as the router; boat1 connects and is pulled, boat2 never comes: exit 3."""
    ep = endpoint()
    d = tmp_path / "boat1logs"
    d.mkdir()
    (d / "sonar-20260509.csv").write_bytes(rows(1000, 7))
    fleet_toml = tmp_path / "fleet.toml"
    fleet_toml.write_text(f'fleet = "{FLEET}"\n[zenoh]\nlisten = ["{ep}"]\n')
    boat = start_log_boat("boat1", ep, tmp_path, d)
    try:
        out = tmp_path / "logs"
        r = run_shore(
            "logs", "pull", "--fleet", "1", "--config", str(fleet_toml), "-o", str(out), "--wait", "20"
        )
        assert r.returncode == 0, r.stderr + r.stdout
        assert "1/1 boats: 1 files fetched" in r.stdout
        assert sha(out / "boat1" / "sonar-20260509.csv") == sha(d / "sonar-20260509.csv")
        r = run_shore(
            "logs", "pull", "--fleet", "2", "--config", str(fleet_toml), "-o", str(out), "--wait", "8"
        )
        assert r.returncode == 3 and "0 files fetched, 1 up to date" in r.stdout
        assert "boat2: not connected" in r.stdout
    finally:
        stop(boat)


@pytest.mark.parametrize(
    "args",
    [
        ["--fleet", "0", "-o", "x"],
        ["--fleet", "1", "-o", "x", "--chunk-kib", "0"],
        ["--fleet", "1", "-o", "x", "--boat", "nosuch"],
        ["--fleet", "1", "-o", "x", "--config", "/nonexistent/fleet.toml"],
        ["--fleet", "1", "-o", "x", "--connect", "bogus"],
    ],
)
def test_bad_input_one_line_exit_2(args: list[str]) -> None:
    """Bad arguments print one ``shore: error:`` line and exit 2."""
    r = run_shore("logs", "pull", *args, "--wait", "0")
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("shore: error:") and len(r.stderr.strip().splitlines()) == 1
