"""Status codes of the per-tick divergence check. The simulator owns them (it turns a code into
:class:`~adrcarm.errors.SimulationDiverged`); a plant's compiled ``check`` kernel returns them."""

#: ``check(model, state, q_ref_row, speed_limit, max_error) -> (code, joint)``
OK, NONFINITE, TOO_FAST, LOST = 0, 1, 2, 3

__all__ = ["OK", "NONFINITE", "TOO_FAST", "LOST"]
