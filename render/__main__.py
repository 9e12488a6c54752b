"""`python -m render ...` runs the same CLI as `toonface ...`."""

import sys

from common.errors import run_cli
from render.cli import main

sys.exit(run_cli(main))
