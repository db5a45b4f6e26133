"""The drone side's subcommands of the ``hapteleop`` CLI (``drone``, ``fc-sim``, ``simulate``,
``render-sequence``, ``vo-eval``, ``recover``, ``log-info``, ``keys``), one module each, with
the layout of :mod:`station.commands`, which lists them beside its own."""
