"""The command line, one module per command (the table is :data:`pneumatic_ctrl.cli.COMMANDS`).

Each command module has ``SUMMARY`` (its line in ``--help``), ``add_parser(sub)``
and ``run(args) -> int``, and imports what loads numba only inside its functions;
the modules they share:

* :mod:`~pneumatic_ctrl.commands.usage`: the usage error, the exit statuses, the parser;
* :mod:`~pneumatic_ctrl.commands.options`: the options several commands take;
* :mod:`~pneumatic_ctrl.commands.scenario_args`: the bench, specification and Scenario
  those options make;
* :mod:`~pneumatic_ctrl.commands.outputs`: JSON on stdout, output paths checked first,
  progress on stderr;
* :mod:`~pneumatic_ctrl.commands.many_runs`: what ``montecarlo`` and ``sweep`` share;
* :mod:`~pneumatic_ctrl.commands.declared_names`: the controllers' and estimators' names,
  read without importing them.
"""
