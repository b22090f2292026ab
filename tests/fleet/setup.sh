#!/usr/bin/env bash
# What the fleet tests need (--features fleet-tests), each installed only
# when missing:
# - tests/fleet_record.rs: InfluxDB 1.x (Debian's `influxdb`, whose
#   `influxd` the test starts by hand on a temp folder and free loopback
#   ports). The package's own service is kept from starting (and
#   disabled): it would listen on 0.0.0.0:8086, a port this machine did
#   not have open before.
# - tests/fleet_serve.rs: Debian's `chromium` and `playwright-core` from
#   npm in .cache/node (no browser download: it drives /usr/bin/chromium).
# Debian packages need root.
set -euo pipefail
cd "$(dirname "$0")/../.."

PLAYWRIGHT_CORE_VERSION=1.66.1
if [[ ! -d .cache/node/node_modules/playwright-core ]]; then
    mkdir -p .cache/node
    npm install --silent --no-audit --no-fund --prefix .cache/node "playwright-core@$PLAYWRIGHT_CORE_VERSION" >/dev/null
fi
missing=()
command -v influxd >/dev/null || missing+=(influxdb)
[[ -x /usr/bin/chromium ]] || missing+=(chromium)
if [[ ${#missing[@]} == 0 ]]; then
    exit 0
fi
if [[ $(id -u) != 0 ]]; then
    echo "tests/fleet/setup.sh: ${missing[*]} missing; run this as root to install them (Debian packages)" >&2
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
DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}" >/dev/null \
    || { apt-get update >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}" >/dev/null; }
if command -v systemctl >/dev/null && [[ -d /run/systemd/system ]]; then
    systemctl disable --now influxdb >/dev/null 2>&1 || true
fi
command -v influxd >/dev/null && [[ -x /usr/bin/chromium ]]
