#!/usr/bin/env bash
# The systemd test VM (see tests/vm/README.md, "systemd"):
#
#   tests/vm/run-systemd.sh TEST-BINARY [ARGS...]
#
# Boots a Debian root with systemd as PID 1 (tests/vm/systemd-root.sh, cached)
# under qemu with the test VM's kernel, and there, as root, in the project
# folder (shared at the same path, as is the target dir when it lies
# elsewhere): runs the README's install steps verbatim
# (tests/vm/systemd/readme-install.sh; `cargo build --release` is the
# host's build, see the shim), then TEST-BINARY ARGS. Its output is written
# to a file on the root (not the serial console: a getty would hang up
# other writers) and printed here when the VM has powered off; this script
# exits with the binary's exit code (the rig's own codes as in lib.sh).
#
# Each run boots a fresh copy of the cached root (.cache/vm/systemd-run/).
# Env: VM_TIMEOUT_S (300), VM_SMP (2), VM_MEM (1G), VM_ACCEL, VM_VERBOSE,
#      VM_KEEP=1 (keep the run's root), VM_ENV="NAME ..." (passed to the binary)
set -uo pipefail
# shellcheck source=tests/vm/lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/lib.sh"

[ $# -ge 1 ] || vm_die "$EX_USAGE" "usage: tests/vm/run-systemd.sh TEST-BINARY [ARGS...]"
binary=$(realpath -e -- "$1") || vm_die "$EX_USAGE" "no test binary '$1'"
shift
timeout_s=${VM_TIMEOUT_S:-300}
# The README's steps install the host's release build, from cargo's target
# dir (CARGO_TARGET_DIR, a cargo config's build.target-dir, or target/).
target_dir=$(vm_target_dir)
[ -x "$target_dir/release/hvac-setpoint" ] ||
    vm_die "$EX_USAGE" "no $target_dir/release/hvac-setpoint (cargo's target dir): the README's steps install the release build; build it first (cargo build --release)"
qemu=$(vm_find_qemu) || vm_die "$EX_MISSING" "qemu-system-x86_64 not found: apt-get install qemu-system-x86"

[ -s "$VM_KERNEL_ID" ] || "$VM_DIR/fetch.sh" --kernel || exit $?
VM_INIT=init-systemd "$VM_DIR/build-initramfs.sh" || exit $?
"$VM_DIR/systemd-root.sh" || exit $?
read -r _ _ kver <"$VM_KERNEL_ID"

run=$VM_CACHE_DIR/systemd-run
rm -rf "$run"
mkdir -p "$run"
t_copy=$EPOCHREALTIME
cp -a --reflink=auto "$VM_CACHE_DIR/systemd-root" "$run/root" || vm_die "$EX_VMFAIL" "cannot copy the systemd root"
R=$run/root
mkdir -p "$R/vmrig/shim"

# Shares: the project folder, and the target dir when it lies elsewhere.
shares=("$PROJECT_DIR")
case $target_dir/ in "$PROJECT_DIR"/*) ;; *) shares+=("$target_dir") ;; esac
share_args=()
: >"$R/vmrig/shares"
for i in "${!shares[@]}"; do
    share_args+=(-fsdev "local,id=fs$i,path=${shares[$i]//,/,,},security_model=none"
                 -device "virtio-9p-pci,fsdev=fs$i,mount_tag=share$i")
    printf 'share%d %s\n' "$i" "${shares[$i]}" >>"$R/vmrig/shares"
done

# What the driver runs, and the unit that runs it once the system is up.
{
    printf 'PROJECT_DIR=%q\n' "$PROJECT_DIR"
    printf 'TEST_CMD=('; printf ' %q' "$binary" "$@"; printf ' )\n'
    for v in RUST_BACKTRACE RUST_LOG CI ${VM_ENV:-}; do
        [ -n "${!v+set}" ] && printf 'export %s=%q\n' "$v" "${!v}"
    done
    printf 'export IN_SYSTEMD_VM=1\n'
    # The shim's `cargo build --release` is the build in this target dir.
    printf 'export CARGO_TARGET_DIR=%q\n' "$target_dir"
} >"$R/vmrig/env"
install -m 0755 "$VM_DIR/systemd/driver.sh" "$R/vmrig/driver.sh"
install -m 0755 "$VM_DIR/systemd/cargo-shim" "$R/vmrig/shim/cargo"
install -m 0644 "$VM_DIR/systemd/hvac-test-driver.service" "$R/etc/systemd/system/"
ln -sf /etc/systemd/system/hvac-test-driver.service "$R/etc/systemd/system/multi-user.target.wants/hvac-test-driver.service"

cmdline="console=ttyS0 panic=-1 rodata=off cryptomgr.notests mitigations=off 8250.nr_uarts=1"
[ "${VM_VERBOSE:-0}" = 1 ] || cmdline+=" quiet"
accel=(-accel tcg,thread=multi -cpu max)
if [ "${VM_ACCEL:-auto}" != tcg ] && [ -r /dev/kvm ] && [ -w /dev/kvm ] && { [ -d /sys/module/kvm_intel ] || [ -d /sys/module/kvm_amd ]; }; then
    accel=(-accel kvm -cpu host)
fi
kernel=$VM_VMLINUX
[ -s "$kernel" ] || kernel=$VM_KERNEL_ROOT/boot/vmlinuz-$kver

args=(-name vm-systemd -machine pc -m "${VM_MEM:-1G}" -smp "${VM_SMP:-2}" "${accel[@]}"
      -nodefaults -no-user-config -display none -no-reboot -nic none
      -kernel "$kernel" -initrd "$VM_CACHE_DIR/initramfs-init-systemd.cpio" -append "$cmdline"
      -serial "file:$run/console.log"
      -fsdev "local,id=sdroot,path=$R,security_model=passthrough"
      -device virtio-9p-pci,fsdev=sdroot,mount_tag=sdroot
      "${share_args[@]}")

QPID=
cleanup() {
    if [ -n "$QPID" ]; then kill -KILL "$QPID" 2>/dev/null; wait "$QPID" 2>/dev/null; fi
    [ "${VM_KEEP:-0}" = 1 ] || rm -rf "$run/root"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM HUP

t0=$EPOCHREALTIME
vm_log "booting the systemd VM (root copied in $(awk -v a="$t_copy" -v b="$t0" 'BEGIN { printf "%.1f", b - a }') s)"
"$qemu" "${args[@]}" </dev/null >"$run/qemu.log" 2>&1 &
QPID=$!
timed_out=1
for ((i = 0; i < timeout_s * 10; i++)); do
    if ! kill -0 "$QPID" 2>/dev/null; then timed_out=0; break; fi
    sleep 0.1
done
if [ "$timed_out" = 1 ]; then
    vm_log "TIMEOUT: the systemd VM did not power off within VM_TIMEOUT_S=${timeout_s}s"
    kill -KILL "$QPID" 2>/dev/null
fi
wait "$QPID" 2>/dev/null
QPID=
elapsed=$(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }')
[ -f "$R/vmrig/out" ] && cat "$R/vmrig/out"
[ -f "$R/vmrig/err" ] && cat "$R/vmrig/err" >&2
rc=$(sed -n 's/^exit \([0-9]*\)$/\1/p' "$R/vmrig/status" 2>/dev/null | tail -n 1)
if [ -n "$rc" ] && [ "$timed_out" = 0 ]; then
    vm_log "systemd VM finished in ${elapsed}s (kernel $kver), exit code $rc"
    exit "$rc"
fi
vm_log "ERROR: the systemd VM stopped after ${elapsed}s without the driver's exit code"
sed 's/^/vm-rig: qemu: /' "$run/qemu.log" >&2
tail -n 40 "$run/console.log" 2>/dev/null | sed 's/^/vm-console: /' >&2
[ "$timed_out" = 1 ] && exit "$EX_TIMEOUT"
exit "$EX_VMFAIL"
