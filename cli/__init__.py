"""The ``nfnav`` command line: :mod:`cli.main` builds the parser and runs a command; one
module per command in :mod:`cli.commands` (each imports its heavy dependencies only when it
runs, so ``nfnav --help`` stays fast)."""
