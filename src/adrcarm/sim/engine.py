"""The compiled engine: the whole tick contract of docs/architecture.md in one numba loop.

:func:`run_loop` is the loop of one run; :func:`run_batch` runs a list of runs that share the
plant kernels, the controller's compiled tasks and the record types (one compiled call per batch).
Both know the plant and the controller only through what they declare:

* the plant's compiled kernels ``measure, step, record, check`` on its frozen ``model`` and its
  ``state`` of arrays (docs/plant.md), with the noise and the load of every tick drawn before
  the run;
* the controller's compiled tasks ``task(params, state, k, y)``, its command ``state.u`` and its
  probes ``state.probes``.

No Python code runs between the first and the last tick. The readable reference of the same loop,
which also runs controllers written in Python, is :func:`adrcarm.sim.simulator._python_loop`.
"""

from __future__ import annotations

from numba import njit


@njit
def no_task(params, state, k, y):
    """The task of an empty slot (controllers have up to three tasks)."""
    return


@njit
def run_loop(measure, step, record, check, model, pstate, noise_y, noise_i, load,
             m0, task0, m1, task1, m2, task2, cparams, cstate,
             q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd):
    """One run of ``N`` ticks. Returns ``(status, joint, tick, recorded)``.

    Per tick ``k``: 1 sample (``measure``), 2 the tasks due (``k % m == 0``) in list order,
    3 hold ``state.u``, record tick ``k`` every ``rec`` ticks (plant signals via ``record``,
    the probes), 4 integrate to ``t_{k+1}`` (``step``), 5 divergence check of the new state
    against the reference of ``t_{k+1}`` (``check``); a status other than 0 stops the run at tick
    ``k + 1``. ``m = 0`` marks an empty task slot.
    """
    n = y.size
    n_ref = q_ref.shape[0]
    r = 0
    for k in range(N):
        measure(model, pstate, noise_y[k], y)                 # 1 sample
        if m0 > 0 and k % m0 == 0:                            # 2 update, in list order
            task0(cparams, cstate, k, y)
        if m1 > 0 and k % m1 == 0:
            task1(cparams, cstate, k, y)
        if m2 > 0 and k % m2 == 0:
            task2(cparams, cstate, k, y)
        u = cstate.u                                          # 3 hold
        for j in range(n):
            i_cmd[j] = u[j]
        if k % rec == 0:                                      # record the state at t_k
            record(model, pstate, y, i_cmd, load[k], out_sig[r])
            P = cstate.probes
            for a in range(P.shape[0]):
                for j in range(n):
                    out_probe[r, a, j] = P[a, j]
            r += 1
        if k == N - 1:
            break
        step(model, pstate, i_cmd, load[k], noise_i[k], dt)   # 4 integrate
        kr = k + 1 if k + 1 < n_ref else n_ref - 1            # 5 check the state at t_{k+1}
        status, joint = check(model, pstate, q_ref[kr], speed_limit, max_error)
        if status != 0:
            return status, joint, k + 1, r
    return 0, -1, N, r


@njit
def run_batch(measure, step, record, check, models, pstates, noise_y, noise_i, loads,
              m0, task0, m1, task1, m2, task2, cparams, cstates,
              q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds,
              result):
    """Every run ``b`` of a batch through :func:`run_loop`; ``result[b] = (status, joint, tick,
    recorded)``. The runs share kernels, tasks and record types and differ in everything else
    (model parameters, controller parameters, seeds, references, lengths)."""
    for b in range(len(models)):
        st, jt, kk, r = run_loop(measure, step, record, check, models[b], pstates[b], noise_y[b],
                                 noise_i[b], loads[b], m0, task0, m1, task1, m2, task2,
                                 cparams[b], cstates[b], q_refs[b], speed_limits[b], max_error,
                                 dt, Ns[b], rec, out_sigs[b], out_probes[b], ys[b], i_cmds[b])
        result[b, 0] = st
        result[b, 1] = jt
        result[b, 2] = kk
        result[b, 3] = r
