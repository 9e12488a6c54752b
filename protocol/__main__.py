"""`python -m protocol ...` runs the same CLI as `toonface ...`."""

import sys

from common.errors import run_cli
from protocol.main import main

sys.exit(run_cli(main))
