"""The ``walker`` subcommands, one module each (a group, like ``reproduce`` or ``stop``/``start``, in one):
every module has ``add_parser(sub)``, which adds its parser to the ``walker`` subparsers and sets
``run`` (args -> exit status) as its default. trials.cli assembles them; trials.commands.common holds what
they share (the argparse types, the params files, the JSON/exit-status contract of the reporting ones)."""
