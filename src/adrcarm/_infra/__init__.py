"""Private infrastructure of adrcarm: the schema toolkit every file loader uses
(:mod:`~adrcarm._infra.schema`), the one coercion of values to JSON (:mod:`~adrcarm._infra.jsonable`)
and the checked reader of ``.npz`` archives (:mod:`~adrcarm._infra.npzfile`). Nothing here imports
another adrcarm package except :mod:`adrcarm.errors`."""
