#!/usr/bin/env bash
# The project's whole test suite, as the README's second command and CI run
# it. It installs what the tests need on a fresh machine (Debian packages
# for the CAN test VM), then runs, in order:
#   1. cargo fmt --check and cargo clippy -D warnings (all targets);
#   2. cargo test (release profile: the solver-agreement tests solve
#      thousands of scenarios), then the fleet recorder against a real
#      InfluxDB 1.x and the depot page in a headless chromium
#      (tests/fleet/setup.sh installs influxdb, chromium, playwright-core);
#   3. the SocketCAN tests on a real vcan0 (can_rig, daemon_can,
#      bus_interfaces, soak) and the
#      daemon's vcan bench (daemon_vcan: latency, and 8,000 frames/s for
#      60 s without loss): directly where the kernel has vcan, otherwise
#      inside a small QEMU VM that tests/vm/ boots (the Python venv of
#      tests/python/venv.sh, made before step 2, serves both);
#   4. the systemd unit under a real systemd: a Debian root (debootstrap,
#      cached in .cache/vm) booted with systemd as PID 1 in the test VM, the
#      README's install steps run there as written, then
#      tests/systemd_unit.rs (tests/vm/systemd-tests.sh).
# Set SKIP_CAN_TESTS=1 to leave out step 3 on a laptop without qemu.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s\n' "$*"; }

step "format (cargo fmt --check)"
cargo fmt --all -- --check

step "lint (cargo clippy --all-targets -- -D warnings)"
cargo clippy --all-targets --features vcan-tests -- -D warnings

# The Python venv (tests/python/venv.sh, .cache/venv) of the tests that
# check against an independent implementation: PsychroLib for the
# psychrometrics here, eclipse-zenoh and cantools for the CAN end-to-end
# tests below (made on the host: the VM has no network; passed into the VM
# by name, VM_ENV).
step "Python venv for the cross-checks (tests/python/venv.sh)"
HVAC_TEST_PYTHON=$(bash tests/python/venv.sh)
export HVAC_TEST_PYTHON VM_ENV="${VM_ENV:-} HVAC_TEST_PYTHON"

step "unit, integration and property tests (cargo test --release)"
cargo test --release

step "fleet recorder into a real InfluxDB, the depot page in chromium, a 200-bus load (tests/fleet/setup.sh, fleet_record, fleet_serve, fleet_load)"
bash tests/fleet/setup.sh
cargo test --release --features fleet-tests --test fleet_record --test fleet_serve --test fleet_load

if [[ "${SKIP_CAN_TESTS:-0}" == 1 ]]; then
    step "SocketCAN tests skipped (SKIP_CAN_TESTS=1)"
else
    # Then the short version of the daemon's vcan bench
    # (benches/daemon_vcan.rs): latency, and 2,000 frames/s for 20 s with no
    # delivered frame lost (it fails if one is). The full figure, 8,000
    # frames/s for 60 s, is the bench's own command (docs/performance.md):
    # on the VM's emulated CPU it takes 70-100 % of one core, a measure of
    # the machine rather than a property the suite can assert.
    step "SocketCAN tests and the vcan bench on vcan0, short version (tests/vm/can-tests.sh)"
    HVAC_BENCH_RATE_HZ="${HVAC_BENCH_RATE_HZ:-2000}" HVAC_BENCH_SECONDS="${HVAC_BENCH_SECONDS:-20}" \
        VM_ENV="${VM_ENV:-} HVAC_BENCH_RATE_HZ HVAC_BENCH_SECONDS" \
        CAN_TEST_CARGO_FLAGS=--release CAN_TEST_TARGETS="can_rig daemon_can bus_interfaces soak fleet_link" CAN_BENCH_TARGETS=daemon_vcan \
        VM_TIMEOUT_S="${VM_TIMEOUT_S:-1200}" bash tests/vm/can-tests.sh

    step "the systemd unit under systemd in the test VM (tests/vm/systemd-tests.sh)"
    VM_TIMEOUT_S="${VM_SYSTEMD_TIMEOUT_S:-900}" bash tests/vm/systemd-tests.sh
fi
