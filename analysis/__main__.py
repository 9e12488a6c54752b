"""`python -m analysis ...` runs the same CLI as `toonface ...`."""

import sys

from analysis.cli import main
from common.errors import run_cli

sys.exit(run_cli(main))
