"""toonface study stage."""
