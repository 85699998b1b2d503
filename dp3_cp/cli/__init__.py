"""The ``dp3`` command line: one module per subcommand, registered in :mod:`.main`."""
