"""Cost of the argument checks of the robot's public functions (adrcarm.robot.Robot).

Each function is timed with ``check_inputs = True`` (the default: shape, dtype and one sum
per argument) and ``False`` (shape and dtype only), interleaved, and against the bare
Pinocchio call it wraps; medians of the repeats (and, for a loaded machine, the minima, which
are the better estimate of the cost itself). Run: ``PYTHONPATH=src python
benchmarks/bench_input_checks.py``.
"""

from __future__ import annotations

import timeit

import numpy as np
import pinocchio as pin

from adrcarm import load_robot


def main(reps: int = 21, number: int = 2000) -> None:
    r = load_robot("jr605")
    q = np.array(r.q_home)
    qd = np.full(6, 0.1)
    fid = r.tool_frame_id
    cases = {
        "fk": (lambda: r.fk(q), lambda: (pin.forwardKinematics(r.model, r.data, q),
                                         pin.updateFramePlacement(r.model, r.data, fid))),
        "jacobian": (lambda: r.jacobian(q),
                     lambda: pin.computeFrameJacobian(r.model, r.data, q, fid,
                                                      pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)),
        "gravity": (lambda: r.gravity(q),
                    lambda: pin.computeGeneralizedGravity(r.model, r.data, q)),
        "inverse_dynamics": (lambda: r.inverse_dynamics(q, qd, qd),
                             lambda: pin.rnea(r.model, r.data, q, qd, qd)),
    }
    print(f"{'function':18s} {'pinocchio':>10s} {'unchecked':>10s} {'checked':>10s} "
          f"{'added':>8s} {'checked/unchecked':>18s}")
    for name, (call, bare) in cases.items():
        t = {"bare": [], "off": [], "on": []}
        for _ in range(reps):
            t["bare"].append(timeit.timeit(bare, number=number) / number)
            r.check_inputs = False
            t["off"].append(timeit.timeit(call, number=number) / number)
            r.check_inputs = True
            t["on"].append(timeit.timeit(call, number=number) / number)
        for stat, f in (("median", np.median), ("min", np.min)):
            m = {k: float(f(v)) * 1e6 for k, v in t.items()}
            print(f"{name + ' ' + stat:18s} {m['bare']:9.2f}u {m['off']:9.2f}u {m['on']:9.2f}u "
                  f"{m['on'] - m['off']:7.2f}u {m['on'] / m['off']:18.2f}")


if __name__ == "__main__":
    main()
