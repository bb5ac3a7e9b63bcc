"""The paper's statistics: pure functions (distributions, fits, critical state, particle stresses,
principal directions, collapse) and the per-run / all-run drivers (``run.analyse_run``,
``aggregate.aggregate``)."""
