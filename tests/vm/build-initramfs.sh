#!/usr/bin/env bash
# Build .cache/vm/initramfs.cpio for the test VM (see tests/vm/README.md):
# busybox-static, the kernel modules the VM needs (with their dependencies, in
# load order, read from each module's depends=) and tests/vm/init as /init.
# A no-op when nothing it is built from has changed.
#
# Env: VM_MODULES_EXTRA="mod ..."  more modules to load (required)
#      VM_INIT=init-systemd        another /init of tests/vm/ (the systemd VM's);
#                                  its initramfs is .cache/vm/initramfs-<VM_INIT>.cpio
#      VM_FORCE=1                  rebuild even if up to date
set -euo pipefail
# shellcheck source=tests/vm/lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/lib.sh"

# virtio (PCI transport, serial ports), 9p over virtio, SocketCAN + vcan.
# Their dependencies (virtio_ring, virtio, virtio_pci_{modern,legacy}_dev,
# 9pnet, netfs, fscache, can, can-dev) are added from depends=.
REQUIRED_MODULES=(virtio_pci virtio_console 9pnet_virtio 9p can-raw vcan ${VM_MODULES_EXTRA:-})
OPTIONAL_MODULES=(can-bcm can-gw can-isotp can-j1939 vxcan veth sch_netem)

[ -s "$VM_KERNEL_ID" ] && [ -d "$VM_KERNEL_ROOT/lib/modules" ] ||
    vm_die "$EX_MISSING" "no kernel in $VM_CACHE_DIR: run tests/vm/fetch.sh first"
busybox=$(vm_find_busybox) ||
    vm_die "$EX_MISSING" "no static busybox (/bin/busybox of the Debian package busybox-static): apt-get install busybox-static"

init_name=${VM_INIT:-init}
init_src=$VM_DIR/$init_name
[ -f "$init_src" ] || vm_die "$EX_USAGE" "VM_INIT: no file $init_src"
if [ "$init_name" != init ]; then VM_INITRAMFS=$VM_CACHE_DIR/initramfs-$init_name.cpio; fi

read -r _ _ kver <"$VM_KERNEL_ID"
moddir=$VM_KERNEL_ROOT/lib/modules/$kver
[ -d "$moddir" ] || vm_die "$EX_MODULE" "no module folder $moddir"

stamp=$( { cat "$VM_KERNEL_ID" "$init_src" "${BASH_SOURCE[0]}"; sha256sum "$busybox";
           echo "${REQUIRED_MODULES[*]} ? ${OPTIONAL_MODULES[*]}"; } | sha256sum | cut -c1-64)
if [ "${VM_FORCE:-0}" != 1 ] && [ -s "$VM_INITRAMFS" ] && [ "$(cat "$VM_INITRAMFS.stamp" 2>/dev/null)" = "$stamp" ]; then
    exit 0
fi

exec 9>"$VM_CACHE_DIR/.initramfs-$init_name.lock"
flock 9

stage=$(mktemp -d "$VM_CACHE_DIR/.initramfs-$init_name.XXXXXX")
trap 'rm -rf "$stage"' EXIT
mkdir -p "$stage"/{bin,dev,proc,sys,etc,rig,newroot,lib/modules}

# name -> path of every module of this kernel (names compare with - and _ alike).
declare -A MODPATH=()
while IFS= read -r f; do
    n=${f##*/}; n=${n%%.ko*}; MODPATH[${n//-/_}]=$f
done < <(find "$moddir/kernel" -name '*.ko' -o -name '*.ko.xz' -o -name '*.ko.zst' -o -name '*.ko.gz')

declare -A QUEUED=()
ORDER=()
# Copy (decompressed: busybox insmod may not read .ko.xz) and queue one module
# after its dependencies.  $2 = "opt" for optional modules.
add_module() {
    local name=${1//-/_} opt=${2:-} f dst deps d
    [ -n "${QUEUED[$name]:-}" ] && return 0
    f=${MODPATH[$name]:-}
    if [ -z "$f" ]; then
        [ "$opt" = opt ] && { vm_log "optional module $1 not in kernel $kver, skipped"; return 0; }
        vm_die "$EX_MODULE" "kernel module '$1' not found in $moddir (kernel package $(cut -d' ' -f1 "$VM_KERNEL_ID"))"
    fi
    QUEUED[$name]=1
    dst=$stage/lib/modules/$name.ko
    case $f in
        *.ko.xz)  xz -dc "$f" >"$dst" ;;
        *.ko.zst) zstd -dcq "$f" >"$dst" ;;
        *.ko.gz)  gzip -dc "$f" >"$dst" ;;
        *)        cp "$f" "$dst" ;;
    esac || vm_die "$EX_MODULE" "cannot decompress $f"
    deps=$(tr '\0' '\n' <"$dst" | sed -n 's/^depends=//p' | head -n 1 | tr ',' ' ')
    for d in $deps; do add_module "$d" "$opt"; done
    if [ "$opt" = opt ]; then ORDER+=("?$name"); else ORDER+=("$name"); fi
}
for m in "${REQUIRED_MODULES[@]}"; do add_module "$m"; done
for m in "${OPTIONAL_MODULES[@]}"; do add_module "$m" opt; done
printf '%s\n' "${ORDER[@]}" >"$stage/etc/modules.load"

cp "$busybox" "$stage/bin/busybox"
for a in $("$busybox" --list); do
    [ "$a" = busybox ] || ln -s busybox "$stage/bin/$a"
done
install -m 0755 "$init_src" "$stage/init"

(cd "$stage" && find . -mindepth 1 | LC_ALL=C sort | "$busybox" cpio -o -H newc -R 0:0 2>/dev/null) \
    >"$VM_INITRAMFS.tmp" || vm_die "$EX_MODULE" "cpio failed"
mv "$VM_INITRAMFS.tmp" "$VM_INITRAMFS"
printf '%s\n' "$stamp" >"$VM_INITRAMFS.stamp"
vm_log "initramfs built: $VM_INITRAMFS ($(( $(stat -c %s "$VM_INITRAMFS") / 1024 )) KiB; modules: ${ORDER[*]})"
