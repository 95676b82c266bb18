"""Built-in presets: TOML files whose first line is a one-line description."""
