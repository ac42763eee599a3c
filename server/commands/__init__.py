"""Sub-commands of ``nfnav`` beyond ``run`` and ``bench``.

Each module here exposes ``register(subparsers) -> None``, which adds its parser and sets
``func`` to a handler ``(argparse.Namespace) -> int``; ``server.cli.build_parser`` calls
every module listed in :data:`COMMAND_MODULES`.
"""

COMMAND_MODULES: tuple[str, ...] = (
    "serve",
    "bench_server",
    "loc_bench",
    "orient_bench",
    "emulate",
    "calibrate",
)
