"""tbc.transforms."""
