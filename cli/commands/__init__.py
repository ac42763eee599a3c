"""The sub-commands of ``nfnav``, one module each.

Each module exposes ``register(subparsers) -> None``, which adds its parser and sets
``func`` to a handler ``(argparse.Namespace) -> int``; :func:`cli.main.build_parser` calls
them in the order of :data:`cli.main.COMMANDS`. A module imports only light things at its
top level (argparse, the standard library, name lists): its handler imports the
algorithms, the simulator or the web stack when it runs, so ``nfnav --help`` stays fast.
"""
