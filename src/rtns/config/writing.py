"""Write a configuration as TOML that :func:`rtns.config.loading.load_config` reads back unchanged: the file a
calibration hands over, and the configuration a report shows."""

from __future__ import annotations

from typing import Any

import tomli_w

from rtns.config.schema import SystemConfig


def _without_none(value: Any) -> Any:
    """TOML has no null: an unset optional field is left out, which the schema reads as unset again."""
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_without_none(v) for v in value]
    return value


def to_toml(config: SystemConfig, header: str = "") -> str:
    """The validated configuration as TOML, every field written out (defaults included); ``header`` lines
    become comments at the top."""
    comments = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return comments + tomli_w.dumps(_without_none(config.model_dump(mode="json")))
