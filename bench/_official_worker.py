"""Time the official V2 certificates on recorded inputs; run by ``bench/barrier.py --official PATH``.

Runs in a separate interpreter (the official's virtual environment when
given) with ``PATH`` first on ``sys.path``, so ``rps`` is the official
package, not ours. It needs only numpy and the official package.

Usage: ``python _official_worker.py PATH IN.npz OUT.npz``. ``IN.npz`` holds
per series ``<name>/nominal`` (T, 2, N), ``<name>/state`` (T, 2 or 3, N) and
``<name>/factory`` (the factory's name); keyword arguments are in the JSON
string ``params``. ``OUT.npz`` gets per series the wall and process CPU
seconds of every call (``<name>/wall``, ``<name>/cpu``) and the outputs
(``<name>/out``), plus the module file it imported (``module``).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main"]


def main(argv: list[str]) -> int:
    official, path_in, path_out = argv
    sys.path.insert(0, str(Path(official).resolve()))
    import rps.utilities.barrier_certificates as bc

    data = np.load(path_in)
    params = json.loads(str(data["params"]))
    result: dict[str, np.ndarray] = {"module": np.array(bc.__file__)}
    for name in params:
        nominal, state = data[f"{name}/nominal"], data[f"{name}/state"]
        cert = getattr(bc, params[name]["factory"])(**params[name]["kwargs"])
        cert(nominal[0], state[0])  # one untimed call, as bench/_timing.time_per_call
        wall, cpu, outs = [], [], []
        for dx, x in zip(nominal, state, strict=True):
            c0 = time.process_time()
            t0 = time.perf_counter()
            out = cert(dx, x)
            t1 = time.perf_counter()
            cpu.append(time.process_time() - c0)
            wall.append(t1 - t0)
            outs.append(out)
        result[f"{name}/wall"], result[f"{name}/cpu"] = np.array(wall), np.array(cpu)
        result[f"{name}/out"] = np.array(outs)
    np.savez(path_out, **result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
