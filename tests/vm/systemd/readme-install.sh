#!/usr/bin/env bash
# Run the README's installation steps as they are written: the shell block
# between `<!-- install: begin -->` and `<!-- install: end -->` in README.md,
# each command echoed, the first failure fatal. Used by the systemd test VM
# (tests/vm/systemd/driver.sh) with IFACE=vcan0. Run it from the project
# folder; `--print` only prints the steps.
set -euo pipefail
steps=$(sed -n '/<!-- install: begin -->/,/<!-- install: end -->/p' README.md | sed '/^```/d; /^<!--/d')
[ -n "$steps" ] || { echo "readme-install: no install block in README.md" >&2; exit 2; }
if [ "${1:-}" = --print ]; then
    printf '%s\n' "$steps"
    exit 0
fi
bash -euxo pipefail -c "$steps"
