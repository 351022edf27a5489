"""Command-line interface: one module per subcommand (``mufric-ecu <command> --help``)."""
