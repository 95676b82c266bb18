"""File formats: configuration (TOML), trajectory (GSD), checkpoints (NPZ + JSON)."""
