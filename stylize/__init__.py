"""toonface stylize stage."""
