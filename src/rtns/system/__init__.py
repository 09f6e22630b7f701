"""System assembly: sections to nodes and elements; the initial draped state (statics)."""
