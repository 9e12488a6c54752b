"""toonface render stage."""
