#!/usr/bin/env bash
# Host side, before the CAN tests (the VM has no network): the Python with
# eclipse-zenoh and cantools that tests/daemon_can.rs and
# tests/bus_interfaces.rs run tests/python/*.py with. HVAC_TEST_PYTHON if set (tests/run.sh sets it), else the venv of
# tests/python/venv.sh (made if missing). Its path goes to
# .cache/hvac-test-python, which the test reads when HVAC_TEST_PYTHON does
# not reach it (can-tests.sh run by hand; the VM passes only some variables).
set -euo pipefail
py=${HVAC_TEST_PYTHON:-}
[ -n "$py" ] || py=$(bash tests/python/venv.sh)
"$py" -c 'import zenoh, cantools' || { echo "prepare: $py cannot import zenoh and cantools (HVAC_TEST_PYTHON?)" >&2; exit 1; }
mkdir -p .cache
printf '%s\n' "$py" >.cache/hvac-test-python
echo "prepare: Python subscriber: $py" >&2
