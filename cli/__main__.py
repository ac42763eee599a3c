"""``python -m cli``: the same as the ``nfnav`` script."""

import sys

from cli.main import main

sys.exit(main())
