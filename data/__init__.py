"""Default parameter sets (TOML); see README.md."""
