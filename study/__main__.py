"""`python -m study ...` runs the same CLI as `toonface ...`."""

import sys

from study.cli import main
from stylize.errors import run_cli

sys.exit(run_cli(main))
