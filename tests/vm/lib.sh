# shellcheck shell=bash
# Shared helpers for the test-VM scripts in tests/vm/ (sourced, not run).
# See tests/vm/README.md for what the rig does and the exit codes.

VM_DIR=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")" && pwd)
PROJECT_DIR=$(cd -- "$VM_DIR/../.." && pwd)
VM_CACHE_DIR=${VM_CACHE_DIR:-$PROJECT_DIR/.cache/vm}

# Exit codes of the rig itself (a command run in the VM keeps its own code).
readonly EX_USAGE=2        # bad arguments
readonly EX_MISSING=3      # a required tool (qemu, busybox-static, apt-get, ...) is missing
readonly EX_DOWNLOAD=4     # downloading or unpacking the kernel package failed
readonly EX_MODULE=5       # a kernel module is missing / the initramfs could not be built
readonly EX_TIMEOUT=124    # the command did not finish within VM_TIMEOUT_S
readonly EX_VMFAIL=125     # the VM did not run the command to its end (qemu error, panic, init error)

# Debian packages the rig uses on the host.
VM_APT_PACKAGES=${VM_APT_PACKAGES:-qemu-system-x86 busybox-static can-utils}

vm_log() { printf 'vm-rig: %s\n' "$*" >&2; }
vm_die() { local code=$1; shift; printf 'vm-rig: ERROR: %s\n' "$*" >&2; exit "$code"; }

# The static busybox that goes into the initramfs (busybox-static's /bin/busybox).
vm_find_busybox() {
    local b
    for b in ${VM_BUSYBOX:-} /bin/busybox /usr/bin/busybox "$(command -v busybox 2>/dev/null)"; do
        [ -n "$b" ] && [ -x "$b" ] || continue
        # A dynamically linked busybox (package "busybox") cannot run in the initramfs.
        case $(LC_ALL=C ldd "$b" 2>&1) in *'not a dynamic executable'* | *'statically linked'*)
            printf '%s\n' "$b"; return 0 ;;
        esac
    done
    return 1
}

vm_find_qemu() {
    command -v "${VM_QEMU:-qemu-system-x86_64}" 2>/dev/null
}

# The unpacked kernel package, the extracted vmlinux and the initramfs live here.
VM_KERNEL_ROOT=$VM_CACHE_DIR/kernel          # dpkg-deb -x tree (boot/, lib/modules/)
VM_VMLINUX=$VM_CACHE_DIR/vmlinux             # uncompressed ELF kernel, booted via PVH
VM_KERNEL_ID=$VM_CACHE_DIR/kernel.id         # "package version kernel-release"
VM_INITRAMFS=$VM_CACHE_DIR/initramfs.cpio    # busybox + modules + init (uncompressed newc)

# cargo's target dir, absolute: `cargo metadata`'s target_directory (which
# honours CARGO_TARGET_DIR and build.target-dir of a cargo config), else
# ${CARGO_TARGET_DIR:-target} when cargo is not at hand. Relative to the
# current folder, as cargo takes it.
vm_target_dir() {
    local t=
    if command -v cargo >/dev/null 2>&1; then
        t=$(cargo metadata --format-version 1 --no-deps --manifest-path "$PROJECT_DIR/Cargo.toml" 2>/dev/null |
            sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')
    fi
    [ -n "$t" ] || t=${CARGO_TARGET_DIR:-$PROJECT_DIR/target}
    realpath -m -- "$t"
}
