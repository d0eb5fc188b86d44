"""Testing helpers for users of triplex: hypothesis strategies over faults and disturbances
(:mod:`triplex.testing.strategies`, the way ``xarray.testing.strategies`` is exported) and a
``RuleBasedStateMachine`` over the system step (:mod:`triplex.testing.machine`).

Both need ``hypothesis`` (a dependency of triplex)."""
