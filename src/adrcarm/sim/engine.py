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

The loop is written once, :func:`_loop`, and the batch once, :func:`_batch` (a loop over the runs
around :func:`_loop`). :func:`run_loop` and :func:`run_batch` call them with the kernels and tasks
passed as values, for any plant and controller; numba cannot cache such a function on disk (a
dispatcher passed as a value makes it "use dynamic globals"), so each compiles once per process
and controller kind (4-5 s for a run, about 12 s for a batch). For the package's own plant
kernels and controllers, :func:`loop_for` and :func:`batch_for` return a loop and a batch per
controller kind that name their kernels and tasks as globals: with :func:`_loop` (and
:func:`_batch`) inlined into them, they are disk-cached by :mod:`adrcarm._infra.jit` and a new process
loads them in well under a second (tests/sim/test_jit_cache.py shows the cache cannot go stale).
The typed lists a batch takes are built by disk-cached functions too (:func:`typed_list`).
"""

from __future__ import annotations

from numba import njit
from numba.typed import List

from .._infra.jit import njit as cached_njit


@njit
def no_task(params, state, k, y):
    """The task of an empty slot (controllers have up to three tasks)."""
    return


@njit(inline="always")
def _loop(measure, step, record, check, model, pstate, noise_y, noise_i, load,
          m0, task0, m1, task1, m2, task2, cparams, cstate,
          q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd):
    """One run of ``N`` ticks. Returns ``(status, joint, tick, recorded)``.

    Per tick ``k``: 1 sample (``measure``), 2 the tasks due (``k % m == 0``) in list order,
    3 hold ``state.u``, record tick ``k`` every ``rec`` ticks (plant signals via ``record``,
    the probes), 4 integrate to ``t_{k+1}`` (``step``), 5 divergence check of the new state
    against the reference of ``t_{k+1}`` (``check``); a status other than 0 stops the run at tick
    ``k + 1``. ``m = 0`` marks an empty task slot.
    """
    u, P = cstate.u, cstate.probes      # the command and the probes (arrays the tasks update)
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
        for j in range(n):                                    # 3 hold
            i_cmd[j] = u[j]
        if k % rec == 0:                                      # record the state at t_k
            record(model, pstate, y, i_cmd, load[k], out_sig[r])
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
def run_loop(measure, step, record, check, model, pstate, noise_y, noise_i, load,
             m0, task0, m1, task1, m2, task2, cparams, cstate,
             q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd):
    """:func:`_loop` for any plant kernels and compiled tasks, passed as values."""
    return _loop(measure, step, record, check, model, pstate, noise_y, noise_i, load,
                 m0, task0, m1, task1, m2, task2, cparams, cstate,
                 q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd)


# --- disk-cached loops of the package's controllers ----------------------------------------
# Their kernels and tasks are module globals, bound by _bind() at the first call of loop_for()
# (the control modules import adrcarm.sim, so they cannot be imported here at load time); numba
# reads a global when it compiles, which is after the binding.
_measure = _step = _record = _check = None
_adrc_position = _adrc_velocity = _adrc2_update = _pi_position = _pi_velocity = None
_LOOPS = {}
_BATCHES = {}     # a cached loop -> the cached batch of the same controller


@cached_njit
def run_loop_adrc(model, pstate, noise_y, noise_i, load, m0, m1, m2, cparams, cstate,
                  q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd):
    """:func:`_loop` of the cascade ADRC (Eq. 19-20) on the package's plant kernels."""
    return _loop(_measure, _step, _record, _check, model, pstate, noise_y, noise_i, load,
                 m0, _adrc_position, m1, _adrc_velocity, m2, no_task, cparams, cstate,
                 q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd)


@cached_njit
def run_loop_adrc2(model, pstate, noise_y, noise_i, load, m0, m1, m2, cparams, cstate,
                   q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd):
    """:func:`_loop` of the second-order ADRC (Fig. 4) on the package's plant kernels."""
    return _loop(_measure, _step, _record, _check, model, pstate, noise_y, noise_i, load,
                 m0, _adrc2_update, m1, no_task, m2, no_task, cparams, cstate,
                 q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd)


@cached_njit
def run_loop_pi(model, pstate, noise_y, noise_i, load, m0, m1, m2, cparams, cstate,
                q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd):
    """:func:`_loop` of the cascade PI (Eq. 36-38) on the package's plant kernels."""
    return _loop(_measure, _step, _record, _check, model, pstate, noise_y, noise_i, load,
                 m0, _pi_position, m1, _pi_velocity, m2, no_task, cparams, cstate,
                 q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd)


def _bind() -> None:
    global _measure, _step, _record, _check
    global _adrc_position, _adrc_velocity, _adrc2_update, _pi_position, _pi_velocity
    from ..control.adrc import adrc2_update, adrc_position, adrc_velocity
    from ..control.pi import pi_position, pi_velocity
    from ..plant import kernels as K

    _measure, _step, _record, _check = K.measure, K.step, K.record, K.check
    _adrc_position, _adrc_velocity, _adrc2_update = adrc_position, adrc_velocity, adrc2_update
    _pi_position, _pi_velocity = pi_position, pi_velocity
    _LOOPS.update({(adrc_position, adrc_velocity): run_loop_adrc, (adrc2_update,): run_loop_adrc2,
                   (pi_position, pi_velocity): run_loop_pi})
    _BATCHES.update({run_loop_adrc: run_batch_adrc, run_loop_adrc2: run_batch_adrc2,
                     run_loop_pi: run_batch_pi})
    _LOOPS["kernels"] = K


def loop_for(kernels, task_fns):
    """The disk-cached loop of the package's plant ``kernels`` and a controller's compiled
    ``task_fns`` (in list order), or None (then :func:`run_loop` runs it)."""
    if not _LOOPS:
        _bind()
    if kernels is not _LOOPS["kernels"]:
        return None
    return _LOOPS.get(tuple(task_fns))


@njit(inline="always")
def _batch(measure, step, record, check, models, pstates, noise_y, noise_i, loads,
           m0, task0, m1, task1, m2, task2, cparams, cstates,
           q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds, result):
    """Every run ``b`` of a batch through :func:`_loop`; ``result[b] = (status, joint, tick,
    recorded)``. The runs share kernels, tasks and record types and differ in everything else
    (model parameters, controller parameters, seeds, references, lengths)."""
    for b in range(len(models)):
        st, jt, kk, r = _loop(measure, step, record, check, models[b], pstates[b], noise_y[b],
                              noise_i[b], loads[b], m0, task0, m1, task1, m2, task2,
                              cparams[b], cstates[b], q_refs[b], speed_limits[b], max_error,
                              dt, Ns[b], rec, out_sigs[b], out_probes[b], ys[b], i_cmds[b])
        result[b, 0] = st
        result[b, 1] = jt
        result[b, 2] = kk
        result[b, 3] = r


@njit
def run_batch(measure, step, record, check, models, pstates, noise_y, noise_i, loads,
              m0, task0, m1, task1, m2, task2, cparams, cstates,
              q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds,
              result):
    """:func:`_batch` for any plant kernels and compiled tasks, passed as values (typed lists of
    the runs' records and arrays)."""
    _batch(measure, step, record, check, models, pstates, noise_y, noise_i, loads,
           m0, task0, m1, task1, m2, task2, cparams, cstates,
           q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds, result)


@cached_njit
def run_batch_adrc(models, pstates, noise_y, noise_i, loads, m0, m1, m2, cparams, cstates,
                   q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds,
                   result):
    """:func:`_batch` of the cascade ADRC (Eq. 19-20) on the package's plant kernels."""
    _batch(_measure, _step, _record, _check, models, pstates, noise_y, noise_i, loads,
           m0, _adrc_position, m1, _adrc_velocity, m2, no_task, cparams, cstates,
           q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds, result)


@cached_njit
def run_batch_adrc2(models, pstates, noise_y, noise_i, loads, m0, m1, m2, cparams, cstates,
                    q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds,
                    result):
    """:func:`_batch` of the second-order ADRC (Fig. 4) on the package's plant kernels."""
    _batch(_measure, _step, _record, _check, models, pstates, noise_y, noise_i, loads,
           m0, _adrc2_update, m1, no_task, m2, no_task, cparams, cstates,
           q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds, result)


@cached_njit
def run_batch_pi(models, pstates, noise_y, noise_i, loads, m0, m1, m2, cparams, cstates,
                 q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds,
                 result):
    """:func:`_batch` of the cascade PI (Eq. 36-38) on the package's plant kernels."""
    _batch(_measure, _step, _record, _check, models, pstates, noise_y, noise_i, loads,
           m0, _pi_position, m1, _pi_velocity, m2, no_task, cparams, cstates,
           q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds, result)


def batch_for(kernels, task_fns):
    """The disk-cached batch of the package's plant ``kernels`` and a controller's compiled
    ``task_fns`` (in list order), or None (then :func:`run_batch` runs it)."""
    loop = loop_for(kernels, task_fns)
    return None if loop is None else _BATCHES[loop]


# typed lists of the batch's records, built by cached functions (numba.typed.List compiles its
# own helpers in every process, about 3 s for the types of a batch)
@cached_njit
def _list_of(x):
    """A typed list holding ``x``."""
    out = List()
    out.append(x)
    return out


@cached_njit
def _list_append(lst, x):
    lst.append(x)


def typed_list(items):
    """A numba typed list of ``items`` (of one numba type, at least one), built by disk-cached
    functions: for the package's records and arrays (a user's own records go through
    ``numba.typed.List``, whose types the package cache cannot name)."""
    it = iter(items)
    out = _list_of(next(it))
    for x in it:
        _list_append(out, x)
    return out
