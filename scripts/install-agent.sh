#!/usr/bin/env bash
# Install the Flotilla boat agent on a Raspberry Pi (Debian 12 / Raspberry Pi OS bookworm, systemd 252).
# Idempotent: re-running upgrades the package and the unit, and never overwrites an existing
# /etc/flotilla/agent.toml. Run as root from a checkout:  sudo scripts/install-agent.sh
# Environment: PREFIX (default /opt/flotilla), PYTHON (default python3), NO_START=1 to skip enabling.
set -euo pipefail

SRC="$(cd "$(dirname "$0")/.." && pwd)"
PREFIX="${PREFIX:-/opt/flotilla}"
PYTHON="${PYTHON:-python3}"
UNIT=/etc/systemd/system/flotilla-agent.service

if [ "$(id -u)" -ne 0 ]; then
    echo "install-agent.sh: run as root (sudo)" >&2
    exit 2
fi

# A system user without a home or shell; dialout gives it the serial devices.
if ! getent group flotilla >/dev/null; then
    groupadd --system flotilla
fi
if ! id -u flotilla >/dev/null 2>&1; then
    useradd --system --gid flotilla --groups dialout --home-dir /var/lib/flotilla --no-create-home \
        --shell /usr/sbin/nologin flotilla
else
    usermod --append --groups dialout flotilla
fi

# The venv under $PREFIX, owned by root (the service cannot modify its own code).
install -d -m 0755 "$PREFIX"
if [ ! -x "$PREFIX/venv/bin/python" ]; then
    "$PYTHON" -m venv "$PREFIX/venv"
fi
"$PREFIX/venv/bin/python" -m pip install --quiet --upgrade pip
"$PREFIX/venv/bin/python" -m pip install --quiet --upgrade "$SRC"

# Unit, docs and the example config (the live config is never overwritten).
install -d -m 0755 "$PREFIX/systemd"
install -m 0644 "$SRC/systemd/README.md" "$PREFIX/systemd/README.md"
install -m 0644 "$SRC/systemd/flotilla-agent.service" "$UNIT"
install -d -m 0755 /etc/flotilla
install -m 0644 "$SRC/agent/agent.example.toml" /etc/flotilla/agent.example.toml
if [ ! -e /etc/flotilla/agent.toml ]; then
    install -m 0640 -g flotilla "$SRC/agent/agent.example.toml" /etc/flotilla/agent.toml
    echo "install-agent.sh: created /etc/flotilla/agent.toml from the example: edit it, then" \
        "run: $PREFIX/venv/bin/agent check-config /etc/flotilla/agent.toml"
fi

# Load the USB serial drivers at boot, so DeviceAllow=char-ttyACM/char-ttyUSB groups exist at start.
printf 'cdc_acm\nftdi_sio\ncp210x\n' > /etc/modules-load.d/flotilla.conf

systemctl daemon-reload
if [ "${NO_START:-0}" != 1 ]; then
    if "$PREFIX/venv/bin/agent" check-config /etc/flotilla/agent.toml >/dev/null; then
        systemctl enable --now flotilla-agent.service
        systemctl restart flotilla-agent.service
    else
        echo "install-agent.sh: /etc/flotilla/agent.toml has problems; not starting:" >&2
        "$PREFIX/venv/bin/agent" check-config /etc/flotilla/agent.toml >&2 || true
        systemctl enable flotilla-agent.service
    fi
fi
echo "install-agent.sh: done (journalctl -u flotilla-agent -f to watch)"
