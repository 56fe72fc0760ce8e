"""tbc.collectors."""
