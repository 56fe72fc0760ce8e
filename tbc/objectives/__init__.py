"""tbc.objectives."""
