"""Experiment presets and report lines a mutation check of the earlier tests let through."""

import dataclasses
import re

import numpy as np

import adrcarm
from adrcarm.experiments.experiment import preset_plant_config
from adrcarm.plant import Plant


def test_paper_plant_applies_a_command_one_tick_after_it_was_computed():
    """The paper preset's computation delay: a current command given at tick k starts to move
    the current only over [t_{k+1}, t_{k+2}] (the rigid preset: at once)."""
    robot = adrcarm.load_robot("jr605")
    di = {}
    for kind in ("paper", "rigid"):
        cfg = dataclasses.replace(preset_plant_config(kind), current_noise_std=0.0)
        p = Plant(robot, cfg)
        p.reset(robot.q_home)
        i0 = p.i.copy()
        step = i0 + 1.0
        seq = []
        for _ in range(3):
            p.step(step, 0.0, 2e-4)
            seq.append(np.abs(p.i - i0).max())
        di[kind] = seq
    assert di["paper"][0] < 1e-12 and di["paper"][1] > 0.1
    assert di["rigid"][0] > 0.1


def test_three_delta_row_is_three_times_delta(quick_out):
    md = (quick_out / "summary.md").read_text()
    row = lambda name: next(line for line in md.splitlines() if line.startswith(f"| {name} |"))
    delta = [float(x) for x in re.findall(r"\d+\.\d+", row("delta (Eq. 40)"))]
    three = [float(x) for x in re.findall(r"\d+\.\d+", row("3 delta"))]
    assert abs(three[0] - 3 * delta[0]) <= 2e-5         # ours (both printed to 5 decimals)
    assert abs(three[-1] - 3 * delta[-1]) <= 2e-5       # the paper's own table, Eq. 40
    assert three[-1] > 2.5 * delta[-1]
