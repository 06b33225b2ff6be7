"""Subcommands of the ``eelpipe`` command line; each module has ``add_parser`` and ``run``."""
