#!/usr/bin/env bash
# Build (once) and cache the Debian root that the systemd test VM boots
# (tests/vm/run-systemd.sh): a debootstrap --variant=minbase of the Debian
# release the host runs (bookworm) with systemd as init, udev (which
# systemd-networkd needs to match the unit files' links), iproute2,
# can-utils, dbus and kmod. Deliberately *without* procps: the unit must not
# need /bin/kill or sysctl. Cached in .cache/vm/systemd-root (about 280 MB)
# with a stamp of what it was built from; rebuilt when that changes.
#
# Env: VM_DEBIAN_MIRROR   the mirror (default: the first deb.debian.org-style
#                         URI of the host's apt sources)
#      VM_DEBIAN_SUITE    bookworm
#      VM_FORCE=1         rebuild
set -euo pipefail
# shellcheck source=tests/vm/lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/lib.sh"

root=$VM_CACHE_DIR/systemd-root
suite=${VM_DEBIAN_SUITE:-bookworm}
packages=systemd,systemd-sysv,udev,iproute2,can-utils,dbus,kmod

mirror=${VM_DEBIAN_MIRROR:-}
if [ -z "$mirror" ]; then
    mirror=$(sed -n 's/^URIs: *\([^ ]*debian\)\/\?$/\1/p' /etc/apt/sources.list.d/*.sources 2>/dev/null | head -n 1)
    [ -n "$mirror" ] || mirror=$(sed -n 's/^deb \[\?[^]]*\]\? *\(http[^ ]*debian\)\/\? .*/\1/p' /etc/apt/sources.list 2>/dev/null | head -n 1)
    [ -n "$mirror" ] || mirror=http://deb.debian.org/debian
fi

stamp=$(printf '%s\n' "$suite" "$packages" "$(sha256sum "${BASH_SOURCE[0]}" | cut -c1-64)" | sha256sum | cut -c1-64)
if [ "${VM_FORCE:-0}" != 1 ] && [ -x "$root/lib/systemd/systemd" ] && [ "$(cat "$root.stamp" 2>/dev/null)" = "$stamp" ]; then
    exit 0
fi

if ! command -v debootstrap >/dev/null; then
    if [ "$(id -u)" = 0 ] && [ "${VM_AUTO_INSTALL:-1}" = 1 ]; then
        vm_log "installing debootstrap"
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq -o DPkg::Lock::Timeout=300 --no-install-recommends debootstrap >&2 ||
            vm_die "$EX_MISSING" "apt-get install debootstrap failed"
    else
        vm_die "$EX_MISSING" "debootstrap not found: apt-get install debootstrap (as root)"
    fi
fi
[ "$(id -u)" = 0 ] || vm_die "$EX_MISSING" "debootstrap needs root"

mkdir -p "$VM_CACHE_DIR"
exec 9>"$VM_CACHE_DIR/.systemd-root.lock"
flock 9
rm -rf "$root" "$root.new"
t0=$EPOCHREALTIME
vm_log "debootstrap $suite ($packages) from $mirror into $root"
if ! debootstrap --variant=minbase --include="$packages" "$suite" "$root.new" "$mirror" >"$VM_CACHE_DIR/debootstrap.log" 2>&1; then
    tail -n 20 "$VM_CACHE_DIR/debootstrap.log" >&2
    vm_die "$EX_DOWNLOAD" "debootstrap failed (log: $VM_CACHE_DIR/debootstrap.log)"
fi
# No getty on the serial console (it hangs up other writers); a name; an
# empty machine-id for systemd to fill at first boot.
ln -sf /dev/null "$root.new/etc/systemd/system/serial-getty@ttyS0.service"
ln -sf /dev/null "$root.new/etc/systemd/system/getty@tty1.service"
echo hvac-test-vm >"$root.new/etc/hostname"
: >"$root.new/etc/machine-id"
mkdir -p "$root.new/vmrig"
mv "$root.new" "$root"
printf '%s\n' "$stamp" >"$root.stamp"
vm_log "systemd root built in $(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.0f", b - a }') s ($(du -sm "$root" | cut -f1) MB)"
