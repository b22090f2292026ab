#!/usr/bin/env bash
# The project's CAN tests, on a real SocketCAN vcan interface (see tests/vm/README.md):
#
#   bash tests/vm/can-tests.sh [-- TEST-BINARY-ARGS...]
#
# 1. Builds the CAN integration tests and benches on the host:
#      cargo test --features vcan-tests --no-run --test <each of CAN_TEST_TARGETS> \
#          --bench <each of CAN_BENCH_TARGETS>
#    (the project's normal target dir: target/, or CARGO_TARGET_DIR).
# 2. Runs the hooks tests/vm/prepare.d/*.sh on the host (things that need the
#    network or a fast CPU, e.g. a Python venv; the VM has no network).
# 3. Runs every test binary, then the hooks tests/vm/tests.d/*.sh, where
#    vcan0 is: directly on the host if it has a vcan0 or can create one
#    (`ip link add dev vcan0 type vcan`, as root), otherwise inside the test VM
#    (tests/vm/run.sh).  Each binary prints its own `test result: ...` line.
# Exits non-zero if a build, a binary or a hook failed.
#
# Env: CAN_TEST_TARGETS="can_rig ..."   the `cargo test --test` targets (default can_rig)
#      CAN_BENCH_TARGETS="daemon_vcan"  `--bench` targets (harness = false), run after the tests
#      CAN_TEST_FEATURES="vcan-tests"   cargo features for them
#      CAN_TEST_CARGO_FLAGS="--release" more cargo flags (--release reuses `cargo test --release`'s deps)
#      CAN_TESTS_MODE=auto|host|vm      where to run (auto)
#      CAN_RIG_IFACE=vcan0              the interface (host mode)
#      VM_TIMEOUT_S=300 and the other VM_* of tests/vm/run.sh
# Hooks get CAN_RIG_IFACE, CAN_TEST_BINARIES (space separated) and
# IN_TEST_VM=1 inside the VM, and run with the project folder as cwd.
set -euo pipefail
# shellcheck source=tests/vm/lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/lib.sh"

log() { printf 'can-tests: %s\n' "$*" >&2; }

# Run the hooks of one folder (sorted); returns non-zero if any failed.
run_hooks() {
    local dir=$1 h rc=0
    [ -d "$dir" ] || return 0
    for h in "$dir"/*.sh; do
        [ -e "$h" ] || continue
        log "hook ${h#"$PROJECT_DIR"/}"
        (cd "$PROJECT_DIR" && bash "$h") || { local hrc=$?; log "FAILED: hook ${h#"$PROJECT_DIR"/} (exit $hrc)"; rc=1; }
    done
    return "$rc"
}

# --- inner part: run the binaries and the test hooks where vcan0 is ---------
if [ "${1:-}" = --run ]; then
    shift
    bins=() args=()
    while [ $# -gt 0 ]; do
        case $1 in --) shift; args=("$@"); break ;; *) bins+=("$1"); shift ;; esac
    done
    export CAN_RIG_IFACE=${CAN_RIG_IFACE:-vcan0}
    export CAN_TEST_BINARIES="${bins[*]}"
    failed=0
    for b in "${bins[@]}"; do
        printf '     Running %s\n' "${b#"$PROJECT_DIR"/}" >&2
        "$b" "${args[@]}" || { rc=$?; log "FAILED: ${b##*/} (exit $rc)"; failed=1; }
    done
    run_hooks "$VM_DIR/tests.d" || failed=1
    exit "$failed"
fi

[ "${1:-}" = -- ] && shift
test_args=("$@")

command -v cargo >/dev/null || vm_die "$EX_MISSING" "cargo not found on PATH"
targets=${CAN_TEST_TARGETS:-can_rig}
bench_targets=${CAN_BENCH_TARGETS:-}
features=${CAN_TEST_FEATURES:-vcan-tests}
mode=${CAN_TESTS_MODE:-auto}
iface=${CAN_RIG_IFACE:-vcan0}
case $mode in auto | host | vm) ;; *) vm_die "$EX_USAGE" "CAN_TESTS_MODE must be auto, host or vm, not '$mode'" ;; esac

# --- 1. build on the host ----------------------------------------------------
cd "$PROJECT_DIR"
test_flags=()
for t in $targets; do test_flags+=(--test "$t"); done
for t in $bench_targets; do test_flags+=(--bench "$t"); done
json=$(mktemp "${TMPDIR:-/tmp}/can-tests.XXXXXX")
created_iface=
on_exit() {
    rm -f "$json"
    if [ -n "$created_iface" ]; then ip link del dev "$created_iface" 2>/dev/null || true; fi
}
trap on_exit EXIT
read -r -a extra_flags <<<"${CAN_TEST_CARGO_FLAGS:-}"
log "building ${targets} ${bench_targets} (cargo test --features $features --no-run ${extra_flags[*]})"
cargo test --features "$features" --no-run --message-format=json-render-diagnostics \
    ${extra_flags[@]+"${extra_flags[@]}"} "${test_flags[@]}" >"$json" ||
    vm_die 1 "cargo could not build the CAN tests"
# Tests first, then benches (each kind in the order cargo built them).
mapfile -t bins < <(for kind in test bench; do
    grep '"reason":"compiler-artifact"' "$json" | grep "\"kind\":\[\"$kind\"\]" |
        sed -n 's/.*"executable":"\([^"]*\)".*/\1/p'
done)
n_targets=$(wc -w <<<"$targets $bench_targets")
[ "${#bins[@]}" = "$n_targets" ] ||
    vm_die 1 "expected $n_targets test binaries from cargo, found ${#bins[@]}: ${bins[*]:-none}"
target_dir=$(vm_target_dir)

# --- 2. host-side preparation -----------------------------------------------
export CAN_RIG_IFACE=$iface CAN_TEST_BINARIES="${bins[*]}"
run_hooks "$VM_DIR/prepare.d" || vm_die 1 "a prepare hook failed"

# --- 3. where is vcan0? -------------------------------------------------------
is_vcan() { [ "$(cat "/sys/class/net/$1/type" 2>/dev/null)" = 280 ]; }   # ARPHRD_CAN
host_vcan() {
    if is_vcan "$iface"; then
        if [ "$(cat "/sys/class/net/$iface/tx_queue_len")" -lt 1000 ] &&
            ! ip link set dev "$iface" txqueuelen 1000 2>/dev/null; then
            log "note: $iface has txqueuelen $(cat "/sys/class/net/$iface/tx_queue_len") (1000 avoids ENOBUFS under load)"
        fi
        if ! ip link show dev "$iface" 2>/dev/null | grep -q '[<,]UP[,>]'; then
            ip link set dev "$iface" up 2>/dev/null || { log "$iface exists but is down (and cannot be set up here)"; return 1; }
        fi
        return 0
    fi
    command -v ip >/dev/null || return 1
    if ip link add dev "$iface" type vcan 2>/dev/null; then
        created_iface=$iface
        ip link set dev "$iface" txqueuelen 1000 2>/dev/null || true
        ip link set dev "$iface" up && return 0
    fi
    return 1
}

where=vm
if [ "$mode" != vm ] && host_vcan; then where=host; fi
if [ "$mode" = host ] && [ "$where" != host ]; then
    vm_die 1 "CAN_TESTS_MODE=host, but this host has no usable $iface and cannot create one" \
        "(as root: modprobe vcan && ip link add dev $iface type vcan && ip link set $iface up)"
fi
# canplayer/candump are needed either way (in the VM they come from the host's /).
"$VM_DIR/fetch.sh" --can-utils

if [ "$where" = host ]; then
    log "running the CAN tests on this host's $iface"
    set +e
    bash "$VM_DIR/can-tests.sh" --run "${bins[@]}" -- "${test_args[@]}"
    rc=$?
    set -e
    exit "$rc"
fi

[ "$iface" = vcan0 ] || log "note: the VM has vcan0 (VM_VCAN); CAN_RIG_IFACE=$iface"
log "this host has no $iface: running the CAN tests in the test VM"
"$VM_DIR/fetch.sh"
if [ -n "$target_dir" ]; then
    case $target_dir/ in "$PROJECT_DIR"/*) ;; *) export VM_SHARES="${VM_SHARES:-} $target_dir" ;; esac
fi
export VM_ENV="${VM_ENV:-} CAN_RIG_IFACE"
set +e
"$VM_DIR/run.sh" -- "$BASH" "$VM_DIR/can-tests.sh" --run "${bins[@]}" -- "${test_args[@]}"
rc=$?
set -e
exit "$rc"
