#!/usr/bin/env bash
# The systemd unit test (tests/systemd_unit.rs) in the systemd test VM:
# builds the release binary the README's steps install and the test binary,
# then boots the VM (tests/vm/run-systemd.sh). Exits with the test's code.
# Env: as run-systemd.sh; CAN_TEST_CARGO_FLAGS is not used (always --release).
set -euo pipefail
# shellcheck source=tests/vm/lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/lib.sh"
cd "$PROJECT_DIR"
"$VM_DIR/fetch.sh" --tools
cargo build --release --quiet --features vcan-tests   # (the same build the CAN tests use)
bin=$(cargo test --release --features vcan-tests --no-run --test systemd_unit --message-format=json 2>/dev/null |
    grep '"name":"systemd_unit"' | sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -n 1)
[ -n "$bin" ] && [ -x "$bin" ] || vm_die "$EX_USAGE" "could not build the systemd_unit test binary"
exec "$VM_DIR/run-systemd.sh" "$bin" --nocapture
