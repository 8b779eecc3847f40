"""The compiled engine: the whole tick contract of docs/architecture.md in one numba loop.

The loop of one run is written once, :func:`_loop`, and the batch once, :func:`_batch` (a loop
over the runs around :func:`_loop`). Both know the plant and the controller only through the
protocol:

* the plant's compiled kernels ``measure, step, record, check`` on its frozen ``model`` and its
  ``state`` of arrays (docs/plant.md), with the noise and the load of every tick drawn before
  the run;
* the controller's compiled tasks ``task(params, state, k, y)``, its command ``state.u`` and its
  probes ``state.probes``.

No Python code runs between the first and the last tick. The readable reference of the same loop,
which also runs controllers written in Python, is :func:`adrcarm.sim.simulator._python_loop`.

Two ways in:

* :func:`run_loop` and :func:`batch_loop` take the kernels and tasks as values, for any plant and
  controller; numba cannot cache such a function on disk (a dispatcher passed as a value makes it
  "use dynamic globals"), so each compiles once per process and controller kind (4-5 s for a run,
  about 12 s for a batch).
* :func:`registered_loop` and :func:`registered_batch` serve every plant model class and
  controller parameter class registered here (:func:`register_kernels`, :func:`register_tasks`:
  the package's plant and controller kinds register themselves when imported). They call the
  stubs :func:`plant_measure` ... and :func:`registered_task0` ..., whose numba ``@overload``
  picks, when the loop is compiled for a signature, the kernels of the model record's class and
  the tasks of the parameter record's class. One function serves every kind, a signature per
  kind, each disk-cached by :mod:`adrcarm._infra.jit`: a new process loads it in well under a second
  (tests/sim/test_jit_cache.py shows the cache cannot go stale).

The typed lists a batch takes are built by disk-cached functions too (:func:`typed_list`).
"""

from __future__ import annotations

from pathlib import Path

from numba import njit
from numba.extending import overload
from numba.typed import List

from .._infra.jit import PACKAGE, njit as cached_njit

__all__ = ["register_kernels", "register_tasks", "unregister_tasks", "registered_kernels",
           "serves", "run_loop", "batch_loop", "registered_loop", "registered_batch", "typed_list",
           "no_task", "MAX_TASKS"]

MAX_TASKS = 3       # task slots of the compiled loop

_KERNELS: dict = {}     # plant model record class -> its kernels (measure, peek, step, record, check)
_TASKS: dict = {}       # controller parameter record class -> its compiled tasks, in list order


def register_kernels(model_cls: type, kernels) -> None:
    """Let the disk-cached loop run ``kernels`` (``measure, peek, step, record, check``) for every
    plant model record of class ``model_cls``."""
    _KERNELS[model_cls] = kernels


def registered_kernels(model):
    """The kernels registered for ``model``'s class, or None."""
    return _KERNELS.get(type(model))


def register_tasks(params_cls: type, task_fns) -> None:
    """Let the disk-cached loop run the compiled ``task_fns`` (list order, at most
    :data:`MAX_TASKS`) for every controller parameter record of class ``params_cls``. A class
    keeps the tasks it was registered with (the disk cache holds one loop per record type)."""
    fns = tuple(task_fns)
    if not 1 <= len(fns) <= MAX_TASKS:
        raise ValueError(f"{params_cls.__name__}: 1 to {MAX_TASKS} compiled tasks, not {len(fns)}")
    old = _TASKS.get(params_cls)
    if old is not None and old != fns:
        raise ValueError(f"{params_cls.__name__} is registered with other tasks already")
    _TASKS[params_cls] = fns


def unregister_tasks(params_cls: type) -> None:
    """Forget the tasks of ``params_cls`` (a temporary kind's)."""
    _TASKS.pop(params_cls, None)


def _in_package(fn) -> bool:
    """Whether the compiled ``fn`` is adrcarm's own (the package cache is keyed on its sources
    only, so a loop holding anyone else's code must not be cached)."""
    py = getattr(fn, "py_func", fn)
    code = getattr(py, "__code__", None)
    return code is not None and Path(code.co_filename).resolve().is_relative_to(PACKAGE)


def serves(kernels, model, params, task_fns) -> bool:
    """Whether :func:`registered_loop` runs these ``kernels`` on ``model`` with the compiled
    ``task_fns`` on ``params``: both registered for their records' classes, and adrcarm's own
    code (else :func:`run_loop` runs them, passed as values)."""
    fns = tuple(task_fns)
    return (kernels is not None and _KERNELS.get(type(model)) is kernels
            and _TASKS.get(type(params)) == fns
            and all(_in_package(getattr(kernels, name)) for name in ("measure", "step", "record", "check"))
            and all(_in_package(fn) for fn in fns))


@njit
def no_task(params, state, k, y):
    """The task of an empty slot."""
    return


# --- the stubs the registered loop calls; their overloads read the registries -------------------
def _record_class(numba_type):
    return getattr(numba_type, "instance_class", None)


def plant_measure(model, state, noise_row, y_out):
    """``measure`` of the kernels registered for ``model``'s class (compiled code only)."""
    raise NotImplementedError("plant_measure runs in compiled code only")


def plant_step(model, state, i_cmd, tau_load_row, current_noise_row, dt):
    """``step`` of the kernels registered for ``model``'s class (compiled code only)."""
    raise NotImplementedError("plant_step runs in compiled code only")


def plant_record(model, state, y, i_cmd, tau_load_row, out):
    """``record`` of the kernels registered for ``model``'s class (compiled code only)."""
    raise NotImplementedError("plant_record runs in compiled code only")


def plant_check(model, state, q_ref_row, speed_limit, max_error):
    """``check`` of the kernels registered for ``model``'s class (compiled code only)."""
    raise NotImplementedError("plant_check runs in compiled code only")


def _kernel(model, name):
    k = _KERNELS.get(_record_class(model))
    return None if k is None else getattr(k, name)


def _calling(impl, stub: str, f):
    """``impl``, the implementation of ``stub`` that calls the compiled ``f``, named after both.

    numba names a compiled function by its qualified name, its argument types and a number it
    counts up within each process. A disk-cached loop holds the functions it calls under those
    names, as weak symbols, and a process that loads two cached loops (the run and the batch,
    written by two processes) binds each name to the first definition it loaded. Closures that
    differ only in the function they call (the task slots: the same argument types) would differ
    only in that count, and a loop written by one process would run another slot's task of a
    loop written by another. Named after the stub and ``f``, two implementations share a name
    only if they run the same code."""
    py = getattr(f, "py_func", f)
    impl.__qualname__ = f"{stub}_calls_{py.__module__}.{py.__qualname__}"
    return impl


@overload(plant_measure)
def _measure_of(model, state, noise_row, y_out):
    f = _kernel(model, "measure")
    if f is None:
        return None

    def impl(model, state, noise_row, y_out):
        f(model, state, noise_row, y_out)
    return _calling(impl, "plant_measure", f)


@overload(plant_step)
def _step_of(model, state, i_cmd, tau_load_row, current_noise_row, dt):
    f = _kernel(model, "step")
    if f is None:
        return None

    def impl(model, state, i_cmd, tau_load_row, current_noise_row, dt):
        f(model, state, i_cmd, tau_load_row, current_noise_row, dt)
    return _calling(impl, "plant_step", f)


@overload(plant_record)
def _record_of(model, state, y, i_cmd, tau_load_row, out):
    f = _kernel(model, "record")
    if f is None:
        return None

    def impl(model, state, y, i_cmd, tau_load_row, out):
        f(model, state, y, i_cmd, tau_load_row, out)
    return _calling(impl, "plant_record", f)


@overload(plant_check)
def _check_of(model, state, q_ref_row, speed_limit, max_error):
    f = _kernel(model, "check")
    if f is None:
        return None

    def impl(model, state, q_ref_row, speed_limit, max_error):
        return f(model, state, q_ref_row, speed_limit, max_error)
    return _calling(impl, "plant_check", f)


def _task_stub(slot: int):
    def task(params, state, k, y):
        raise NotImplementedError("registered tasks run in compiled code only")

    task.__name__ = task.__qualname__ = f"registered_task{slot}"
    task.__doc__ = (f"Task {slot} (list order) of the tasks registered for ``params``' class, "
                    f"or :func:`no_task` (compiled code only).")

    # compiled without reference counting as the tasks are (adrcarm._infra.jit.njit's
    # refcount=False): the records outlive the loop, and counting every array of them up and
    # down at each call would cost more than many a task
    @overload(task, jit_options={"_nrt": False})
    def _task_of(params, state, k, y):
        fns = _TASKS.get(_record_class(params))
        if fns is None:
            return None
        f = fns[slot] if slot < len(fns) else no_task

        def impl(params, state, k, y):
            f(params, state, k, y)
        return _calling(impl, task.__name__, f)

    return task


registered_task0, registered_task1, registered_task2 = (_task_stub(i) for i in range(MAX_TASKS))


# --- the loop and the batch, written once ---------------------------------------------------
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
def run_loop(measure, step, record, check, model, pstate, noise_y, noise_i, load,
             m0, task0, m1, task1, m2, task2, cparams, cstate,
             q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd):
    """:func:`_loop` for any plant kernels and compiled tasks, passed as values."""
    return _loop(measure, step, record, check, model, pstate, noise_y, noise_i, load,
                 m0, task0, m1, task1, m2, task2, cparams, cstate,
                 q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd)


@njit
def batch_loop(measure, step, record, check, models, pstates, noise_y, noise_i, loads,
               m0, task0, m1, task1, m2, task2, cparams, cstates,
               q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds,
               result):
    """:func:`_batch` for any plant kernels and compiled tasks, passed as values (typed lists of
    the runs' records and arrays)."""
    _batch(measure, step, record, check, models, pstates, noise_y, noise_i, loads,
           m0, task0, m1, task1, m2, task2, cparams, cstates,
           q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds, result)


@cached_njit
def registered_loop(model, pstate, noise_y, noise_i, load, m0, m1, m2, cparams, cstate,
                    q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe, y, i_cmd):
    """:func:`_loop` of the registered kernels of ``model``'s class and the registered tasks of
    ``cparams``' class (``m0, m1, m2``: their periods in ticks, 0 for an empty slot)."""
    return _loop(plant_measure, plant_step, plant_record, plant_check, model, pstate, noise_y,
                 noise_i, load, m0, registered_task0, m1, registered_task1, m2, registered_task2,
                 cparams, cstate, q_ref, speed_limit, max_error, dt, N, rec, out_sig, out_probe,
                 y, i_cmd)


@cached_njit
def registered_batch(models, pstates, noise_y, noise_i, loads, m0, m1, m2, cparams, cstates,
                     q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes, ys, i_cmds,
                     result):
    """:func:`_batch` of the registered kernels and tasks of the records' classes."""
    _batch(plant_measure, plant_step, plant_record, plant_check, models, pstates, noise_y,
           noise_i, loads, m0, registered_task0, m1, registered_task1, m2, registered_task2,
           cparams, cstates, q_refs, speed_limits, max_error, dt, Ns, rec, out_sigs, out_probes,
           ys, i_cmds, result)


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
