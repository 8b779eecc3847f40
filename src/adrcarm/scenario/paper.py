"""The paper's numbers, as printed (Sec. 4 text and Table 3), and which of them a run is beside.

One source: :mod:`adrcarm.experiments` reads :data:`PAPER` from here, and a run's summary
(``adrcarm run``) puts :func:`paper_numbers` of the run beside its own. The paper measured one
arm (the HSR-JR605, robot ``jr605``) on one circle (A, B, C of Sec. 4) at w = 2 rad/s; a number
is beside a run only when the run is that experiment (robot, circle and speed), with the
controller the number is of.
"""

from __future__ import annotations

from ..metrics import TABLE3

#: The paper's numbers, as printed (Sec. 4 text; Table 3's from :data:`adrcarm.metrics.TABLE3`).
PAPER = {
    "fig9_pi_joint2_error_rad": 0.005,     # "about 0.005 rad" (Fig. 9b)
    "fig10_adrc_cartesian_mm": 0.015,      # "up to 0.015 mm" (Fig. 10c,d)
    "fig11_pi_cartesian_mm": 0.3,          # "0.3 mm" (Fig. 11c,d)
    "table3_delta_mm": TABLE3.delta_mm,
    "table3_three_delta_mm": TABLE3.three_delta_mm,
}

#: The paper's experiment: its robot, the circle through A, B, C [m] and its speed [rad/s] (Sec. 4)
PAPER_ROBOT = "jr605"
PAPER_CIRCLE = ((0.3765, 0.0, 0.331), (0.3965, 0.02, 0.331), (0.4165, 0.0, 0.331))
PAPER_W = 2.0


def is_paper_circle(spec) -> bool:
    """Whether ``spec`` runs the paper's experiment: the JR605 on the circle A, B, C at 2 rad/s."""
    p = spec.path_dict()
    if spec.robot.name != PAPER_ROBOT or p.get("kind") != "circle":
        return False
    pts = tuple(tuple(float(x) for x in pt) for pt in p["points"])
    return pts == PAPER_CIRCLE and float(p["w"]) == PAPER_W


def paper_numbers(spec) -> dict:
    """The paper's numbers beside run ``spec`` ({} when it prints none for it): metric name ->
    ``(value, where the paper prints it)``. The metric names are :class:`~adrcarm.scenario.Metrics`
    fields (``cartesian_max_error_mm``, ``joint_max_error_rad_2``) or ``rep_delta_eq40_mm``."""
    if not is_paper_circle(spec):
        return {}
    kind, cycles = spec.controller.kind, int(spec.path_dict().get("cycles", 1))
    out = {}
    if kind == "adrc" and cycles == 1:
        out["cartesian_max_error_mm"] = (PAPER["fig10_adrc_cartesian_mm"], "Fig. 10c,d: \"up to 0.015 mm\"")
    if kind == "pi" and cycles == 1:
        out["cartesian_max_error_mm"] = (PAPER["fig11_pi_cartesian_mm"], "Fig. 11c,d: \"0.3 mm\"")
        out["joint_max_error_rad_2"] = (PAPER["fig9_pi_joint2_error_rad"], "Fig. 9b: \"about 0.005 rad\"")
    if kind == "adrc" and cycles > 1:
        out["rep_delta_eq40_mm"] = (PAPER["table3_delta_mm"], "Table 3, delta as printed")
    return out


__all__ = ["PAPER", "PAPER_CIRCLE", "PAPER_ROBOT", "PAPER_W", "is_paper_circle", "paper_numbers"]
