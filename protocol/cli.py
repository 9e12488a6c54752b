"""The `toonface` command: one entry point that hands each stage its own CLI.

    toonface curves info|convert|plot ...   (stylize.cli)
    toonface stylize ...                    (stylize.cli)
    toonface render clips|sheet|compare|export-blend ...  (render.cli)
    toonface study run|simulate|schedule ... (study.cli)
    toonface analyze anova|posthoc|tables|figures ...   (analysis.cli)
    toonface protocol init|run ...          (protocol.main)

Stage modules are imported only when their command is used, so
`toonface analyze` never loads bpy or psychopy.
"""

from __future__ import annotations

import importlib
import sys

from stylize.errors import run_cli

COMMANDS: dict[str, tuple[str, str, bool]] = {
    # name: (module, help, pass the command name on)
    "curves": ("stylize.cli", "inspect, convert and plot curve files", True),
    "stylize": ("stylize.cli", "stylize a mocap take against a database of hand-keyed curves", True),
    "render": ("render.cli", "render clips, contact sheets and comparisons with headless Blender", False),
    "study": ("study.cli", "run the rating experiment (real or simulated participants)", False),
    "analyze": ("analysis.cli", "mixed ANOVA, Newman-Keuls, Tables 1-2 and figures", False),
    "protocol": ("protocol.main", "run the paper's protocol end to end", False),
}

USAGE = "usage: toonface COMMAND [ARGS...]\n\ncommands:\n" + "\n".join(
    f"  {name:<10}{help_}" for name, (_, help_, _) in COMMANDS.items()
)


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if args else 2
    if args[0] == "--version":
        from importlib.metadata import version

        print(f"toonface {version('toonface')}")
        return 0
    name = args[0]
    if name not in COMMANDS:
        print(f"toonface: error: unknown command {name!r}\n{USAGE}", file=sys.stderr)
        return 2
    module, _, pass_name = COMMANDS[name]
    stage = importlib.import_module(module)
    rest = args if pass_name else args[1:]
    return run_cli(stage.main, rest)


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    entry()
