#!/bin/bash
# Inside the systemd test VM, as root (hvac-test-driver.service): the README's
# install steps, then the test binary; the exit code to /vmrig/status; then
# power off. stdout/stderr go to /vmrig/out and /vmrig/err.
. /vmrig/env
cd "$PROJECT_DIR" || exit 1
rc=0
up() { cut -d' ' -f1 /proc/uptime; }
echo "driver: the system is up at $(up) s; README install steps (IFACE=vcan0)"
PATH=/vmrig/shim:$PATH IFACE=vcan0 bash tests/vm/systemd/readme-install.sh || rc=$?
if [ "$rc" = 0 ]; then
    echo "driver: ${TEST_CMD[*]}"
    "${TEST_CMD[@]}" || rc=$?
else
    echo "driver: the README's install steps failed (exit $rc)" >&2
fi
echo "driver: done at $(up) s of uptime, exit $rc; powering off"
echo "exit $rc" >/vmrig/status
sync
systemctl poweroff --no-block
