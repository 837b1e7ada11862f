"""The ``redundancy`` command line: ``main`` in :mod:`redundancy.cli.main`
and one module per subcommand."""
