"""``python -m stylize ...`` runs the same CLI as ``toonface stylize ...``."""

import sys

from common.errors import run_cli
from stylize.cli import main

sys.exit(run_cli(main))
