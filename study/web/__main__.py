"""`python -m study.web export-web|import-web ...`: the same commands as `toonface study ...`."""

import sys

from common.errors import run_cli
from study.web.cli import main

sys.exit(run_cli(main))
