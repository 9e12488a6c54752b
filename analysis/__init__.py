"""toonface analysis stage."""
