"""Read a user's text file (configuration, thrust table): UTF-8, a byte-order mark allowed, or one clear error."""

from __future__ import annotations

from pathlib import Path

_UTF16_MARKS = (b"\xff\xfe", b"\xfe\xff")


def read_text(path: Path, error: type[Exception]) -> str:
    """The file's text; any reason it cannot be read as UTF-8 raises ``error`` with a message naming the file."""
    if path.is_dir():
        raise error(f"{path}: is a folder, not a file")
    if not path.is_file():
        raise error(f"file not found: {path}")
    try:
        data = path.read_bytes()
    except OSError as err:
        raise error(f"{path}: cannot be read ({err.strerror})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        found = "UTF-16 text" if data.startswith(_UTF16_MARKS) else f"byte 0x{data[err.start]:02x} at offset {err.start}"
        raise error(f"{path}: not UTF-8 text ({found}); save it as UTF-8") from None
