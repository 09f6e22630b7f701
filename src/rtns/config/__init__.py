"""Configuration: the pydantic schema, shipped presets, TOML loading and dotted-path overrides."""
