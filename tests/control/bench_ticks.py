"""Cost of one controller tick (not a test): ``python tests/control/bench_ticks.py``.

Six joints (jr605 if the robot package loads, else a fake 6-motor robot), a moving encoder signal.
"Velocity tick" = a tick where only the 200 us task runs; "position task" = the 2 ms task alone
(it samples the feedback of its tick). Minimum over repeats (the machine is shared).
"""

import dataclasses
import sys
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from adrcarm.control import CascadeADRC, CascadePI, SecondOrderADRC, load_controller_config  # noqa: E402
from adrcarm.traj.reference import JointReference  # noqa: E402


def main(n=4000, repeat=15):
    try:
        import adrcarm

        rob = adrcarm.load_robot("jr605")
    except Exception:  # pragma: no cover
        from plants import FakeRobot

        rob = FakeRobot(6)
    dt = 2e-4
    ref = JointReference.hold(np.asarray(rob.q_home, float), 1999 * dt, dt)
    y = np.asarray(rob.q_home, float) * rob.drives.eta
    Y = y + 1e-3 * np.random.default_rng(0).standard_normal((4096, 6))
    adrc = load_controller_config(None, "adrc")
    cases = [
        ("CascadeADRC (Table 2, nonlinear ESO)", CascadeADRC(adrc, rob, ref, dt)),
        ("CascadeADRC (linear exact ESO)", CascadeADRC(dataclasses.replace(adrc, eso="linear_exact"),
                                                       rob, ref, dt)),
        ("CascadePI (paper)", CascadePI(load_controller_config(None, "pi"), rob, ref, dt)),
        ("SecondOrderADRC", SecondOrderADRC(load_controller_config(None, "adrc2"), rob, ref, dt)),
    ]
    for name, ctrl in cases:
        ctrl.reset(y)
        tasks = ctrl.tasks()
        slow, fast = tasks[0].update, tasks[-1].update
        k = [1]

        def vel():
            k[0] += 1
            fast(k[0], 0.0, Y[k[0] & 4095])

        def pos():
            k[0] += 1
            slow(k[0], 0.0, Y[k[0] & 4095])

        tv = min(timeit.repeat(vel, number=n, repeat=repeat)) / n * 1e6
        tp = min(timeit.repeat(pos, number=n, repeat=repeat)) / n * 1e6
        print(f"{name:40s} velocity tick {tv:6.2f} us   position task {tp:6.2f} us")


if __name__ == "__main__":
    main()
