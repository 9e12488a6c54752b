"""``python -m curves ...`` runs the same CLI as ``toonface curves ...``.

Its exit status is the CLI's (2 and one line on stderr for a user error):
``tests/test_curves_cli.py``, ``test_console_script_exit_status``.
"""

import sys

from common.errors import run_cli
from curves.cli import main

sys.exit(run_cli(main))
