"""toonface protocol stage."""
