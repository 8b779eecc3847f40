"""Private infrastructure of adrcarm: what every layer may use and no user needs to know.

``jit``: numba's ``njit`` with a disk cache keyed on all of the package's sources; ``files``:
atomic writes and checks of input files; ``outdir``: output folders (lock, staging, replacing a
run's files as a set); ``process``: Ctrl-C/SIGTERM handling and worker pools; ``toml``: reading
TOML files with the project's refusals; ``schema``: the schema toolkit every file loader uses;
``jsonable``: the one coercion of values to JSON; ``npzfile``: the checked reader of ``.npz``
archives. Nothing here imports another adrcarm package except :mod:`adrcarm.errors`.
"""
