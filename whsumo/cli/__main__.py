"""`python -m whsumo.cli`: the `whsumo` command."""

import sys

from whsumo.cli import main

sys.exit(main())
