"""Cost of a simulator tick against the cost of the Pinocchio calls it needs (ratios, one run).

Simulates 5 s of the JR605 holding a pose under a joint PD loop at 200 us, then times the same
number of bare ``pin.aba`` calls, and prints the real-time factor and the ratio
tick / (substeps x aba). Run: ``python benchmarks/bench_sim.py [--seconds 5]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import adrcarm
from adrcarm.plant import Plant, PlantConfig
from adrcarm.sim import JointPD, simulate
from adrcarm.traj import JointReference


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated time [s]")
    args = ap.parse_args(argv)
    robot = adrcarm.load_robot("jr605")
    dt = 2e-4
    ref = JointReference.hold(robot.q_home, args.seconds, dt)
    rows = []
    for elastic in (False, True):  # warm-up: compiled kernels, caches
        simulate(Plant(robot, PlantConfig(elastic=elastic)), JointPD(ref, robot.drives.eta, 2.0, 0.02),
                 JointReference.hold(robot.q_home, 0.01, dt))
    for elastic in (False, True):
        plant = Plant(robot, PlantConfig(elastic=elastic))
        g = robot.gravity(robot.q_home)
        eta, km = robot.drives.eta, robot.drives.k_m
        ctrl = JointPD(ref, eta, kp=2.0, kd=0.02, period=dt, i_bias=g / (eta * km))
        t0 = time.perf_counter()
        res = simulate(plant, ctrl, ref)
        wall = time.perf_counter() - t0
        ticks = res.meta["ticks"]
        nsub = plant.substeps
        # the Pinocchio calls the tick makes: one ABA per substep
        m = pin.Model(robot.model)
        d = m.createData()
        q, v, tau = robot.q_home.copy(), np.zeros(robot.n), np.zeros(robot.n)
        t1 = time.perf_counter()
        for _ in range(ticks * nsub):
            m.armature = plant.J_a
            pin.aba(m, d, q, v, tau)
        t_pin = time.perf_counter() - t1
        rows.append((("elastic" if elastic else "rigid"), nsub, args.seconds / wall, wall / ticks * 1e6,
                     wall / t_pin, np.abs(res["q_motor"][-1] / robot.drives.eta - robot.q_home).max()))
    print(f"JR605 holding q_home under a joint PD at 200 us, {args.seconds:g} s simulated")
    print(f"{'plant':8s} {'substeps':>8s} {'real-time factor':>17s} {'us per tick':>12s} {'tick / pinocchio':>17s} "
          f"{'motor drift [rad]':>18s}")
    for name, nsub, rtf, us, ratio, drift in rows:
        print(f"{name:8s} {nsub:8d} {rtf:17.2f} {us:12.1f} {ratio:17.2f} {drift:18.2e}")


if __name__ == "__main__":
    main()
