"""`python -m protocol ...` runs the same CLI as `toonface ...`."""

import sys

from protocol.main import main
from stylize.errors import run_cli

sys.exit(run_cli(main))
