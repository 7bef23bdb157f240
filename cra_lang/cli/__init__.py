"""The `cra` command line: `main` plus one module per subcommand (argument parsing and printing).

Each subcommand module offers `HELP`, `add_arguments(parser)` and `run(args) -> exit code`; its
top level stays light (heavy imports inside `run`), because every `cra` call builds every parser.
"""
