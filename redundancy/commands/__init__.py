"""Subcommands of the ``redundancy`` command line, one module each."""
