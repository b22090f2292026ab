"""The calibration's fit done again by scipy.optimize.least_squares
(trust-region reflective, scipy's own bound handling and its own
finite-difference Jacobian), on the same residual function: the Rust
model served by `hvac-setpoint calibrate ... --residuals-stdin`, one line
of four scales in, one JSON array of the fitted periods' (or steady
windows') residuals E_model - E_measured (kWh) out. Only the optimiser is
independent; the model is the one being calibrated.

    python calibrate_least_squares.py BIN CALIBRATE_ARG... -- NAME...

CALIBRATE_ARG: the record and its options as `calibrate` takes them
(`--aggregates CSV --controller NAME --bus BUS`, or `--logs LOG...
--holdout-days N --bus BUS`); NAME: the parameters to fit (the others
stay at their prior, 1); the order of all four and their bounds are given
on stdin as JSON {"names": [...], "bounds": [[lo, hi], ...]}. Prints JSON
{"estimate": {name: value}, "std_error": {name: value}, "nfev": n}.
"""

import json
import subprocess
import sys

import numpy as np
from scipy.optimize import least_squares


def main():
    binary, *rest = sys.argv[1:]
    cut = rest.index("--")
    args, free = rest[:cut], rest[cut + 1:]
    spec = json.load(sys.stdin)
    names, bounds = spec["names"], spec["bounds"]
    idx = [names.index(n) for n in free]
    proc = subprocess.Popen(
        [binary, "calibrate", *args, "--residuals-stdin"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)

    def residuals(x):
        scales = [1.0] * len(names)
        for i, v in zip(idx, x):
            scales[i] = float(v)
        proc.stdin.write(" ".join(repr(s) for s in scales) + "\n")
        proc.stdin.flush()
        line = proc.stdout.readline()
        if not line:
            raise RuntimeError("the residual server stopped")
        return np.array(json.loads(line))

    lo = [bounds[i][0] for i in idx]
    hi = [bounds[i][1] for i in idx]
    res = least_squares(residuals, np.ones(len(idx)), bounds=(lo, hi), method="trf",
                        ftol=1e-12, xtol=1e-12, gtol=1e-12, diff_step=1e-6)
    proc.stdin.close()
    proc.wait()
    n, p = res.fun.size, len(idx)
    sigma2 = float(res.fun @ res.fun) / (n - p)
    cov = sigma2 * np.linalg.inv(res.jac.T @ res.jac)
    print(json.dumps({
        "estimate": {free[k]: float(res.x[k]) for k in range(p)},
        "std_error": {free[k]: float(np.sqrt(cov[k, k])) for k in range(p)},
        "nfev": int(res.nfev),
        "status": int(res.status),
    }))


if __name__ == "__main__":
    main()
