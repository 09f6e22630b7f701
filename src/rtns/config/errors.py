"""The error every layer raises for input that cannot be run (kept free of imports, so the CLI starts fast)."""


class ConfigError(ValueError):
    """A configuration that cannot be run; the message names the field(s) and the reason."""
