#!/usr/bin/env bash
# What tests/fleet_record.rs needs: InfluxDB 1.x (Debian's `influxdb`,
# whose `influxd` the test starts by hand on a temp folder and free
# loopback ports). Installed only when missing, as root. The package's own
# service is kept from starting (and disabled): it would listen on
# 0.0.0.0:8086, a port this machine did not have open before.
set -euo pipefail

if command -v influxd >/dev/null; then
    exit 0
fi
if [[ $(id -u) != 0 ]]; then
    echo "tests/fleet/setup.sh: influxd is missing; run this as root to install Debian's influxdb" >&2
    exit 2
fi
policy=/usr/sbin/policy-rc.d
made_policy=0
if [[ ! -e $policy ]]; then
    # 101: "action not allowed": the package installs but its service stays down.
    printf '#!/bin/sh\nexit 101\n' >"$policy"
    chmod +x "$policy"
    made_policy=1
fi
trap 'if [[ $made_policy == 1 ]]; then rm -f "$policy"; fi' EXIT
DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends influxdb >/dev/null \
    || { apt-get update >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends influxdb >/dev/null; }
if command -v systemctl >/dev/null && [[ -d /run/systemd/system ]]; then
    systemctl disable --now influxdb >/dev/null 2>&1 || true
fi
command -v influxd >/dev/null
