"""`python -m study ...` runs the same CLI as `toonface ...`."""

import sys

from common.errors import run_cli
from study.cli import main

sys.exit(run_cli(main))
