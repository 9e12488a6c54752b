"""The embedded default protocol: its config TOML, data files and their credits (package data)."""
